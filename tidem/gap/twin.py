"""Twin data: "measured" curves made by the model with an effect switched on at a strength
the diagnosis is not told, from another packing seed, with measurement noise on the shear
stress (Gaussian, a stated fraction of each curve's peak). The truth is written beside
the data (truth.json), for the validation to score against; the diagnosis never reads it.
With `fields`, the twin also writes each normal stress's end-of-shear height profile
(tidem/gap/regions.py), as observed fields."""
from __future__ import annotations

import json
from pathlib import Path

from tidem.gap.model import output_overrides
from tidem.io_atomic import atomic_write_text
from tidem.observed import observed_from_run
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

TWIN_SEED = 1000   # a packing seed the diagnosis's own seeds (case seed, +1, +2, ...) do not reach
NOISE = 0.02


def twin_spec(case_data: dict, overrides: dict, seed: int = TWIN_SEED, sigmas=(), fields: bool = False) -> RunSpec:
    """The twin's run: the case with `overrides` (the hidden effect) at packing seed `seed`."""
    return RunSpec(case_data, {**output_overrides(fields), **overrides, "test.seed": int(seed)}, tuple(sigmas))


def write_twin(spec: RunSpec, run_dir: Path, out: Path, truth: dict, noise: float = NOISE,
               noise_seed: int = 0) -> Path:
    """The observed data of a finished twin run: OUT/observed.toml (+ CSVs) and OUT/truth.json."""
    index = observed_from_run(run_dir, Path(out) / "observed.toml", noise=noise, seed=noise_seed)
    atomic_write_text(Path(out) / "truth.json", json.dumps(
        {**truth, "overrides": spec.overrides, "noise": noise, "noise_seed": noise_seed}, indent=2))
    return index


def make_twin(case_data: dict, overrides: dict, out: str | Path, truth: dict, seed: int = TWIN_SEED,
              noise: float = NOISE, sigmas=(), cache: str | Path | None = None, jobs: int | None = None,
              scheduler: str | None = None, fields: bool = False) -> Path:
    """Run the twin (sweep executor, cached) and write its observed data; returns the index."""
    out = Path(out)
    cache = Path(cache or out / "runs")
    spec = twin_spec(case_data, overrides, seed, sigmas, fields)
    spec.case()  # a bad override fails before the run
    record = run_sweep([spec], cache, jobs, scheduler)[0]
    if record["status"] != "done":
        raise RuntimeError(f"the twin run failed: {record['error']}")
    return write_twin(spec, cache / spec.key() / "run", out, truth, noise)
