"""The observed specimens' states (tidem/lab/observed.py: each curve's stated void ratio or dry
density and height) as the case overrides that build the model's sample to them, and a
sweep's runs grouped by specimen: the normal stresses whose specimens share a state share
one sample, each other state gets its own.

A stated void ratio is the whole specimen's, voids over all solids (soil and rock), as a
laboratory measures it; a dry density (kg/m3) is the solids' mass over the specimen's
volume. The case's ``soil.void_ratio`` is the soil matrix's (voids over the soil solids in
the volume the blocks leave, geometry/sample.py), so with rock content c (block volume over
sample volume) the soil solids' volume fraction is

    f = 1 / (1 + e) - c                                       from a void ratio e
    f = (rho_d - c rho_rock) / rho_soil                       from a dry density rho_d

and the case's void ratio is (1 - c - f) / f; without rock it is e itself, or
rho_soil / rho_d - 1. A stated height (m) becomes ``box.height`` (the sample fills the box;
the shear plane stays at half height).

The preparation reaches a void ratio only from its densest state upwards, and that state is
denser the lower the preparation friction (soil.preparation_friction_deg): a stated void
ratio looser than the case's densest is reached at the case's own preparation friction; a
denser one (reachable_specimens) by lowering that friction, bisected between 0 and the case's
value on the case's own packing seed (PREPARATION_BUILDS sample builds at most, each cached
for the runs) for the largest friction whose build comes within PREPARATION_AIM of it; of the
builds made, the one with the largest friction within PREPARATION_AIM is taken, else the
nearest (the largest friction of equals); past the densest the preparation makes at 0, the
sample is built as dense as it goes. The diagnosis's report sets the stated state beside the
one reached.
"""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from tidem.case import RANGES, Case, CaseError
from tidem.lab.observed import Observed
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

PREPARATION_AIM = 0.005  # of the void ratio: how near the stated one a denser preparation's build aims
PREPARATION_BUILDS = 6   # sample builds at most per stated state denser than the case's densest


def case_void_ratio(case: Case, state: dict) -> float:
    """The case's (soil matrix) void ratio of a stated void ratio or dry density (module
    docstring); CaseError when the state leaves no room for the soil."""
    c = case.rock.content
    if "void_ratio" in state:
        fraction = 1.0 / (1.0 + state["void_ratio"]) - c
    else:
        fraction = (state["dry_density"] - c * case.rock.density) / case.soil.density
    if not 0.0 < fraction < 1.0 - c:
        stated = {k: state[k] for k in ("void_ratio", "dry_density") if k in state}
        raise CaseError(f"observed specimen {stated}: with rock content {c} the soil solids would fill "
                        f"{fraction:.3g} of the volume, outside (0, {1 - c:.3g})")
    return (1.0 - c - fraction) / fraction


def specimen_overrides(case: Case, observed: Observed) -> dict[float, dict]:
    """Per observed normal stress (kPa) with a stated state, the overrides that build the
    model's sample to it; CaseError naming the curve and the range when outside the case's."""
    overrides = {}
    for sigma, state in observed.specimens.items():
        wanted = {}
        if "void_ratio" in state or "dry_density" in state:
            wanted["soil.void_ratio"] = case_void_ratio(case, state)
        if "height" in state:
            wanted["box.height"] = state["height"]
        for dotted, value in wanted.items():
            section, _, key = dotted.partition(".")
            low, high = RANGES[section][key]
            if not low <= value <= high:
                raise CaseError(f"observed specimen at {sigma:g} kPa: {state} gives {dotted} = {value:.4g}, "
                                f"outside the allowed range [{low}, {high}]")
        overrides[sigma] = wanted
    return overrides


def _reached(case_data: dict, state: dict, friction_deg: float | None) -> float:
    """The soil void ratio that the case's sample with `state` (and the preparation friction,
    if given; else the case's own) reaches on the case's packing seed."""
    from geometry.sample import cached_sample
    from tidem.engine import backend
    overrides = state if friction_deg is None else {**state, "soil.preparation_friction_deg": friction_deg}
    backend.init("cpu")
    sample, _, _ = cached_sample(RunSpec(case_data, overrides).case())
    return sample.report["soil_matrix_void_ratio"]


def reachable_specimens(case_data: dict, specimens: dict[float, dict]) -> dict[float, dict]:
    """`specimens` (specimen_overrides) with, for each stated void ratio denser than the case's
    preparation reaches, the preparation friction that reaches it (module docstring)."""
    found: dict[str, dict] = {}
    out = {}
    for sigma, state in specimens.items():
        key = json.dumps(state, sort_keys=True)
        if key not in found:
            found[key] = dict(state)
            friction = denser_preparation(case_data, state) if "soil.void_ratio" in state else None
            if friction is not None:
                found[key]["soil.preparation_friction_deg"] = friction
        out[sigma] = found[key]
    return out


def denser_preparation(case_data: dict, state: dict) -> float | None:
    """The preparation friction (deg) in [0, the case's] that builds the state's void ratio
    (module docstring): None when the case's own build comes within PREPARATION_AIM of it or is
    the nearest of the builds; 0 when even the frictionless build stays looser (as dense as the
    preparation goes)."""
    target = state["soil.void_ratio"]
    case_friction = RunSpec(case_data, state).case().soil.preparation_friction_deg
    reached = {case_friction: _reached(case_data, state, None)}
    if reached[case_friction] <= target + PREPARATION_AIM:
        return None
    low, high = 0.0, case_friction
    reached[low] = _reached(case_data, state, low)
    if reached[low] > target + PREPARATION_AIM:
        return low
    for _ in range(PREPARATION_BUILDS - 2):
        middle = 0.5 * (low + high)
        reached[middle] = _reached(case_data, state, middle)
        low, high = (middle, high) if reached[middle] <= target + PREPARATION_AIM else (low, middle)
    within = [f for f, e in reached.items() if abs(e - target) <= PREPARATION_AIM]
    best = max(within) if within else min(reached, key=lambda f: (abs(reached[f] - target), -f))
    return None if best == case_friction else best


def specimen_specs(case_data: dict, overrides: dict, sigmas, specimens: dict) -> list[RunSpec]:
    """The runs of `sigmas` (kPa) with `overrides`: one per distinct specimen state (in the
    order of the stresses), each with that state's overrides on top; without stated states,
    the one plain run."""
    groups: dict[str, list[float]] = {}
    for sigma in sorted(sigmas):
        groups.setdefault(json.dumps(specimens.get(sigma, {}), sort_keys=True), []).append(sigma)
    return [RunSpec(case_data, {**overrides, **json.loads(state)}, tuple(group)) for state, group in groups.items()]


def read_curve(sigma_dir: Path) -> pd.DataFrame:
    """A run's shear.csv."""
    return pd.read_csv(sigma_dir / "shear.csv")


def sweep_curves(case_data: dict, variants: list[tuple[dict, tuple]], specimens: dict, cache: Path,
                 jobs: int | None, scheduler: str | None, progress=None, read=read_curve,
                 what: str = "model run") -> tuple[list[dict], int]:
    """The curves {sigma_kpa: read(sigma folder)} of each (overrides, sigmas), each specimen
    state its own run (specimen_specs), all in one batch of the sweep executor (cached), and
    how many runs were not found in the cache; RuntimeError naming the first failed run."""
    grouped = [specimen_specs(case_data, overrides, sigmas, specimens) for overrides, sigmas in variants]
    flat = [spec for specs in grouped for spec in specs]
    for spec in flat:
        spec.case()  # a bad override fails here, before any run
    records = run_sweep(flat, cache, jobs, scheduler, progress=progress)
    failed = [r for r in records if r["status"] != "done"]
    if failed:
        raise RuntimeError(f"{what} {failed[0]['overrides']} failed: {failed[0]['error']}")
    curves = [{s: read(cache / spec.key() / "run" / f"sigma_{s:g}") for spec in specs for s in spec.normal_stresses_kpa}
              for specs in grouped]
    return curves, sum(not r["cached"] for r in records)


def state_rows(observed: Observed, samples: dict[float, list[dict]]) -> list[dict]:
    """Per observed normal stress, the stated state beside the model's: the void ratio its
    samples were built to (target) and reached (mean, min and max over `samples`, the sample
    reports of its runs, geometry/sample.py), and their height (m)."""
    rows = []
    for sigma in sorted(observed.curves):
        stated, reports = observed.specimens.get(sigma, {}), samples.get(sigma, [])
        reached = [r["void_ratio"] for r in reports]
        rows.append({
            "sigma_kpa": sigma, "stated_void_ratio": stated.get("void_ratio"),
            "stated_dry_density": stated.get("dry_density"), "stated_height": stated.get("height"),
            "model_void_ratio_target": reports[0]["void_ratio_target"] if reports else None,
            "model_void_ratio": sum(reached) / len(reached) if reached else None,
            "model_void_ratio_min": min(reached, default=None), "model_void_ratio_max": max(reached, default=None),
            "model_height": sum(r["sample_height"] for r in reports) / len(reports) if reports else None})
    return rows


def runs_state(observed: Observed, sample_reports: list[dict]) -> list[dict] | None:
    """state_rows of runs whose normal stresses all shear one sample each (`tidem run`, one
    report per seed), None when the index states no specimen's state."""
    return state_rows(observed, {s: sample_reports for s in observed.curves}) if observed.specimens else None
