"""Features of direct shear curves, measured or simulated, on which a sim-to-real gap is
stated: per normal stress the peak and residual shear stress, the strain at the peak, the
initial stiffness, the maximum dilation and dilation rate and the mean shear stress in
each strain window (pre-peak, peak, post-peak, residual); over the normal stresses the
Mohr-Coulomb envelope (c, phi) of the peaks; and, when a curve carries its end-of-shear
height profile (``frame.attrs["profile"]``), the region features of tidem/gap/regions.py.

A curve is a frame with shear_strain, shear_stress (Pa) and optionally normal_disp (m,
up = dilation), as in shear.csv. Measured curves are noisy: every feature is read from
the curve smoothed by a centred running mean over SMOOTHING_STRAIN of strain, the same
for model and measurement, so the two are compared alike.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tidem.gap.regions import QUANTITIES, region_features
from tidem.protocol.mohr_coulomb import mohr_coulomb

SMOOTHING_STRAIN = 0.01                       # running-mean width (strain)
WINDOWS = ((0.0, 0.02), (0.02, 0.06), (0.06, 0.12), (0.12, 0.2), (0.2, 0.25))  # strain windows
RESIDUAL_TAIL = 0.1                           # residual: mean over the last 10 % of the strain (as in summary.json)
PEAK_FRACTION = 0.95                          # the strain at peak: where the curve first reaches 95 % of the peak

# name -> (unit, what it is); a feature's key in a feature dict is "<name>@<sigma kPa>"
CURVE_FEATURES = {
    "peak": ("Pa", "peak shear stress"),
    "residual": ("Pa", "residual shear stress (mean over the last 10 % of the strain)"),
    "strain_at_peak": ("-", "shear strain where the curve first reaches 95 % of its peak (a flat top or a late "
                            "maximum does not make it jump)"),
    "stiffness": ("Pa", "initial stiffness: secant shear modulus to half the peak (stress / strain)"),
    "max_dilation": ("m", "largest upward platen displacement"),
    "dilation_rate": ("-", "largest d(normal_disp)/d(shear_disp), the tangent of the dilation angle"),
    **{f"window_{lo:g}_{hi:g}": ("Pa", f"mean shear stress for strains in [{lo:g}, {hi:g})") for lo, hi in WINDOWS},
}
ENVELOPE_FEATURES = {"cohesion": ("Pa", "Mohr-Coulomb cohesion of the peaks"),
                     "friction_deg": ("deg", "Mohr-Coulomb friction angle of the peaks")}


def smoothed(values: np.ndarray, strain: np.ndarray) -> np.ndarray:
    """Centred running mean over SMOOTHING_STRAIN (shorter at the ends)."""
    step = float(np.median(np.diff(strain))) if len(strain) > 1 else 1.0
    half = max(0, int(round(SMOOTHING_STRAIN / step / 2)))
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
    """The CURVE_FEATURES of one curve (NaN where the curve does not reach a window, or has no
    normal_disp)."""
    frame = evenly_logged(frame)
    strain = frame["shear_strain"].to_numpy(float)
    tau = smoothed(frame["shear_stress"].to_numpy(float), strain)
    k = int(np.argmax(tau))
    peak = float(tau[k])
    tail = strain >= strain[-1] * (1.0 - RESIDUAL_TAIL)
    rising = np.nonzero(tau[: k + 1] >= 0.5 * peak)[0][0]
    if rising == 0:
        strain_half = strain[0] if strain[0] > 0 else np.nan
    else:  # interpolate the strain where the rising curve crosses half the peak
        s0, s1, t0, t1 = strain[rising - 1], strain[rising], tau[rising - 1], tau[rising]
        strain_half = s0 + (0.5 * peak - t0) / (t1 - t0) * (s1 - s0)
    near_peak = int(np.nonzero(tau >= PEAK_FRACTION * peak)[0][0])
    features = {"peak": peak, "residual": float(tau[tail].mean()), "strain_at_peak": float(strain[near_peak]),
                "stiffness": 0.5 * peak / strain_half if strain_half > 0 else math.nan}
    if "normal_disp" in frame:
        disp = smoothed(frame["normal_disp"].to_numpy(float), strain)
        shear_disp = frame["shear_disp"].to_numpy(float) if "shear_disp" in frame else strain
        rate = np.diff(disp) / np.maximum(np.diff(shear_disp), 1e-300)
        features["max_dilation"] = float(disp.max())
        features["dilation_rate"] = float(rate.max()) if len(rate) else math.nan
    else:
        features["max_dilation"] = features["dilation_rate"] = math.nan
    for lo, hi in WINDOWS:
        inside = (strain >= lo) & (strain < hi)
        reached = strain[-1] >= hi - 0.5 * (strain[1] - strain[0] if len(strain) > 1 else 0.0)
        features[f"window_{lo:g}_{hi:g}"] = float(tau[inside].mean()) if inside.any() and reached else math.nan
    return features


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
