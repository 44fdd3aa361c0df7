"""Profiles over height and the width of a localized band in them.

Criterion (stated, reproducible): the profile (a mean per height bin) is
smoothed by a running mean over three bins; its baseline is the median of the
bins in the lowest and the highest quarter of the height; the band is the
contiguous run of bins around the profile's maximum whose excess over the
baseline is at least half the maximum excess (full width at half maximum), its
edges interpolated linearly between bin centres.
"""
from __future__ import annotations

import numpy as np


def height_profile(z: np.ndarray, values: np.ndarray, bottom: float, top: float,
                   bin_height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin centres (m), mean of `values` per bin (NaN where empty) and counts, over [bottom, top]."""
    n_bins = max(1, int(round((top - bottom) / bin_height)))
    edges = np.linspace(bottom, top, n_bins + 1)
    index = np.clip(np.digitize(z, edges) - 1, 0, n_bins - 1)
    counts = np.bincount(index, minlength=n_bins)
    sums = np.bincount(index, weights=values, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return 0.5 * (edges[1:] + edges[:-1]), mean, counts


def band_width(centres: np.ndarray, profile: np.ndarray) -> dict:
    """Width (m), lower and upper edge (m), peak height (m), baseline and peak excess
    of the band in a height profile (criterion in the module docstring); width NaN
    when the profile has no excess over its baseline (beyond rounding)."""
    filled = _fill_gaps(centres, profile)
    smooth = np.convolve(np.pad(filled, 1, mode="edge"), np.ones(3) / 3, mode="valid")
    n = len(smooth)
    quarter = max(1, n // 4)
    baseline = float(np.median(np.concatenate([smooth[:quarter], smooth[-quarter:]])))
    excess = smooth - baseline
    k = int(np.argmax(excess))
    peak = float(excess[k])
    nan = {"width": float("nan"), "lower": float("nan"), "upper": float("nan"),
           "peak_z": float(centres[k]), "baseline": baseline, "peak_excess": peak}
    if not peak > 1e-9 * np.max(np.abs(smooth)):  # flat (to rounding): no band
        return nan
    half = 0.5 * peak
    lo = k
    while lo > 0 and excess[lo - 1] >= half:
        lo -= 1
    hi = k
    while hi < n - 1 and excess[hi + 1] >= half:
        hi += 1
    lower = _crossing(centres, excess, lo, lo - 1, half) if lo > 0 else centres[0]
    upper = _crossing(centres, excess, hi, hi + 1, half) if hi < n - 1 else centres[-1]
    return {"width": float(upper - lower), "lower": float(lower), "upper": float(upper),
            "peak_z": float(centres[k]), "baseline": baseline, "peak_excess": peak}


def _crossing(centres, excess, inside: int, outside: int, level: float) -> float:
    """Height between two bin centres where the excess crosses level, linearly."""
    a, b = excess[inside], excess[outside]
    f = (a - level) / (a - b) if a != b else 0.5
    return float(centres[inside] + f * (centres[outside] - centres[inside]))


def _fill_gaps(centres, profile):
    """Empty bins (NaN) filled by linear interpolation from their neighbours."""
    ok = np.isfinite(profile)
    if not ok.any():
        return np.zeros_like(profile)
    return np.interp(centres, centres[ok], profile[ok])
