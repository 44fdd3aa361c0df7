"""Twin data: "measured" curves made by the model with an effect switched on at a strength
the diagnosis is not told, from another packing seed, with measurement noise on the shear
stress (Gaussian, a stated fraction of each curve's peak). The truth is written beside
the data (truth.json), for the validation to score against; the diagnosis never reads it.
With `fields`, the twin also writes each normal stress's end-of-shear height profile
(tidem/gap/regions.py), as observed fields.

A twin made by YADE (`engine="yade"`) is a model the diagnosis did not make: the same case
with the effect's overrides and packing seed, its sample built by tidem and sheared by
YADE 2023.02a through the cross-check's scene (tidem/crosscheck/direct_shear.py), the
effect switched on in YADE's own terms (the moment law and etaRoll for rolling
resistance, CohFrictMat's cohesion, the facets' friction, the split box's gap, the shear
speed), its curves differing from tidem's in many small ways at once (the facet stiffness,
the contact detection, the integration order)."""
from __future__ import annotations

import json
from pathlib import Path

from tidem.gap.model import output_overrides
from tidem.io.atomic import atomic_write_text
from tidem.lab.observed import observed_from_run
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

TWIN_SEED = 1000   # a packing seed the diagnosis's own seeds (case seed, +1, +2, ...) do not reach
NOISE = 0.02


def twin_spec(case_data: dict, overrides: dict, seed: int = TWIN_SEED, sigmas=(), fields: bool = False) -> RunSpec:
    """The twin's run: the case with `overrides` (the hidden effect) at packing seed `seed`."""
    return RunSpec(case_data, {**output_overrides(fields), **overrides, "test.seed": int(seed)}, tuple(sigmas))


def write_twin(spec: RunSpec, run_dir: Path, out: Path, truth: dict, noise: float = NOISE,
               noise_seed: int = 0, sample_report: dict | None = None) -> Path:
    """The observed data of a finished twin run: OUT/observed.toml (+ CSVs) and OUT/truth.json;
    with its `sample_report`, each specimen's void ratio and height stated in the index."""
    index = observed_from_run(run_dir, Path(out) / "observed.toml", noise=noise, seed=noise_seed,
                              sample_report=sample_report)
    atomic_write_text(Path(out) / "truth.json", json.dumps(
        {**truth, "overrides": spec.overrides, "noise": noise, "noise_seed": noise_seed}, indent=2))
    return index


ENGINES = ("tidem", "yade")


def make_yade_twin(spec: RunSpec, out: Path, truth: dict, noise: float = NOISE, noise_seed: int = 0,
                   yade: str = "yade", threads: int = 2, state: bool = False) -> Path:
    """The twin's curves made by YADE (module docstring) in OUT/yade/, its observed data in OUT
    (with `state`, each specimen's void ratio and height stated)."""
    import dataclasses

    from geometry.sample import cached_sample
    from tidem.crosscheck.direct_shear import run_yade
    from tidem.engine import backend
    from tidem.protocol.direct_shear import DirectShearTest
    case = spec.case()
    backend.init("cpu")
    sample, _, _ = cached_sample(case)
    tests = [DirectShearTest(case, sample, sigma * 1e3) for sigma in spec.sigmas()]  # their dt, box and speed
    out.mkdir(parents=True, exist_ok=True)
    run_yade(case, sample, tests, out, yade, threads)
    atomic_write_text(out / "yade" / "case.json", json.dumps(dataclasses.asdict(case), default=list))
    return write_twin(spec, out / "yade", out, {**truth, "engine": "yade"}, noise, noise_seed,
                      sample.report if state else None)


def make_twin(case_data: dict, overrides: dict, out: str | Path, truth: dict, seed: int = TWIN_SEED,
              noise: float = NOISE, sigmas=(), cache: str | Path | None = None, jobs: int | None = None,
              scheduler: str | None = None, fields: bool = False, engine: str = "tidem", state: bool = False) -> Path:
    """Run the twin (tidem: the sweep executor, cached; yade: make_yade_twin) and write its
    observed data (with `state`, each specimen's void ratio and height); returns the index."""
    out = Path(out)
    cache = Path(cache or out / "runs")
    if engine not in ENGINES:
        raise ValueError(f"--engine {engine!r}: one of {', '.join(ENGINES)}")
    if engine == "yade" and fields:
        raise ValueError("--fields: a YADE twin has no particle snapshots to take profiles from")
    spec = twin_spec(case_data, overrides, seed, sigmas, fields)
    spec.case()  # a bad override fails before the run
    if engine == "yade":
        return make_yade_twin(spec, out, truth, noise, state=state)
    return tidem_twin(spec, cache, out, truth, noise, jobs=jobs, scheduler=scheduler, state=state)


def tidem_twin(spec: RunSpec, cache: Path, out: Path, truth: dict, noise: float = NOISE, noise_seed: int = 0,
               jobs: int | None = None, scheduler: str | None = None, state: bool = False) -> Path:
    """The twin's run by the sweep executor (read back from `cache` when it is there) and its
    observed data in OUT (with `state`, each specimen's void ratio and height from the run's
    sample report); returns the index."""
    record = run_sweep([spec], cache, jobs, scheduler)[0]
    if record["status"] != "done":
        raise RuntimeError(f"the twin run failed: {record['error']}")
    run_dir = cache / spec.key() / "run"
    report = json.loads((run_dir / "summary.json").read_text())["sample"] if state else None
    return write_twin(spec, run_dir, out, truth, noise, noise_seed, report)
