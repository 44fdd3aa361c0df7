"""Which effect explains the gap: each effect's signature (the change of every feature
when the effect is switched on at probe strengths, measured by simulation on the base
packing seed, so the packing's own noise largely cancels in the difference), the strength
that best explains the observed gap, and the share of the gap it explains.

With g_f = (observed_f - model_f) / scale_f the gap in scatter units and d_f(s) the
signature at strength s (piecewise linear between the probes, 0 at the effect's off
strength), the fitted strength minimises |g - d(s)/scale|^2 over a fine grid of the
effect's range, and the explained fraction is

    explained = 1 - |g - d(s*)/scale|^2 / |g|^2      (1: all of the gap, <= 0: none),

each squared z replaced by the Huber loss of the gap index (tidem/gap/where.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidem.gap.where import huber

GRID_POINTS = 401


@dataclass
class Signature:
    """Feature changes (same units as the features) at strengths (the effect's unit)."""

    strengths: list[float]        # ascending; an effect's first is its off strength, every change 0 there
    changes: list[dict]           # one {feature: change} per strength

    def with_point(self, strength: float, changes: dict) -> "Signature":
        """The signature with one more simulated strength (replacing one at the same strength)."""
        points = {s: c for s, c in zip(self.strengths, self.changes) if s != strength}
        points[strength] = changes
        order = sorted(points)
        return Signature(order, [points[s] for s in order])

    def scaled(self, factor: float) -> "Signature":
        """The signature with every change times `factor` (its shape kept)."""
        return Signature(list(self.strengths), [{k: factor * v for k, v in c.items()} for c in self.changes])

    def at(self, strength: float, keys: list[str]) -> np.ndarray:
        """The changes of `keys` at `strength`, linear between the probes."""
        return self.on_grid(np.array([strength]), keys)[0]

    def on_grid(self, grid: np.ndarray, keys: list[str]) -> np.ndarray:
        """The changes of `keys` at every strength of `grid`, (grid points, keys)."""
        table = np.array([[c.get(k, np.nan) for k in keys] for c in self.changes]).reshape(len(self.changes), len(keys))
        return np.column_stack([np.interp(grid, self.strengths, table[:, j]) for j in range(len(keys))]
                               ) if keys else np.zeros((len(grid), 0))


def feature_change(after: dict, before: dict) -> dict:
    """after - before, feature by feature, over the features both hold."""
    return {k: after[k] - before[k] for k in before if k in after}


def signature_of(strengths: list[float], features: list[dict]) -> Signature:
    """The signature from the features at each strength (features[0]: the off strength)."""
    return Signature(list(strengths), [feature_change(f, features[0]) for f in features])


def _loss(z: np.ndarray) -> float:
    return float(np.sum(huber(z)))


def explained_fraction(z_gap: np.ndarray, z_effect: np.ndarray) -> float:
    """1 - |g - d|^2 / |g|^2 in the Huber loss (module docstring)."""
    total = _loss(z_gap)
    return 1.0 - _loss(z_gap - z_effect) / total if total > 0 else 0.0


def fit_strength(signature: Signature, gap: dict, scale: dict) -> dict:
    """The strength that best explains `gap` (observed - model, per feature), its explained
    fraction, the Huber loss of the gap before and after (sums over the features used:
    their difference is the matched test's statistic, tidem/gap/evidence.py) and the change
    the signature predicts there (`change`, per feature, in the features' units); only
    features finite in the gap and at every probe count."""
    keys = [k for k in gap if np.isfinite(gap[k]) and all(np.isfinite(c.get(k, np.nan)) for c in signature.changes)]
    g = np.array([gap[k] / scale[k] for k in keys])
    s = np.array([scale[k] for k in keys])
    grid = np.linspace(signature.strengths[0], signature.strengths[-1], GRID_POINTS)
    d = signature.on_grid(grid, keys) / s
    misfit = np.sum(huber(g - d), axis=1)
    best = int(np.argmin(misfit))
    return {"strength": float(grid[best]), "explained_fraction": explained_fraction(g, d[best]),
            "features_used": len(keys), "loss_before": _loss(g), "loss_after": float(misfit[best]),
            "change": dict(zip(keys, d[best] * s))}


PAIR_GRID_POINTS = 81


def fit_pair(first: Signature, second: Signature, gap: dict, scale: dict) -> dict:
    """Two effects at once, their changes taken as additive: the strengths (s1, s2) on a
    PAIR_GRID_POINTS^2 grid of their ranges that minimise |g - d1(s1)/scale - d2(s2)/scale|^2
    (Huber), and the share of the gap the pair explains; features finite in the gap and both
    signatures count."""
    keys = [k for k in gap if np.isfinite(gap[k]) and all(np.isfinite(c.get(k, np.nan))
                                                         for sig in (first, second) for c in sig.changes)]
    g = np.array([gap[k] / scale[k] for k in keys])
    s = np.array([scale[k] for k in keys])
    grids = [np.linspace(sig.strengths[0], sig.strengths[-1], PAIR_GRID_POINTS) for sig in (first, second)]
    d1 = first.on_grid(grids[0], keys) / s    # (grid, features)
    d2 = second.on_grid(grids[1], keys) / s
    misfit = np.array([[_loss(g - a - b) for b in d2] for a in d1])
    i, j = np.unravel_index(int(np.argmin(misfit)), misfit.shape)
    return {"strengths": [float(grids[0][i]), float(grids[1][j])],
            "explained_fraction": explained_fraction(g, d1[i] + d2[j]), "features_used": len(keys)}
