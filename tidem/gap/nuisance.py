"""Nuisance parameters: ordinary micro-parameters a user is unsure of (not unmodelled
effects), fitted to the observed curves on the calibration normal stresses before the
diagnosis, so that the effects are weighed against what remains (tidem/gap/diagnose.py).

The fit is the calibration's (tidem/sweep/calibrate.py: least squares on the shear stress
and normal displacement at the observed strains, central differences of 10 % of each
range), on the base packing seed, limited to a few evaluations (each costs 1 + 2 x the
parameter count runs). DEFAULT: the soil's friction angle (0.7 to 1.3 x the case's) and
Young's modulus (0.5 to 2 x). The sample's void ratio is a nuisance only when named with
its range: a target below what the preparation reaches changes nothing, so name one from
the reached void ratio upwards (`soil.void_ratio=0.75:0.9`).

A nuisance parameter that can mimic an effect (friction and rolling resistance both raise
the peak) absorbs some of it: the report states the fitted values beside the effect, and
the power table says how large an effect stays visible.
"""
from __future__ import annotations

import json
from pathlib import Path

from tidem.case import RANGES, Case, CaseError
from tidem.lab.observed import Observed
from tidem.sweep.calibrate import Calibration, parse_bounds

EVALUATIONS = 3


def default_bounds(case: Case) -> dict[str, tuple[float, float]]:
    """The DEFAULT nuisance parameters and ranges (module docstring), within the case's ranges."""
    s = case.soil
    friction_high = min(1.3 * s.friction_deg, RANGES["soil"]["friction_deg"][1])
    return {"soil.friction_deg": (0.7 * s.friction_deg, friction_high),
            "soil.young_mpa": (0.5 * s.young_mpa, 2.0 * s.young_mpa)}


def nuisance_bounds(case: Case, texts: list[str] | None) -> dict[str, tuple[float, float]]:
    """--nuisance: none (None or []), "default", or section.key=lo:hi ... ; CaseError for a
    name the calibration cannot set."""
    if not texts:
        return {}
    if texts == ["default"]:
        return default_bounds(case)
    return parse_bounds(texts)


def fit_nuisance(case_data: dict, observed: Observed, bounds: dict, sigmas: list[float], cache: Path,
                 jobs: int | None, scheduler: str | None, progress=None,
                 evaluations: int = EVALUATIONS) -> dict:
    """The fitted values (section.key -> value), their standard errors, the fit's RMS residual
    (the calibration's loss) and the runs it took."""
    if not 1 <= evaluations <= 50:
        raise CaseError(f"--nuisance-evaluations {evaluations}: 1 to 50")
    quiet = json.loads(json.dumps(case_data))
    quiet.setdefault("test", {})["snapshot_every_strain"] = 0.0  # curves only
    fitter = Calibration(quiet, observed, bounds, sigmas, cache, jobs, scheduler, progress=progress)
    fit = fitter.fit(max_evaluations=evaluations)
    return {"parameters": {n: {"value": fit["values"][n], "std": fit["std"][n], "bounds": list(bounds[n])}
                           for n in bounds},
            "values": fit["values"], "rms_residual": fit["rms_residual"],
            "function_evaluations": fit["function_evaluations"], "runs": fitter.runs,
            "calibration_sigmas_kpa": list(sigmas)}
