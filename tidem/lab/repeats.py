"""The scatter of repeated measurements (several packings of a model, several specimens of a
laboratory at one normal stress): mean, sample standard deviation, count."""
from __future__ import annotations

import math

import numpy as np


def mean_std(values) -> dict:
    """Mean, sample standard deviation (None below 2 values) and count of the finite values."""
    finite = np.array([v for v in values if v is not None and math.isfinite(v)], float)
    if not len(finite):
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(finite.mean()), "std": float(finite.std(ddof=1)) if len(finite) > 1 else None,
            "n": len(finite)}
