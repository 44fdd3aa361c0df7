"""The power to see an effect: for each registered effect, the smallest strength whose
simulated signature, taken as the gap, stands above the significance threshold of this
case, its normal stresses and its seed count (tidem/gap/diagnose.py: 2 or the seeds'
largest null gap). With d(s) the effect's change of the calibration features at strength
s (the signature, piecewise linear between its simulated strengths) and `scale` the seeds'
scatter, the gap an observation with only that effect would show is D(s) = gap index of
d(s) / scale; the detectable strength is the smallest s on a fine grid of the effect's
range with D(s) >= threshold (None: not within the range, the effect is too weak for this
sample size and seed count to be told from the packing scatter).

An effect is also named by its own matched test (tidem/gap/evidence.py) when the overall index
misses it: its test-detectable strength is the smallest s whose signature, taken as the gap,
gives the test's statistic psi(d(s) / scale) . u / max(1, S) at or above the critical value,
with the seeds' spread S that the diagnosis measured along the signature.

It is read from the signatures the diagnosis simulated anyway: no extra runs. A twin at
that strength (`gap twin --strength`) checks it; the scatter falls with the sphere count
as the features average over more contacts, so the same effect needs a smaller strength
in a larger sample.
"""
from __future__ import annotations

import numpy as np

from tidem.gap.evidence import along
from tidem.gap.where import gap_index
from tidem.gap.which import Signature

GRID_POINTS = 401


def _first_above(grid: np.ndarray, values: np.ndarray, level: float) -> float | None:
    above = np.flatnonzero(values >= level)
    return float(grid[above[0]]) if len(above) else None


def detectable_strength(signature: Signature, scale: dict, threshold: float, test: dict | None = None) -> dict:
    """The detectable strength (module docstring), its fraction of the range above the off
    strength and the gap index the effect makes at the top of its range; with the effect's
    matched test (its "spread" and "critical"), also the test-detectable strength."""
    keys = [k for k in scale if np.isfinite(scale[k]) and all(np.isfinite(c.get(k, np.nan)) for c in signature.changes)]
    s = np.array([scale[k] for k in keys])
    off, high = signature.strengths[0], signature.strengths[-1]
    grid = np.linspace(off, high, GRID_POINTS)
    z = signature.on_grid(grid, keys) / s
    index = np.array([gap_index(dict(zip(keys, row))) for row in z])
    strength = _first_above(grid, index, threshold)
    row = {"detectable_strength": strength,
           "fraction_of_range": None if strength is None else (strength - off) / (high - off),
           "gap_index_at_top": float(index[-1]), "threshold": threshold}
    if test is not None and np.linalg.norm(z[-1]) > 0:
        statistic = along(z, z[-1] / np.linalg.norm(z[-1])) / max(1.0, test["spread"])
        seen = _first_above(grid, statistic, test["critical"])
        row.update(test_detectable_strength=seen,
                   test_fraction_of_range=None if seen is None else (seen - off) / (high - off),
                   test_statistic_at_top=float(statistic[-1]), test_critical=test["critical"])
    return row


def power_table(signatures: dict[str, Signature], scale: dict, threshold: float,
                tests: dict[str, dict] | None = None) -> dict[str, dict]:
    """detectable_strength for every effect's signature (and its matched test, when given)."""
    return {name: detectable_strength(signature, scale, threshold, (tests or {}).get(name))
            for name, signature in signatures.items()}
