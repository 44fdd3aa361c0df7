"""Features of direct shear curves, measured or simulated, on which a sim-to-real gap is
stated: per normal stress the peak and residual shear stress, the shape of the curve
(softening after the peak, where the peak lies, the initial contraction and the dilation
rate at the peak), the initial stiffness, the maximum dilation and dilation rate and the
mean shear stress in each strain window; over the normal stresses the Mohr-Coulomb envelope
(c, phi) of the peaks; and, when a curve carries its end-of-shear height profile
(``frame.attrs["profile"]``), the region features of tidem/gap/regions.py.

Every strain measure is a fraction of the curve's own end strain, so that a test sheared
to 5 % has the same features as one sheared to 25 %: the windows are WINDOW_FRACTIONS of the
end strain (at 25 %: 0-2, 2-6, 6-12, 12-20 and 20-25 % of strain), and a measured curve's
noise is smoothed by a centred running mean over SMOOTHING_FRACTION of it (1 % of strain at
25 %), the same for model and measurement, so the two are compared alike.

A curve without a peak (one that hardens to the end, or flattens) has no strain at peak to
scatter: its peak position is the end (1). A peak counts in proportion to the softening
after it: position = p95 + (1 - p95) max(0, 1 - softening / PEAK_SOFTENING), p95 the
fraction of the end strain where the curve first reaches 95 % of its peak. So a curve that
peaks at 2 % of 5 % and softens by 15 % has position 0.4, one that hardens to the end 1; the
noise of a measured curve that hardens (2 % of its peak) softens it by about 1 %, moving its
position by a tenth of the way to p95.

A curve is a frame with shear_strain, shear_stress (Pa) and optionally normal_disp (m,
up = dilation) and shear_disp (m), as in shear.csv.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tidem.gap.regions import QUANTITIES, region_features
from tidem.protocol.mohr_coulomb import mohr_coulomb

SMOOTHING_FRACTION = 0.04                      # running-mean width, of the end strain
WINDOW_FRACTIONS = ((0.0, 0.08), (0.08, 0.24), (0.24, 0.48), (0.48, 0.8), (0.8, 1.0))  # of the end strain
RESIDUAL_TAIL = 0.1                            # residual: mean over the last 10 % of the strain (as in summary.json)
PEAK_FRACTION = 0.95                           # p95: where the curve first reaches 95 % of the peak
PEAK_SOFTENING = 0.1                           # a softening of 10 % or more after it makes a peak a full peak

# name -> (unit, what it is); a feature's key in a feature dict is "<name>@<sigma kPa>"
CURVE_FEATURES = {
    "peak": ("Pa", "peak shear stress"),
    "residual": ("Pa", "residual shear stress (mean over the last 10 % of the strain)"),
    "softening": ("-", "1 - residual / peak: how much the curve softens after its peak (0: its maximum lies in "
                       "the residual's last 10 % of the strain, no peak)"),
    "peak_position": ("-", "where the peak lies, as a fraction of the end strain (1: no peak; module docstring)"),
    "stiffness": ("Pa", "initial stiffness: secant shear modulus to half the peak (stress / strain)"),
    "contraction": ("m", "depth of the initial contraction: how far the platen goes down before it rises (0: none)"),
    "contraction_position": ("-", "where the platen is lowest, as a fraction of the end strain (0: no contraction)"),
    "max_dilation": ("m", "largest upward platen displacement"),
    "dilation_rate": ("-", "largest d(normal_disp)/d(shear_disp), the tangent of the dilation angle"),
    "dilation_rate_at_peak": ("-", "d(normal_disp)/d(shear_disp) at the peak position"),
    **{f"window_{lo:g}_{hi:g}": ("Pa", f"mean shear stress for strains in [{lo:g}, {hi:g}) of the end strain")
       for lo, hi in WINDOW_FRACTIONS},
}
# features whose scatter is stated as such, not relative to their value (they may be 0), and the
# least scatter each is taken to have: a fraction (-) or a displacement transducer's resolution (m)
ABSOLUTE_FLOORS = {"softening": 0.01, "peak_position": 0.01, "contraction_position": 0.01, "contraction": 1e-5}
ENVELOPE_FEATURES = {"cohesion": ("Pa", "Mohr-Coulomb cohesion of the peaks"),
                     "friction_deg": ("deg", "Mohr-Coulomb friction angle of the peaks")}


def smoothed(values: np.ndarray, strain: np.ndarray) -> np.ndarray:
    """Centred running mean over SMOOTHING_FRACTION of the end strain (shorter at the ends)."""
    step = float(np.median(np.diff(strain))) if len(strain) > 1 else 1.0
    half = max(0, int(round(SMOOTHING_FRACTION * float(strain[-1]) / step / 2))) if len(strain) > 1 else 0
    if half == 0:
        return values.astype(float)
    padded = np.concatenate([[0.0], np.cumsum(values, dtype=float)])
    lo = np.clip(np.arange(len(values)) - half, 0, len(values))
    hi = np.clip(np.arange(len(values)) + half + 1, 0, len(values))
    return (padded[hi] - padded[lo]) / (hi - lo)


def evenly_logged(frame: pd.DataFrame) -> pd.DataFrame:
    """The curve without points closer than half the median strain step to the point kept
    before them (a run's last, partial log step), so that slopes are taken over full steps."""
    strain = frame["shear_strain"].to_numpy(float)
    if len(strain) < 3:
        return frame
    step, keep, last = float(np.median(np.diff(strain))), [0], strain[0]
    for i in range(1, len(strain)):
        if strain[i] - last >= 0.5 * step:
            keep.append(i)
            last = strain[i]
    return frame.iloc[keep]


def curve_features(frame: pd.DataFrame) -> dict[str, float]:
    """The CURVE_FEATURES of one curve (NaN for the displacement features when it has no
    normal_disp)."""
    frame = evenly_logged(frame)
    strain = frame["shear_strain"].to_numpy(float)
    end = float(strain[-1])
    tau = smoothed(frame["shear_stress"].to_numpy(float), strain)
    k = int(np.argmax(tau))
    peak = float(tau[k])
    tail = strain >= end * (1.0 - RESIDUAL_TAIL)
    residual = float(tau[tail].mean())
    softening = max(0.0, 1.0 - residual / peak) if peak > 0 and not tail[k] else 0.0  # a maximum in the tail: none
    near_peak = int(np.nonzero(tau >= PEAK_FRACTION * peak)[0][0])
    p95 = float(strain[near_peak]) / end
    position = p95 + (1.0 - p95) * max(0.0, 1.0 - softening / PEAK_SOFTENING)
    features = {"peak": peak, "residual": residual, "softening": softening, "peak_position": position,
                "stiffness": _initial_stiffness(strain, tau, k, peak)}
    features.update(_displacement_features(frame, strain, position))
    x = strain / end - 1e-9  # the fraction of the end strain, a point on a window's edge in the upper one
    for lo, hi in WINDOW_FRACTIONS:
        inside = (x >= lo - 2e-9) & ((x < hi - 2e-9) if hi < 1.0 else (x <= 1.0))
        features[f"window_{lo:g}_{hi:g}"] = float(tau[inside].mean()) if inside.any() else math.nan
    return features


def _initial_stiffness(strain: np.ndarray, tau: np.ndarray, k: int, peak: float) -> float:
    """Secant modulus (Pa) to half the peak: the strain where the rising curve first crosses it,
    interpolated."""
    rising = np.nonzero(tau[: k + 1] >= 0.5 * peak)[0][0]
    if rising == 0:
        strain_half = strain[0] if strain[0] > 0 else np.nan
    else:
        s0, s1, t0, t1 = strain[rising - 1], strain[rising], tau[rising - 1], tau[rising]
        strain_half = s0 + (0.5 * peak - t0) / (t1 - t0) * (s1 - s0)
    return 0.5 * peak / strain_half if strain_half > 0 else math.nan


def _displacement_features(frame: pd.DataFrame, strain: np.ndarray, position: float) -> dict[str, float]:
    """contraction, contraction_position, max_dilation, dilation_rate and dilation_rate_at_peak
    from the smoothed normal_disp (m, from the start of the shear), NaN without it."""
    names = ("contraction", "contraction_position", "max_dilation", "dilation_rate", "dilation_rate_at_peak")
    if "normal_disp" not in frame or len(strain) < 3:
        return dict.fromkeys(names, math.nan)
    disp = smoothed(frame["normal_disp"].to_numpy(float), strain)
    shear_disp = frame["shear_disp"].to_numpy(float) if "shear_disp" in frame else strain
    rate = np.gradient(disp, shear_disp)
    lowest = int(np.argmin(disp))
    at_peak = int(np.argmin(np.abs(strain - position * strain[-1])))
    return {"contraction": max(0.0, float(-disp[lowest])), "contraction_position": float(strain[lowest] / strain[-1]),
            "max_dilation": float(disp.max()), "dilation_rate": float(np.max(np.diff(disp) / np.maximum(
                np.diff(shear_disp), 1e-300))), "dilation_rate_at_peak": float(rate[at_peak])}


def features_of(curves: dict[float, pd.DataFrame], shear_disp_scale: float | None = None) -> dict[str, float]:
    """All features of curves by normal stress (kPa): "<feature>@<sigma kPa>" for each curve
    and, with two or more normal stresses, the envelope's "cohesion" and "friction_deg".

    shear_disp_scale: the box length (m), to turn the strain into a shear displacement
    when a curve has no shear_disp column (the dilation rate needs it)."""
    out = {}
    for sigma in sorted(curves):
        frame = curves[sigma]
        if "shear_disp" not in frame and shear_disp_scale:
            frame = frame.assign(shear_disp=frame["shear_strain"] * shear_disp_scale)
        for name, value in curve_features(frame).items():
            out[f"{name}@{sigma:g}"] = value
        if frame.attrs.get("profile") is not None:
            for name, value in region_features(frame.attrs["profile"]).items():
                out[f"{name}@{sigma:g}"] = value
    if len(curves) >= 2:
        sigmas = np.array(sorted(curves))
        fit = mohr_coulomb(1e3 * sigmas, np.array([out[f"peak@{s:g}"] for s in sigmas]))
        out.update(cohesion=fit["cohesion"], friction_deg=fit["friction_deg"])
    return out


def split_key(key: str) -> tuple[str, float | None]:
    """"peak@13.9" -> ("peak", 13.9); "cohesion" -> ("cohesion", None)."""
    name, _, sigma = key.partition("@")
    return name, float(sigma) if sigma else None


def is_region(name: str) -> bool:
    """True for a region feature's name (tidem/gap/regions.py)."""
    return name.startswith("region_")


def region_parts(name: str) -> tuple[str, int]:
    """"region_disp_ratio_2" -> ("disp_ratio", 2)."""
    quantity, _, layer = name.removeprefix("region_").rpartition("_")
    return quantity, int(layer)


def unit_of(key: str) -> str:
    name, _ = split_key(key)
    if is_region(name):
        return QUANTITIES[region_parts(name)[0]]
    return {**CURVE_FEATURES, **ENVELOPE_FEATURES}[name][0]
