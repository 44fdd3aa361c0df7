"""Calibration of micro-parameters against measured shear curves (the paper's manual
fit of friction, cohesion and the soil-rock interface, done by an optimizer).

Observed data: an index of measured curves (tidem/lab/observed.py).

Loss (stated): for each calibration normal stress, the model's shear stress at the
observed strains minus the observed, divided by the observed peak ("curve"), (when
observed) the same for the normal displacement divided by its largest observed
magnitude ("dilation"), and the model's peak over the observed peak, minus 1 ("peak");
each curve's residuals are weighted by 1/sqrt(its point count), so every curve counts the
same, and each part by the user's weight (WEIGHTS, `--weights peak=1,curve=0`: fit the
peaks alone). With several packing seeds (`--seeds`) every seed's residuals enter, each
over sqrt(seeds): the fit is that of the seeds' mean. scipy.optimize.least_squares (dogbox trust region)
minimises the sum of squares over the parameters scaled to [0, 1] within their
bounds; the Jacobian is a central difference of half-width `step` (10 % of each
range: a DEM's response is smooth only at that scale, below it the run-to-run
scatter of a chaotic packing dominates), its runs done in parallel by the sweep
executor (cached: no point is run twice). Uncertainty: the
Gauss-Newton covariance s^2 (J^T J)^-1 at the fit, s^2 = 2 cost / (residuals -
parameters), and, with several seeds, the packings' scatter: each seed's own Gauss-Newton
step from the fit, u_k = u* - J_k^+ r_k (J_k, r_k its Jacobian and residuals), whose
standard deviation over the seeds is how far one packing moves the fitted value
(`std_packing`); the fitted value's standard error is sqrt(std_curvature^2 +
std_packing^2 / seeds).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import tomli_w
from scipy.optimize import least_squares

from tidem.case import CaseError
from tidem.io.atomic import atomic_write_text
from tidem.lab.observed import Observed, check_same_box, read_observed
from tidem.lab.repeats import repeat_scatter
from tidem.lab.specimen import reachable_specimens, specimen_overrides, sweep_curves
from tidem.sweep.spec import RunSpec


def parse_bounds(texts: list[str]) -> dict[str, tuple[float, float]]:
    """--params name=lo:hi,... as {name: (lo, hi)}."""
    bounds = {}
    for text in ",".join(texts).split(","):
        name, sep, span = text.partition("=")
        lo, colon, hi = span.partition(":")
        try:
            low, high = float(lo), float(hi)
        except ValueError:
            low = high = None
        if not sep or not colon or low is None or not low < high:
            raise CaseError(f"--params {text!r}: write it as section.key=lo:hi with lo < hi")
        bounds[name.strip()] = (low, high)
    return bounds


def _shear_stress_at_observed(model: pd.DataFrame, observed: pd.DataFrame, reach: float | None = None):
    """The observed strains up to `reach` (default: as far as the model's curve goes), the
    model's shear stress there (its last value beyond its end) and the observed (Pa)."""
    strain = observed["shear_strain"].to_numpy()
    strain = strain[strain <= (model["shear_strain"].iloc[-1] if reach is None else reach)]
    tau = np.interp(strain, model["shear_strain"], model["shear_stress"])
    return strain, tau, observed["shear_stress"].to_numpy()[: len(strain)]


WEIGHTS = {"curve": 1.0, "dilation": 1.0, "peak": 0.0}  # the loss's parts and their default weights


def parse_weights(texts: list[str] | None) -> dict[str, float]:
    """--weights part=w,... over WEIGHTS (the parts not named keep their default)."""
    weights = dict(WEIGHTS)
    for text in ",".join(texts).split(",") if texts else []:
        name, sep, value = text.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = -1.0
        if not sep or name.strip() not in WEIGHTS or not number >= 0:
            raise CaseError(f"--weights {text!r}: write part=weight, part one of {', '.join(WEIGHTS)}, weight >= 0")
        weights[name.strip()] = number
    if not any(weights.values()):
        raise CaseError("--weights: every part weighs 0, nothing to fit")
    return weights


def curve_residuals(model: pd.DataFrame, observed: pd.DataFrame, reach: float | None = None,
                    weights: dict | None = None) -> np.ndarray:
    """The loss's residuals of one normal stress (module docstring) at the observed strains up
    to `reach` (a fixed strain, so that every run of a fit gives as many residuals; default:
    as far as the model's curve goes); a part of weight 0 gives no residual."""
    weights = WEIGHTS if weights is None else weights
    strain, tau, observed_tau = _shear_stress_at_observed(model, observed, reach)
    weight = 1.0 / np.sqrt(max(len(strain), 1))
    peak = np.max(np.abs(observed["shear_stress"]))
    parts = []
    if weights["curve"]:
        parts.append(weights["curve"] * (tau - observed_tau) / peak * weight)
    if weights["dilation"] and "normal_disp" in observed:
        disp = np.interp(strain, model["shear_strain"], model["normal_disp"])
        scale = max(np.max(np.abs(observed["normal_disp"])), 1e-12)
        parts.append(weights["dilation"] * (disp - observed["normal_disp"].to_numpy()[: len(strain)]) / scale * weight)
    if weights["peak"]:
        parts.append(np.array([weights["peak"] * (np.max(tau) / peak - 1.0)]))
    return np.concatenate(parts) if parts else np.zeros(0)


class Calibration:
    """The fit of `bounds` (section.key -> (lo, hi)) to the observed curves at `sigmas` (kPa)."""

    def __init__(self, case_data: dict, observed: Observed, bounds: dict, sigmas: list[float], cache: Path,
                 jobs: int | None = None, scheduler: str | None = None, step: float = 0.1, progress=None,
                 seeds: int = 1, weights: dict | None = None):
        missing = [s for s in sigmas if s not in observed.curves]
        if missing:
            raise CaseError(f"no observed curve at {missing} kPa (observed: {sorted(observed.curves)})")
        self.case_data, self.observed, self.bounds, self.sigmas = case_data, observed, bounds, list(sigmas)
        self.cache, self.jobs, self.scheduler, self.step, self.progress = Path(cache), jobs, scheduler, step, progress
        self.names = list(bounds)
        self.low = np.array([bounds[n][0] for n in self.names])
        self.span = np.array([bounds[n][1] - bounds[n][0] for n in self.names])
        self.runs = 0
        self.weights = dict(WEIGHTS if weights is None else weights)
        if not seeds >= 1:
            raise CaseError(f"--seeds {seeds}: at least 1")
        if "test.seed" in bounds:
            raise CaseError("test.seed: a packing seed is not a parameter (use --seeds)")
        centre = self._spec(np.full(len(self.names), 0.5), self.sigmas)  # bad names or ranges fail before any run
        self.seeds = [centre.case().test.seed + k for k in range(seeds)]
        self.reach = centre.case().test.shear_strain_end
        self.specimens = specimen_overrides(centre.case(), observed)
        stated = sorted({k for state in self.specimens.values() for k in state} & set(bounds))
        if stated:
            raise CaseError(f"{stated}: the observed specimens state it; it cannot also be fitted")
        if "soil.preparation_friction_deg" in bounds and any("soil.void_ratio" in v for v in self.specimens.values()):
            raise CaseError("soil.preparation_friction_deg: the observed specimens' void ratios set it; "
                            "it cannot also be fitted")
        self.specimens = reachable_specimens(case_data, self.specimens)

    def values(self, u: np.ndarray) -> dict:
        return {n: float(v) for n, v in zip(self.names, self.low + np.clip(u, 0, 1) * self.span)}

    def _spec(self, u, sigmas) -> RunSpec:
        spec = RunSpec(self.case_data, self.values(u), tuple(sigmas))
        spec.case()  # checks the overrides like a case file
        return spec

    def curves(self, points: list[np.ndarray], sigmas) -> list[list[dict]]:
        """Per point, per seed, the model's curves {sigma_kpa: frame} (runs in parallel, cached),
        each observed specimen's sample built to its stated state (tidem/lab/specimen.py)."""
        runs = [({**self.values(u), "test.seed": seed}, tuple(sigmas)) for u in points for seed in self.seeds]
        curves, new = sweep_curves(self.case_data, runs, self.specimens, self.cache, self.jobs, self.scheduler,
                                   self.progress, what="calibration run")
        self.runs += new
        n = len(self.seeds)
        return [curves[k * n:(k + 1) * n] for k in range(len(points))]

    def seed_residuals(self, curves: dict) -> np.ndarray:
        """One seed's residuals, every calibration stress, at the observed strains up to the case's
        end strain (a run may stop half a log step short of it: its last value counts there)."""
        return np.concatenate([curve_residuals(curves[s], self.observed.curves[s], self.reach, self.weights)
                               for s in self.sigmas])

    def residuals_of(self, per_seed: list[dict]) -> np.ndarray:
        """Every seed's residuals, each over sqrt(seeds) (module docstring)."""
        return np.concatenate([self.seed_residuals(c) for c in per_seed]) / np.sqrt(len(per_seed))

    def _fun(self, u):
        return self.residuals_of(self.curves([u], self.sigmas)[0])

    def _jac(self, u):
        """Central differences of half-width `step` (one-sided at a bound), all runs in one batch."""
        eye = np.eye(len(u))
        ups = [np.minimum(u + self.step * eye[k], 1.0) for k in range(len(u))]
        downs = [np.maximum(u - self.step * eye[k], 0.0) for k in range(len(u))]
        curves = self.curves(ups + downs, self.sigmas)
        n = len(u)
        return np.stack([(self.residuals_of(curves[k]) - self.residuals_of(curves[n + k])) / (ups[k][k] - downs[k][k])
                         for k in range(n)], axis=1)

    def fit(self, start: dict | None = None, max_evaluations: int = 12) -> dict:
        """Fitted values, their standard errors and the fit's residual norm."""
        u0 = np.full(len(self.names), 0.5) if start is None else np.array(
            [(start[n] - lo) / sp for n, lo, sp in zip(self.names, self.low, self.span)])
        result = least_squares(self._fun, u0, jac=self._jac, bounds=(0.0, 1.0), method="dogbox",
                               max_nfev=max_evaluations, x_scale=1.0)
        dof = max(len(result.fun) - len(u0), 1)
        s2 = 2 * result.cost / dof
        try:
            covariance = s2 * np.linalg.inv(result.jac.T @ result.jac)
            std = np.sqrt(np.diag(covariance)) * self.span
        except np.linalg.LinAlgError:
            std = np.full(len(u0), np.inf)
        packing = self._packing_std(result)
        total = std if packing is None else np.sqrt(std ** 2 + packing ** 2 / len(self.seeds))
        return {"values": self.values(result.x), "std": dict(zip(self.names, map(float, total))),
                "std_curvature": dict(zip(self.names, map(float, std))),
                "std_packing": None if packing is None else dict(zip(self.names, map(float, packing))),
                "seeds": self.seeds,
                "rms_residual": float(np.sqrt(np.mean(result.fun ** 2))), "optimizer_status": int(result.status),
                "optimizer_message": str(result.message), "function_evaluations": int(result.nfev),
                "u": result.x.tolist()}


    def _packing_std(self, result) -> np.ndarray | None:
        """The packings' scatter of the fitted values (packing_scatter), in the parameters' units;
        None for one seed."""
        if len(self.seeds) < 2:
            return None
        per_seed = self.curves([result.x], self.sigmas)[0]  # cached: the fit's last evaluation
        return packing_scatter(result.jac, [self.seed_residuals(c) for c in per_seed]) * self.span


def packing_scatter(jac: np.ndarray, residuals: list[np.ndarray]) -> np.ndarray:
    """The standard deviation (ddof 1) over the seeds of each seed's Gauss-Newton step from the
    fit, -J_k^+ r_k: jac is the stacked residuals' Jacobian (each seed's block over
    sqrt(seeds), as residuals_of stacks them), residuals each seed's own at the fit."""
    n, rows = len(residuals), len(residuals[0])
    steps = [np.linalg.lstsq(jac[k * rows:(k + 1) * rows] * np.sqrt(n), -r, rcond=None)[0]
             for k, r in enumerate(residuals)]
    return np.std(np.array(steps), axis=0, ddof=1)


def curve_errors(model: pd.DataFrame, observed: pd.DataFrame) -> dict:
    """Relative RMS error of the shear stress curve and the relative peak error."""
    strain, tau, observed_tau = _shear_stress_at_observed(model, observed)
    peak = float(np.max(observed["shear_stress"]))
    return {"curve_rms_relative": float(np.sqrt(np.mean((tau - observed_tau) ** 2)) / peak),
            "peak_relative_error": float(model["shear_stress"].max() / peak - 1.0)}


def calibrate(case_data: dict, observed_path: str | Path, bounds: dict, out: Path, holdout_kpa=(),
              jobs: int | None = None, scheduler: str | None = None, max_evaluations: int = 12,
              start: dict | None = None, progress=None, seeds: int = 1, weights: dict | None = None) -> dict:
    """Fit `bounds` on the observed normal stresses not held out, predict the held-out ones;
    writes OUT/calibration.json, OUT/fit_calibration.png, OUT/fit_holdout.png and OUT/fitted.toml (the
    case with the fitted values, for `run` and `gap diagnose`); returns the report. A value at a
    bound has no standard error (at_bound: the curves asked for a value beyond it)."""
    import matplotlib.pyplot as plt

    from tidem.report.plots import curves_figure
    observed = read_observed(observed_path)
    check_same_box(RunSpec(case_data).case(), observed)
    holdout = [float(s) for s in holdout_kpa]
    unknown = [s for s in holdout if s not in observed.curves]
    if unknown:
        raise CaseError(f"--holdout-sigma {unknown}: no observed curve there (observed: {sorted(observed.curves)})")
    sigmas = [s for s in sorted(observed.curves) if s not in holdout]
    if not sigmas:
        raise CaseError("every observed normal stress is held out: nothing to calibrate on")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fitter = Calibration(case_data, observed, bounds, sigmas, out / "runs", jobs, scheduler, progress=progress,
                         seeds=seeds, weights=weights)
    fit = fitter.fit(start, max_evaluations)
    u = np.array(fit["u"])
    at = {n: at_bound(fit["values"][n], bounds[n]) for n in fitter.names}
    report = {"parameters": {n: {"value": fit["values"][n], "std": None if at[n] else fit["std"][n],
                                 "std_packing": None if at[n] or fit["std_packing"] is None else fit["std_packing"][n],
                                 "bounds": list(bounds[n]), "at_bound": at[n]} for n in fitter.names},
              "seeds": fitter.seeds, "weights": fitter.weights,
              "calibration_sigmas_kpa": sigmas, "holdout_sigmas_kpa": holdout, "fit": fit,
              "observed_repeats": {f"{s:g}": r for s, r in repeat_scatter(observed.repeats).items()},
              "loss": "shear stress (and normal displacement) residuals at the observed strains over the observed "
                      "peak (largest displacement), each curve weighted by 1/sqrt(points)"}
    for part, part_sigmas in (("calibration", sigmas), ("holdout", holdout)):
        if not part_sigmas:
            continue
        per_seed = fitter.curves([u], part_sigmas)[0]
        model = per_seed[0]
        report[part] = {f"{s:g}": _errors_over_seeds([c[s] for c in per_seed], observed.curves[s]) for s in part_sigmas}
        plt.close(curves_figure(model, out / f"fit_{part}.png", observed={s: observed.curves[s] for s in part_sigmas},
                                title=f"fitted {part}: tidem (lines), observed (circles)"))
    report["runs"] = fitter.runs
    fitted = RunSpec(case_data, fit["values"]).resolved_data()
    fitted["name"] = f"{case_data.get('name', 'case')}-fitted"
    atomic_write_text(out / "fitted.toml", "# the case with the calibrated values (tidem calibrate)\n"
                      + tomli_w.dumps(fitted))
    report["fitted_case"] = str(out / "fitted.toml")
    atomic_write_text(out / "calibration.json", json.dumps(report, indent=2))
    return report


def _errors_over_seeds(models: list[pd.DataFrame], observed: pd.DataFrame) -> dict:
    """curve_errors of each seed's curve, averaged, with each seed's peak error."""
    errors = [curve_errors(m, observed) for m in models]
    return {"curve_rms_relative": float(np.mean([e["curve_rms_relative"] for e in errors])),
            "peak_relative_error": float(np.mean([e["peak_relative_error"] for e in errors])),
            "peak_relative_errors": [e["peak_relative_error"] for e in errors]}


BOUND_SHARE = 1e-3  # a fitted value this close to a bound, as a share of its range, sits at the bound


def at_bound(value: float, bounds: tuple[float, float]) -> str | None:
    """"low" or "high" where the fitted value sits at that bound (the curves asked for more), else None."""
    low, high = bounds
    if value <= low + BOUND_SHARE * (high - low):
        return "low"
    if value >= high - BOUND_SHARE * (high - low):
        return "high"
    return None
