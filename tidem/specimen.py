"""The observed specimens' states (tidem/observed.py: each curve's stated void ratio or dry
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

The preparation reaches a void ratio only from its densest state upwards (the sample's
report says which it reached): a state denser than that is built as dense as it goes, and
the diagnosis's report sets the stated state beside the one reached.
"""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from tidem.case import RANGES, Case, CaseError
from tidem.observed import Observed
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

STATE_OVERRIDES = ("soil.void_ratio", "box.height")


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
