"""The power to see an effect: for each registered effect, the smallest strength whose
simulated signature, taken as the gap, stands above the significance threshold of this
case, its normal stresses and its seed count (tidem/gap/diagnose.py: 2 or the seeds'
largest null gap). With d(s) the effect's change of the calibration features at strength
s (the signature, piecewise linear between its simulated strengths) and `scale` the seeds'
scatter, the gap an observation with only that effect would show is D(s) = gap index of
d(s) / scale; the detectable strength is the smallest s on a fine grid of the effect's
range with D(s) >= threshold (None: not within the range, the effect is too weak for this
sample size and seed count to be told from the packing scatter).

It is read from the signatures the diagnosis simulated anyway: no extra runs. A twin at
that strength (`gap twin --strength`) checks it; the scatter falls with the sphere count
as the features average over more contacts, so the same effect needs a smaller strength
in a larger sample.
"""
from __future__ import annotations

import numpy as np

from tidem.gap.where import gap_index
from tidem.gap.which import Signature

GRID_POINTS = 401


def detectable_strength(signature: Signature, scale: dict, threshold: float) -> dict:
    """The detectable strength (module docstring), its fraction of the range above the off
    strength and the gap index the effect makes at the top of its range."""
    keys = [k for k in scale if np.isfinite(scale[k]) and all(np.isfinite(c.get(k, np.nan)) for c in signature.changes)]
    s = np.array([scale[k] for k in keys])
    off, high = signature.strengths[0], signature.strengths[-1]
    grid = np.linspace(off, high, GRID_POINTS)
    index = np.array([gap_index(dict(zip(keys, signature.at(x, keys) / s))) for x in grid])
    above = np.flatnonzero(index >= threshold)
    strength = float(grid[above[0]]) if len(above) else None
    return {"detectable_strength": strength,
            "fraction_of_range": None if strength is None else (strength - off) / (high - off),
            "gap_index_at_top": float(index[-1]), "threshold": threshold}


def power_table(signatures: dict[str, Signature], scale: dict, threshold: float) -> dict[str, dict]:
    """detectable_strength for every effect's signature."""
    return {name: detectable_strength(signature, scale, threshold) for name, signature in signatures.items()}
