"""The direct shear test: sample preparation, consolidation under a servo platen, shear to
the end strain at constant speed, logs and the Mohr-Coulomb envelope.

Outputs (docs/reference/output-files.md): ``OUT/sigma_<kPa>/shear.csv`` per normal stress
and ``OUT/summary.json``; a copy of the (cached) sample: ``OUT/sample.txt`` (x y z r
clump), ``OUT/sample.json`` (its build report), ``OUT/blocks.csv``, ``OUT/blocks.npz`` and
``OUT/blocks.obj`` (rock blocks, S-RM only).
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
import pandas as pd

from geometry.sample import Sample, cached_sample
from tidem.case import Case, check_normal_stresses
from tidem.case_scene import crushing_forces, shear_scene
from tidem.engine import InstabilityError, Simulation
from tidem.engine.ensemble import MemberView, combine, run_alone, run_together
from tidem.analysis import snapshot as snapshot_io
from tidem.engine import checkpoint as checkpoint_io
from tidem.io_atomic import atomic_write_text, remove_orphaned_temporaries
from tidem.mohr_coulomb import mohr_coulomb
from tidem.stamp import measured
from tidem.protocol.shear_box import LOWER, UPPER, ShearBox

CSV_COLUMNS = ["step", "time", "shear_disp", "shear_strain", "shear_stress", "normal_stress", "normal_disp",
               "shear_stress_lower", "inertial_number"]
CHECKPOINT_EVERY_S = 60.0  # wall seconds between checkpoints of a consolidation or a shear
CHECKPOINT_VARIABLE = "TIDEM_CHECKPOINT_EVERY_S"  # sets another interval for a run's checkpoints
ENSEMBLE_CHECKPOINT = "ensemble_checkpoint.npz"  # in the run folder: an ensemble's checkpoint
ENSEMBLE_MAX_SPHERES = 10_000  # the normal stresses' spheres in all up to which they run as one ensemble


class DirectShearTest:
    """One normal stress on one sample: consolidate, then shear (SI units)."""

    def __init__(self, case: Case, sample: Sample, normal_stress: float, simulate: bool = True):
        """simulate: build the test's Simulation (False: the caller attaches one, e.g. an
        ensemble's member, :meth:`ensemble`)."""
        check_normal_stresses([normal_stress / 1e3], "normal stress")
        self.case = case
        self.normal_stress = normal_stress
        box = case.box
        packing = sample.packing
        top = float(np.max(packing.centers[:, 2] + packing.radii))
        self.box = ShearBox(box.length, box.width, box.height, top=top + 2 * case.soil.radius_max,
                            overhang=0.3 * box.length + 2 * case.soil.radius_max, gap=box.gap)
        self.platen_height = top + 0.25 * case.soil.radius_min
        self.scene = shear_scene(case, packing, sample.block_volumes, self.box, self.platen_height)
        if simulate:
            self.attach(Simulation(self.scene))
        self.block_volumes = np.asarray(sample.block_volumes, dtype=float)
        self.crushing_force = crushing_forces(case, self.block_volumes)  # N per block
        self.target_force = normal_stress * self.box.area
        d_mean = packing.radii[packing.clumps < 0].mean() * 2
        # shear speed (relative, m/s) from the inertial number I = (v / H) d sqrt(rho / sigma), real rho;
        # with density scaling the test's own inertial number is I sqrt(density_scale)
        self.shear_speed = case.test.inertial_number * box.height / (d_mean * math.sqrt(case.soil.density / normal_stress))
        self.d_mean = d_mean
        self.consolidation_state = None  # the consolidation's state while it runs (consolidation)
        self.shear_state = None  # the shear's state while it runs (shearing)

    @classmethod
    def ensemble(cls, case: Case, sample: Sample, normal_stresses) -> tuple[Simulation, list[DirectShearTest]]:
        """One test per normal stress (Pa) on the same sample, all members of one ensemble
        Simulation (tidem/engine/ensemble.py); step them with :func:`run_together`."""
        tests = [cls(case, sample, sigma, simulate=False) for sigma in normal_stresses]
        sim = Simulation(combine([test.scene for test in tests]))
        for k, test in enumerate(tests):
            test.attach(MemberView(sim, k, test.scene))
        return sim, tests

    def attach(self, sim) -> None:
        """Run the test on `sim`: a Simulation of self.scene, or an ensemble's member of it."""
        self.sim = sim
        self.upper = [sim.wall_index(n) for n in UPPER]
        self.lower = [sim.wall_index(n) for n in LOWER]
        self.platen = sim.wall_index("platen")

    def whole_blocks(self) -> np.ndarray:
        """Per block: True while it is whole (a clump with members), False once crushed."""
        clump = self.sim.clump_ids()
        return np.bincount(clump[clump >= 0], minlength=len(self.block_volumes)) > 0

    def crush_blocks(self) -> int:
        """Crush (Simulation.release_clumps) the whole blocks whose largest normal contact
        force, from spheres or walls, reaches their crushing force (> 0; a crushed block has
        no members left, so no force); returns how many. Nothing without a crushing strength."""
        if not self.case.rock.crushing_strength_kpa:
            return 0
        sim = self.sim
        largest = np.zeros(sim.n)
        c, w = sim.contacts(), sim.wall_contacts_table()
        for ids, force in ((c["id1"], c["normal_force"]), (c["id2"], c["normal_force"]),
                           (w["sphere"], w["normal_force"])):
            np.maximum.at(largest, ids, force)
        clump = sim.clump_ids()
        members = clump >= 0
        on_block = np.zeros(len(self.block_volumes))
        np.maximum.at(on_block, clump[members], largest[members])
        crush = np.flatnonzero(on_block >= self.crushing_force)
        if len(crush):
            sim.release_clumps(crush)
        return len(crush)

    def measured_normal_stress(self) -> float:
        return float(self.sim.wall_forces()[self.platen, 2] / self.box.area)

    def consolidate(self, max_steps: int = 400_000, chunk: int = 1000, progress=None,
                    checkpoint: Path | None = None, checkpoint_every_s: float = CHECKPOINT_EVERY_S) -> dict:
        """Servo the platen down to the target stress until in tolerance and at rest
        (:meth:`consolidation`, run on the test's own Simulation)."""
        return run_alone(self.sim, self.consolidation(max_steps, chunk, progress, checkpoint, checkpoint_every_s))

    def consolidation(self, max_steps: int = 400_000, chunk: int = 1000, progress=None,
                      checkpoint: Path | None = None, checkpoint_every_s: float = CHECKPOINT_EVERY_S,
                      continue_from: dict | None = None):
        """:meth:`consolidate` as a protocol: a generator that yields the steps to run next
        and returns the consolidation's report (tidem.engine.ensemble.run_alone). The stress
        and the balance are checked after every `chunk` steps.

        With `checkpoint` (an .npz path), once checkpoint_every_s seconds of wall time have
        passed since the last save, the whole state is saved there at the next check that does
        not end the consolidation; if that file exists already, the consolidation continues
        from it instead, to bitwise the state of an uninterrupted one. `continue_from`
        ({"consolidation": self.consolidation_state, "remaining": steps left of the chunk it
        was inside}, as an ensemble's checkpoint keeps it, whose state the caller has loaded
        into the Simulation) continues from there in the same way. While it runs,
        self.consolidation_state is its state (JSON-able).
        """
        t = self.case.test
        sim = self.sim
        pending = None  # steps left of the chunk a continued state was saved inside
        if continue_from is not None or (checkpoint is not None and checkpoint.exists()):
            if continue_from is not None:
                source, state, pending = ("the ensemble's checkpoint", continue_from["consolidation"],
                                          continue_from["remaining"])
            else:
                source = f"checkpoint {checkpoint}"
                state = checkpoint_io.load(sim, checkpoint).get("consolidation", {})
            if state.get("normal_stress") != self.normal_stress:
                raise ValueError(f"{source} holds no consolidation of this test (normal stress "
                                 f"{self.normal_stress} Pa)")
        else:  # the servo and a prepared sample's bonds are set once, and the state keeps them
            max_speed = 0.02 * self.case.soil.radius_min / sim.dt
            sim.set_wall_servo("platen", (0, 0, 1), self.target_force, max_speed, t.servo_gain,
                               t.servo_integral_gain)
            if t.cohesion_stage == "prepared":
                sim.set_cohesion_now()
            state = {"normal_stress": self.normal_stress}
        self.consolidation_state = state
        error, ratio = math.inf, math.inf
        saved = time.perf_counter()
        while sim.step_count < max_steps:
            yield chunk if pending is None else pending
            pending = None
            self.crush_blocks()
            error = abs(self.measured_normal_stress() / self.normal_stress - 1.0)
            ratio = sim.unbalanced_force()
            if progress:
                progress(f"consolidation: stress error {error:.1e}, unbalanced force {ratio:.2e}")
            if error < t.consolidation_tolerance and ratio < t.unbalanced_force_max:
                break
            if checkpoint is not None and time.perf_counter() - saved >= checkpoint_every_s:
                checkpoint_io.save(sim, checkpoint, {"consolidation": state})
                saved = time.perf_counter()
        else:
            raise RuntimeError(f"consolidation at {self.normal_stress / 1e3:g} kPa did not converge in {max_steps} "
                               f"steps (stress error {error:.2e}, unbalanced force {ratio:.2e})")
        if t.cohesion_stage == "consolidated":
            sim.set_cohesion_now()
        self.consolidation_state = None
        return {"steps": sim.step_count, "stress_error": error, "unbalanced_force": ratio}

    def shear(self, out_csv: Path, progress=None, checkpoint: Path | None = None,
              checkpoint_every_s: float = CHECKPOINT_EVERY_S, snapshots: Path | None = None) -> pd.DataFrame:
        """Move the boxes apart at the shear speed to the end strain, logging to out_csv
        (:meth:`shearing`, run on the test's own Simulation)."""
        return run_alone(self.sim, self.shearing(out_csv, progress, checkpoint, checkpoint_every_s, snapshots))

    def shearing(self, out_csv: Path, progress=None, checkpoint: Path | None = None,
                 checkpoint_every_s: float = CHECKPOINT_EVERY_S, snapshots: Path | None = None,
                 continue_from: dict | None = None):
        """The shear as a protocol (a generator that yields the steps to run next and returns
        the logged curve): the boxes move apart at the shear speed to the end strain, logged to out_csv.

        With `checkpoint` (an .npz path) the whole state is saved there at the first
        log row after every checkpoint_every_s seconds of wall time (0: every row; a
        short run saves none: its first save compiles the kernel that reads the state,
        4 s on the quick case's sample, tidem/engine/checkpoint.py); if that file exists
        already, the shear continues from it instead, and (the engine being deterministic) the curve is
        the same as that of an uninterrupted shear. `continue_from` ({"shear": self.shear_state,
        "remaining": steps left of the request it was inside}, as an ensemble's checkpoint keeps
        it, whose state the caller has loaded into the Simulation) continues from there in the
        same way. With `snapshots` (a folder), a snapshot (tidem/analysis/snapshot.py) is
        written at the start, every [test] snapshot_every_strain and at the end. While it runs,
        self.shear_state is its state (JSON-able: log rows, steps done).
        """
        t, sim = self.case.test, self.sim
        end_disp = t.shear_strain_end * self.box.length
        steps_total = int(math.ceil(end_disp / (self.shear_speed * sim.dt)))
        log_steps = max(1, int(round(t.log_every_strain * self.box.length / (self.shear_speed * sim.dt))))
        inertial = (self.shear_speed / self.box.height * self.d_mean
                    * math.sqrt(self.case.soil.density * self.case.test.density_scale / self.normal_stress))
        pending = None  # steps left of the request a continued state was saved inside
        if continue_from is not None or (checkpoint is not None and checkpoint.exists()):
            if continue_from is not None:
                source, state, pending = "the ensemble's checkpoint", continue_from["shear"], continue_from["remaining"]
            else:
                source, state = f"checkpoint {checkpoint}", checkpoint_io.load(sim, checkpoint)
            if state.get("normal_stress") != self.normal_stress:
                raise ValueError(f"{source} belongs to another test: normal stress "
                                 f"{state.get('normal_stress')} Pa, not {self.normal_stress} Pa")
        else:
            half = 0.5 * self.shear_speed
            for b in self.upper:
                sim.set_wall_velocity(sim.wall_names[b], (half, 0, 0))
            for b in self.lower:
                sim.set_wall_velocity(sim.wall_names[b], (-half, 0, 0))
            state = {"normal_stress": self.normal_stress, "start_disp": sim.wall_displacements().tolist(),
                     "step0": sim.step_count, "time0": sim.time, "done": 0}
            state["rows"] = [self._row(state, inertial)]
        self.shear_state = state
        rows = state["rows"]
        snapshot_rows = max(1, int(round(t.snapshot_every_strain / t.log_every_strain)))
        if snapshots is not None:
            snapshots.mkdir(exist_ok=True)
            if len(rows) == 1:
                self._snapshot(snapshots, state, 0)
        clock, done_at_start = time.perf_counter(), state["done"]
        saved = clock
        while state["done"] < steps_total:
            n = min(log_steps, steps_total - state["done"])
            yield n if pending is None else pending
            pending = None
            self.crush_blocks()
            state["done"] += n
            rows.append(self._row(state, inertial))
            k = len(rows) - 1
            if snapshots is not None and (k % snapshot_rows == 0 or state["done"] == steps_total):
                self._snapshot(snapshots, state, k * t.log_every_strain if k % snapshot_rows == 0 else rows[-1][3])
            frame = pd.DataFrame(rows, columns=CSV_COLUMNS)
            atomic_write_text(out_csv, frame.to_csv(index=False))
            if checkpoint is not None and time.perf_counter() - saved >= checkpoint_every_s:
                checkpoint_io.save(sim, checkpoint, state)
                saved = time.perf_counter()
            if progress:
                left = (time.perf_counter() - clock) / (state["done"] - done_at_start) * (steps_total - state["done"])
                progress(f"shear strain {100 * rows[-1][3]:5.1f} % of {100 * t.shear_strain_end:g} %, "
                         f"{left:5.0f} s left")
        return pd.DataFrame(rows, columns=CSV_COLUMNS)

    def box_state(self) -> dict[str, np.ndarray]:
        """The moved box now: x range of each half, width, floor, platen and shear plane heights (m)."""
        disp = self.sim.wall_displacements()
        upper, lower = disp[self.platen, 0], disp[self.sim.wall_index("floor"), 0]
        L = self.box.length
        return {"upper_x": np.array([upper, L + upper]), "lower_x": np.array([lower, L + lower]),
                "width": np.array(self.box.width), "floor_z": np.array(disp[self.sim.wall_index("floor"), 2]),
                "platen_z": np.array(self.platen_height + disp[self.platen, 2]),
                "shear_plane_z": np.array(self.box.shear_plane)}

    def _snapshot(self, folder: Path, state: dict, nominal_strain: float) -> None:
        disp = self.sim.wall_displacements() - np.asarray(state["start_disp"])
        shear_disp = disp[self.platen, 0] - disp[self.sim.wall_index("floor"), 0]
        scalars = {"step": self.sim.step_count - state["step0"], "shear_strain": shear_disp / self.box.length,
                   "shear_disp": shear_disp, "normal_stress": self.normal_stress}
        snapshot_io.write(folder / snapshot_io.name_for(nominal_strain),
                          snapshot_io.capture(self.sim, self.block_volumes, {**self.box_state(), **scalars}))

    def _row(self, state: dict, inertial: float) -> list:
        sim = self.sim
        disp = sim.wall_displacements() - np.asarray(state["start_disp"])
        forces = sim.wall_forces()
        area = self.box.area
        shear_disp = disp[self.platen, 0] - disp[self.sim.wall_index("floor"), 0]
        row = [sim.step_count - state["step0"], sim.time - state["time0"], shear_disp, shear_disp / self.box.length,
               -forces[self.upper, 0].sum() / area, forces[self.platen, 2] / area, disp[self.platen, 2],
               forces[self.lower, 0].sum() / area, inertial]
        return [float(x) for x in row]


def curve_summary(frame: pd.DataFrame, normal_stress: float) -> dict:
    """Peak, strain at peak, residual (mean over the last 10 % of strain), dilation, servo error."""
    strain = frame["shear_strain"].to_numpy()
    tau = frame["shear_stress"].to_numpy()
    k = int(np.argmax(tau))
    tail = strain >= strain[-1] - 0.1 * strain[-1]
    servo = np.abs(frame["normal_stress"].to_numpy()[1:] / normal_stress - 1.0)
    agreement = np.abs(tau - frame["shear_stress_lower"].to_numpy())[1:]
    return {
        "sigma_n": normal_stress,
        "peak_shear_stress": float(tau[k]),
        "strain_at_peak": float(strain[k]),
        "residual_shear_stress": float(tau[tail].mean()),
        "max_dilation": float(frame["normal_disp"].max()),
        "final_shear_strain": float(strain[-1]),
        "servo_error_max": float(servo.max()) if len(servo) else None,
        "servo_error_mean": float(servo.mean()) if len(servo) else None,
        "box_force_disagreement_mean": float(agreement.mean() / max(tau[k], 1e-300)) if len(agreement) else None,
        "inertial_number": float(frame["inertial_number"].iloc[0]),
    }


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
    result.update({"consolidation": consolidation, "shear_speed": test.shear_speed, "dt": test.sim.dt,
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
