"""The scale against which a gap is stated: the model's own scatter between packing seeds,
plus the measurement noise when the user states it.

scale_f = max( sqrt((1 + 1/n) pooled_std_f^2 + noise_std_f^2), FLOOR x |model mean_f| )

pooled_std: the scatter of runs that differ only in their packing seed (n seeds, sample
standard deviation, ddof 1), pooled over the normal stresses: a feature's coefficient of
variation is the RMS of its coefficients of variation at each normal stress (a few seeds
give a poor spread at any one stress; one per feature and stress would let a feature that
happens to agree over the seeds turn any difference into a huge gap). The envelope's c and
phi are not pooled. (1 + 1/n): the observation is one more draw, compared with the mean of
n. noise_std: the standard deviation of f over NOISE_DRAWS copies of the model's curve
with Gaussian noise of the stated fraction of each curve's peak added to the shear stress
(the noise model of the twin data). FLOOR: a DEM feature is never taken as known better
than 1 % of its value. Region features (tidem/gap/regions.py: a displacement ratio, a
rotation in rad, either of which may be near 0 in a layer) and the shape features that may
be 0 (softening, the peak and contraction positions, the contraction: ABSOLUTE_FLOORS of
tidem/gap/features.py) pool their standard deviation itself over the normal stresses
(RMS), not a coefficient of variation, and are never taken as known better than
REGION_FLOOR or their ABSOLUTE_FLOORS.

Null gaps (seed_null_gaps): each packing seed's curves, with the stated noise, taken as the
observation against the other seeds: the gap index a packing alone makes. A seed's scatter
has heavy tails (one packing of a few hundred grains may lock late), so a fixed threshold
on the gap index calls such a packing a gap; the diagnosis asks for more than the largest
null gap.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from tidem.gap.features import ABSOLUTE_FLOORS, features_of, is_region, split_key
from tidem.gap.where import gap_index
from tidem.lab.observed import with_noise

FLOOR = 0.01
REGION_FLOOR = 0.01  # of a displacement ratio (-) or a rotation (rad)
NOISE_DRAWS = 64


def seed_statistics(per_seed: list[dict[str, float]]) -> tuple[dict, dict]:
    """Mean and standard deviation (ddof 1) of each feature over the seeds' feature dicts."""
    keys = per_seed[0].keys()
    values = {k: np.array([f[k] for f in per_seed], float) for k in keys}
    mean = {k: float(np.mean(v)) for k, v in values.items()}
    std = {k: float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for k, v in values.items()}
    return mean, std


def noise_std(curves: dict[float, pd.DataFrame], noise: float, box_length: float, seed: int = 0) -> dict:
    """Standard deviation of each feature when Gaussian noise of `noise` x each curve's peak
    is added to its shear stress (0 for every feature when noise is 0)."""
    clean = features_of(curves, box_length)
    if noise <= 0:
        return {k: 0.0 for k in clean}
    rng = np.random.default_rng(seed)
    draws = []
    for _ in range(NOISE_DRAWS):
        draws.append(features_of({s: with_noise(f, noise, rng) for s, f in curves.items()}, box_length))
    values = {k: np.array([d[k] for d in draws]) for k in clean}
    return {k: float(np.std(v[np.isfinite(v)], ddof=1)) if np.isfinite(v).sum() > 1 else 0.0
            for k, v in values.items()}


def pooled_std(mean: dict, seed_std: dict, pool: tuple[dict, dict] | None = None) -> dict:
    """Seed scatter pooled over the normal stresses (module docstring); `pool`: the (mean,
    seed_std) whose normal stresses give the coefficients of variation (default these)."""
    pool_mean, pool_std = pool or (mean, seed_std)
    pooled = {}  # per name: coefficients of variation, or standard deviations of region features
    for k in pool_mean:
        name, sigma = split_key(k)
        if sigma is None or not np.isfinite(pool_std[k]):
            continue
        if _absolute(name):
            pooled.setdefault(name, []).append(pool_std[k])
        elif abs(pool_mean[k]) > 0:
            pooled.setdefault(name, []).append(pool_std[k] / abs(pool_mean[k]))
    rms = {name: float(np.sqrt(np.mean(np.square(r)))) for name, r in pooled.items()}

    def pooled_of(k):
        name, sigma = split_key(k)
        if sigma is None:
            return seed_std[k]
        return rms.get(name, 0.0) * (1.0 if _absolute(name) else abs(mean[k]))
    return {k: pooled_of(k) for k in mean}


def _absolute(name: str) -> bool:
    """A feature whose scatter is pooled as a standard deviation, not relative to its value."""
    return is_region(name) or name in ABSOLUTE_FLOORS


def _floor(name: str, mean: float) -> float:
    """The least scale of a feature (module docstring)."""
    if is_region(name):
        return REGION_FLOOR
    return ABSOLUTE_FLOORS.get(name, FLOOR * abs(mean))


def gap_scale(mean: dict, seed_std: dict, noise: dict, seeds: int, pool: tuple[dict, dict] | None = None) -> dict:
    """scale_f of the module docstring, for every feature of `mean` (pool: see pooled_std)."""
    pooled = pooled_std(mean, seed_std, pool)
    return {k: max(float(np.sqrt((1 + 1 / seeds) * pooled[k] ** 2 + noise.get(k, 0.0) ** 2)),
                   _floor(split_key(k)[0], mean[k]), 1e-300) for k in mean}


def mean_and_scale(per_seed: list[dict[float, pd.DataFrame]], sigmas: list[float], noise: float,
                   box_length: float) -> tuple[dict, dict]:
    """The seeds' mean features at `sigmas` and their scale_f, the coefficients of variation
    pooled over all the normal stresses the seeds' curves hold."""
    pool = seed_statistics([features_of(c, box_length) for c in per_seed])
    mean, std = seed_statistics([features_of({s: c[s] for s in sigmas}, box_length) for c in per_seed])
    noisy = noise_std({s: per_seed[0][s] for s in sigmas}, noise, box_length)
    return mean, gap_scale(mean, std, noisy, len(per_seed), pool=pool)


def noisy_seed_features(per_seed: list[dict[float, pd.DataFrame]], calibration: list[float], noise: float,
                        box_length: float, seed: int = 0) -> list[dict]:
    """Each seed's features at the calibration stresses, the stated noise added to its
    curves as in an observation (one draw per seed, in the seeds' order)."""
    rng = np.random.default_rng(seed)
    return [features_of({s: with_noise(own[s], noise, rng) for s in calibration}, box_length) for own in per_seed]


def seed_null_residuals(per_seed: list[dict[float, pd.DataFrame]], calibration: list[float], noise: float,
                        box_length: float, noisy: list[dict] | None = None) -> list[tuple[dict, dict]]:
    """Each seed's curves at the calibration stresses (noisy: their noisy_seed_features,
    drawn here when not given) taken as the observation against the other seeds: (gap =
    observed - their mean, their scale) per feature, one pair per seed; needs 3 seeds or more."""
    nulls = []
    for k, observed in enumerate(noisy or noisy_seed_features(per_seed, calibration, noise, box_length)):
        mean, scale = mean_and_scale(per_seed[:k] + per_seed[k + 1:], calibration, noise, box_length)
        nulls.append(({f: observed[f] - mean[f] for f in mean if f in observed}, scale))
    return nulls


def seed_null_gaps(nulls: list[tuple[dict, dict]]) -> list[float]:
    """The gap index of each seed's null residual (seed_null_residuals; module docstring)."""
    return [gap_index({f: g / scale[f] for f, g in gap.items() if np.isfinite(g)}) for gap, scale in nulls]
