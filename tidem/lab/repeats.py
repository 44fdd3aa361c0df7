"""The scatter of repeated measurements (several packings of a model, several specimens of a
laboratory at one normal stress): mean, sample standard deviation, count."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd


def mean_std(values) -> dict:
    """Mean, sample standard deviation (None below 2 values) and count of the finite values."""
    finite = np.array([v for v in values if v is not None and math.isfinite(v)], float)
    if not len(finite):
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(finite.mean()), "std": float(finite.std(ddof=1)) if len(finite) > 1 else None,
            "n": len(finite)}


def mean_curve(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """The repeats' mean curve: at the first repeat's strains up to the end of the shortest, each
    repeat's shear stress (and normal_disp, where every repeat has it) interpolated there and
    averaged. One frame is returned as it is."""
    if len(frames) == 1:
        return frames[0]
    end = min(float(f["shear_strain"].iloc[-1]) for f in frames)
    strain = frames[0]["shear_strain"].to_numpy()
    strain = strain[strain <= end]
    columns = ["shear_stress"] + (["normal_disp"] if all("normal_disp" in f for f in frames) else [])
    mean = {c: np.mean([np.interp(strain, f["shear_strain"], f[c]) for f in frames], axis=0) for c in columns}
    curve = pd.DataFrame({"shear_strain": strain, **mean})
    curve.attrs.update(frames[0].attrs)
    return curve


def repeat_scatter(repeats: dict[float, list[pd.DataFrame]]) -> dict[float, dict]:
    """Per normal stress (kPa) with two or more repeats: their peaks (Pa), the peaks' mean and
    sample standard deviation (Pa), and their spread (max - min) over the mean."""
    scatter = {}
    for sigma, frames in sorted(repeats.items()):
        if len(frames) < 2:
            continue
        peaks = [float(f["shear_stress"].max()) for f in frames]
        stat = mean_std(peaks)
        scatter[sigma] = {"peaks": peaks, "peak_mean": stat["mean"], "peak_std": stat["std"],
                          "peak_spread": (max(peaks) - min(peaks)) / stat["mean"]}
    return scatter


def repeat_noise(repeats: dict[float, list[pd.DataFrame]]) -> float | None:
    """The noise of the repeats' mean curves as a fraction of their peak: at each normal stress
    with two or more repeats, the sample standard deviation of their shear stress at common
    strains (averaged over the strains) over the mean curve's peak, divided by the square root
    of the repeats' count; pooled (root mean square) over those stresses. None without repeats."""
    shares = []
    for frames in repeats.values():
        if len(frames) < 2:
            continue
        curve = mean_curve(frames)
        strain = curve["shear_strain"].to_numpy()
        stresses = np.array([np.interp(strain, f["shear_strain"], f["shear_stress"]) for f in frames])
        spread = float(np.mean(stresses.std(axis=0, ddof=1)))
        shares.append(spread / float(curve["shear_stress"].max()) / math.sqrt(len(frames)))
    return float(np.sqrt(np.mean(np.square(shares)))) if shares else None
