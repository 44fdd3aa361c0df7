"""A case's whole run (`tidem run`): the sample, then each normal stress consolidated and
sheared (tidem/protocol/direct_shear.py), one simulation after the other or as the members of
one ensemble, with checkpoints, --resume, and the Mohr-Coulomb envelope.

Outputs (docs/reference/output-files.md): ``OUT/sigma_<kPa>/shear.csv`` and ``result.json``
per normal stress and ``OUT/summary.json``; a copy of the (cached) sample: ``OUT/sample.txt``
(x y z r clump), ``OUT/sample.json`` (its build report), ``OUT/blocks.csv``,
``OUT/blocks.npz`` and ``OUT/blocks.obj`` (rock blocks, S-RM only).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from geometry.sample import Sample, cached_sample
from tidem.case import Case
from tidem.engine import InstabilityError
from tidem.engine import checkpoint as checkpoint_io
from tidem.engine.ensemble import run_alone, run_together
from tidem.io.atomic import atomic_write_text, remove_orphaned_temporaries
from tidem.io.stamp import measured
from tidem.protocol.direct_shear import CHECKPOINT_EVERY_S, DirectShearTest, curve_summary
from tidem.protocol.mohr_coulomb import mohr_coulomb

CHECKPOINT_VARIABLE = "TIDEM_CHECKPOINT_EVERY_S"  # sets another interval for a run's checkpoints
ENSEMBLE_CHECKPOINT = "ensemble_checkpoint.npz"  # in the run folder: an ensemble's checkpoint
ENSEMBLE_MAX_SPHERES = 10_000  # the normal stresses' spheres in all up to which they run as one ensemble

def run_case(case: Case, out: Path, normal_stresses_kpa=None, quiet: bool = False, resume: bool = False,
             ensemble: bool | None = None) -> dict:
    """The whole test: sample, then each normal stress; returns and writes summary.json.

    resume: continue a run in `out` that stopped (crash, Ctrl-C): finished normal
    stresses are kept, unfinished ones continue from their checkpoints (an ensemble's from
    its own). Without resume, earlier results in `out` are replaced. ensemble: the normal
    stresses run together as the members of one Simulation (tidem/engine/ensemble.py;
    bitwise the same curves); None: so when it pays (:func:`ensemble_pays`). A resumed run
    continues as its checkpoints were left, whatever `ensemble` asks.
    """
    checkpoint_interval()  # a bad TIDEM_CHECKPOINT_EVERY_S is named before any computation
    out.mkdir(parents=True, exist_ok=True)
    remove_orphaned_temporaries(out)
    settings = _settings(case)
    case_file = out / "case.json"
    if resume:
        if not case_file.exists():
            raise ValueError(f"--resume: {out} holds no run to resume (no case.json)")
        if not holds_run_of(out, case):
            raise ValueError(f"--resume: the case differs from the one {out} was run with; "
                             f"run it without --resume or into another --out")
    atomic_write_text(case_file, json.dumps(settings, indent=2))
    say = (lambda msg: None) if quiet else progress_printer()
    sample, folder, built = cached_sample(case, progress=lambda m: say(f"sample: {m}"))
    say(f"sample: {'built' if built else 'reused'} {folder}\n")
    for name in ("sample.txt", "sample.json", "blocks.csv", "blocks.npz", "blocks.obj"):
        if (folder / name).exists():
            shutil.copyfile(folder / name, out / name)
    stresses = list(normal_stresses_kpa or case.test.normal_stresses_kpa)
    run_dirs = [out / f"sigma_{sigma_kpa:g}" for sigma_kpa in stresses]
    left = _resumed_as_ensemble(out, run_dirs) if resume else None
    if left is not None and ensemble is not None and left != ensemble:
        kept = "its ensemble's checkpoint" if left else "its stresses' own checkpoints"
        say(f"--resume: the stopped run left {kept}; it continues from them as it was run (the same curves)\n")
    if left is not None:
        ensemble = left
    elif ensemble is None:
        ensemble = ensemble_pays(len(sample.packing.radii), len(stresses))
    run = _run_together if ensemble else _run_each
    results = run(case, sample, stresses, run_dirs, resume, say)
    summary = {"case": case.name, "measured": measured(), "settings": settings, "sample": sample.report,
               "sample_folder": str(folder), "ensemble": bool(ensemble), "tests": results}
    if len(results) >= 2:
        summary["envelope"] = mohr_coulomb(np.array([r["sigma_n"] for r in results]),
                                           np.array([r["peak_shear_stress"] for r in results]))
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=float))
    return summary


def _settings(case: Case) -> dict:
    """The case as its run folder's case.json holds it."""
    return json.loads(json.dumps(asdict(case), default=list))


def holds_run_of(out: Path, case: Case) -> bool:
    """Whether the folder `out` holds a run of this case, finished or stopped (its case.json
    is the case's), which run_case can resume."""
    case_file = Path(out) / "case.json"
    return case_file.exists() and json.loads(case_file.read_text()) == _settings(case)


def ensemble_pays(spheres: int, stresses: int) -> bool:
    """Whether a run's normal stresses go faster as one ensemble: two or more, at most
    ENSEMBLE_MAX_SPHERES spheres in all (the quick soil case's three stresses, 586 spheres
    each: the whole run 1.24-1.46x faster on 2 CPU cores, kernels compiled once instead of
    three times, benchmarks/README.md); beyond, compiling is a small share of a run, and one stress
    after the other gives each result sooner."""
    return stresses >= 2 and spheres * stresses <= ENSEMBLE_MAX_SPHERES


def _resumed_as_ensemble(out: Path, run_dirs: list) -> bool | None:
    """How a resumed run continues: as an ensemble where it left an ensemble's checkpoint, one
    simulation per stress where it left a stress's own; None where it left none."""
    if (out / ENSEMBLE_CHECKPOINT).exists():
        return True
    if any((run_dir / "checkpoint.npz").exists() for run_dir in run_dirs):
        return False
    return None


def _finished(run_dir: Path, resume: bool) -> dict | None:
    """The result kept in run_dir by an earlier run (with resume), else None; without resume
    the folder's earlier result and checkpoint are removed."""
    run_dir.mkdir(exist_ok=True)
    result_file = run_dir / "result.json"
    if resume and result_file.exists():
        return json.loads(result_file.read_text())
    if not resume:
        result_file.unlink(missing_ok=True)
        (run_dir / "checkpoint.npz").unlink(missing_ok=True)
    return None


def _run_each(case: Case, sample: Sample, stresses: list, run_dirs: list, resume: bool, say) -> list:
    """Each normal stress (kPa) in its run folder, one Simulation after the other."""
    results = []
    for sigma_kpa, run_dir in zip(stresses, run_dirs):
        result = _finished(run_dir, resume)
        if result is not None:
            say(f"sigma {sigma_kpa:g} kPa: finished before, kept\n")
        else:
            test = DirectShearTest(case, sample, sigma_kpa * 1e3)
            try:
                result = run_alone(test.sim, _stress_protocol(case, test, sigma_kpa, run_dir, say,
                                                              run_dir / "checkpoint.npz"))
            except InstabilityError as err:
                raise InstabilityError(f"sigma {sigma_kpa:g} kPa: {err}", err.members) from err
        results.append(result)
    return results


def _run_together(case: Case, sample: Sample, stresses: list, run_dirs: list, resume: bool, say) -> list:
    """The normal stresses (kPa) not finished before, as the members of one ensemble, with
    its checkpoint (ENSEMBLE_CHECKPOINT beside the run folders) saved at the first point
    after every checkpoint_interval() of wall time, its members consolidating or shearing; with
    resume, continued from that checkpoint when it holds every unfinished stress."""
    results = [_finished(run_dir, resume) for run_dir in run_dirs]
    todo = [k for k, result in enumerate(results) if result is None]
    for k in set(range(len(stresses))) - set(todo):
        say(f"sigma {stresses[k]:g} kPa: finished before, kept\n")
    for k in todo:  # a stress's own checkpoint would not match the ensemble's state
        (run_dirs[k] / "checkpoint.npz").unlink(missing_ok=True)
    checkpoint = run_dirs[0].parent / ENSEMBLE_CHECKPOINT
    saved = _saved_ensemble(checkpoint, [stresses[k] for k in todo]) if resume and todo else None
    if saved is None:
        checkpoint.unlink(missing_ok=True)
    if not todo:
        return results
    members = saved["normal_stresses_kpa"] if saved is not None else [stresses[k] for k in todo]
    sim, tests = DirectShearTest.ensemble(case, sample, [sigma * 1e3 for sigma in members])
    running = [members.index(stresses[k]) for k in todo]
    if saved is not None:
        checkpoint_io.load(sim, checkpoint)
        say(f"ensemble: {len(members)} normal stresses, {sim.n} spheres, resumed from {checkpoint.name}\n")
        for m in set(range(len(members))) - set(running):
            sim.freeze_member(m)  # finished since that checkpoint
    else:
        say(f"ensemble: {len(members)} normal stresses, {sim.n} spheres in one simulation\n")
    protocols = [_stress_protocol(case, tests[m], members[m], run_dirs[k], say, None,
                                  saved["members"][m] if saved is not None else None)
                 for k, m in zip(todo, running)]
    try:
        done = run_together(sim, [tests[m].sim for m in running], protocols,
                            between=_ensemble_saver(sim, tests, members, checkpoint))
    except InstabilityError as err:
        unstable = ", ".join(f"{members[m]:g}" for m in err.members)
        raise InstabilityError(f"sigma {unstable} kPa, run as ensemble members {err.members}: {err}",
                               err.members) from err
    for k, result in zip(todo, done):
        results[k] = result
    checkpoint.unlink(missing_ok=True)
    return results


def checkpoint_interval() -> float:
    """Wall seconds between a run's checkpoints: CHECKPOINT_EVERY_S, or the environment's
    TIDEM_CHECKPOINT_EVERY_S (a number of seconds, 0 or more; 0: at every log row)."""
    text = os.environ.get(CHECKPOINT_VARIABLE)
    if text is None:
        return CHECKPOINT_EVERY_S
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value >= 0 or not math.isfinite(value):
        raise ValueError(f"{CHECKPOINT_VARIABLE} = {text!r}: a number of seconds from 0 up")
    return value


def _ensemble_saver(sim, tests: list, members: list, checkpoint: Path):
    """run_together's `between` for an ensemble of `tests` (normal stresses `members`, kPa):
    saves the checkpoint at the first call after every checkpoint_interval() of wall time, with
    each running member's consolidation or shear state and the steps left of its request."""
    last_save, every_s = time.perf_counter(), checkpoint_interval()

    def member_state(test: DirectShearTest, left: int) -> dict:
        if test.shear_state is not None:
            return {"shear": test.shear_state, "remaining": left}
        return {"consolidation": test.consolidation_state, "remaining": left}

    def save_when_due(remaining: dict) -> None:
        nonlocal last_save
        if time.perf_counter() - last_save < every_s:
            return
        states = [member_state(tests[m], remaining[m]) if m in remaining else None for m in range(len(members))]
        checkpoint_io.save(sim, checkpoint, {"normal_stresses_kpa": members, "members": states})
        last_save = time.perf_counter()
    return save_when_due


def _saved_ensemble(checkpoint: Path, left: list) -> dict | None:
    """The `extra` of an ensemble's checkpoint (its members' normal stresses in kPa and each
    running member's consolidation or shear state) when it holds a state for each stress (kPa)
    left, else None (no checkpoint, or one of another set of stresses)."""
    if not checkpoint.exists():
        return None
    saved = checkpoint_io.saved_extra(checkpoint)
    members = saved["normal_stresses_kpa"]
    if all(sigma in members and saved["members"][members.index(sigma)] is not None for sigma in left):
        return saved
    return None


def _stress_protocol(case: Case, test: DirectShearTest, sigma_kpa: float, run_dir: Path, say,
                     checkpoint: Path | None, continue_from: dict | None = None):
    """One normal stress in run_dir as a protocol (tidem.engine.ensemble.run_alone):
    consolidation, shear, result.json when done, checkpoint.npz while running (with a
    checkpoint path: the consolidation's, then the shear's); continue_from: its consolidation
    or its shear as an ensemble's checkpoint kept it (DirectShearTest.consolidation,
    DirectShearTest.shearing); None: from its start, or from its own checkpoint."""
    prefix = f"sigma {sigma_kpa:g} kPa: "
    started = time.perf_counter()
    consolidation_file = run_dir / "consolidation.json"
    saved = continue_from
    if saved is None and checkpoint is not None and checkpoint.exists():
        saved = checkpoint_io.saved_extra(checkpoint)
    if saved is not None and "consolidation" not in saved:
        say(prefix + "resuming the shear from the checkpoint\n")
        consolidation = json.loads(consolidation_file.read_text())
    else:
        if saved is not None:
            say(prefix + "resuming the consolidation from the checkpoint\n")
        consolidation = yield from test.consolidation(progress=lambda m: say(prefix + m), checkpoint=checkpoint,
                                                      checkpoint_every_s=checkpoint_interval(),
                                                      continue_from=continue_from)
        atomic_write_text(consolidation_file, json.dumps(consolidation))
        if checkpoint is not None:  # the consolidation's: the shear starts from the state now
            checkpoint.unlink(missing_ok=True)
        continue_from = None
    frame = yield from test.shearing(run_dir / "shear.csv", progress=lambda m: say(prefix + m), checkpoint=checkpoint,
                                     checkpoint_every_s=checkpoint_interval(),
                                     snapshots=run_dir / "snapshots" if case.test.snapshot_every_strain > 0 else None,
                                     continue_from=continue_from)
    result = curve_summary(frame, sigma_kpa * 1e3)
    result.update({"consolidation": consolidation, "largest_overlap": test.sim.largest_overlap(),
                   "shear_speed": test.shear_speed, "dt": test.sim.dt,
                   "steps": test.sim.step_count, "wall_seconds_this_process": time.perf_counter() - started,
                   "spheres": test.sim.n, "clumps": test.sim.n_clumps,
                   "blocks_crushed": int((~test.whole_blocks()).sum()),
                   "density_scale": test.sim.scene.density_scale})
    atomic_write_text(run_dir / "result.json", json.dumps(result, indent=2, default=float))
    if checkpoint is not None:
        checkpoint.unlink(missing_ok=True)
    say(prefix + f"peak {result['peak_shear_stress'] / 1e3:.2f} kPa at strain {result['strain_at_peak']:.3f}\n")
    return result


def progress_printer(every: float = 10.0):
    """Progress on stderr: one updating line on a terminal, else a line every `every` s."""
    tty = sys.stderr.isatty()
    last = [0.0]

    def say(message: str) -> None:
        final = message.endswith("\n")
        now = time.perf_counter()
        if not final and now - last[0] < (0.2 if tty else every):
            return
        last[0] = now
        if tty:
            sys.stderr.write("\r\033[K" + message.rstrip("\n") + ("\n" if message.endswith("\n") else ""))
        else:
            sys.stderr.write(message.rstrip("\n") + "\n")
        sys.stderr.flush()
    return say
