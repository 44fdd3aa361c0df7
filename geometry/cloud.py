"""Random loose clouds of non-overlapping spheres in a box (like YADE's makeCloud)."""
from __future__ import annotations

import numpy as np

from tidem.packing import Packing


def random_cloud(lower, upper, radius_range: tuple[float, float], count: int, seed: int = 0,
                 max_tries: int = 200) -> Packing:
    """Place up to `count` spheres with radii uniform in radius_range (m) inside the box
    [lower, upper] (m) without overlap, by random sequential addition on a cell grid.

    Returns what fits: fewer spheres than asked when the box is too full
    (random sequential addition jams near a solid fraction of about 0.3).
    """
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    r_min, r_max = radius_range
    if not 0 < r_min <= r_max:
        raise ValueError(f"radius_range {radius_range} must satisfy 0 < min <= max")
    if np.any(hi - lo <= 2 * r_max):
        raise ValueError(f"box {lo.tolist()}..{hi.tolist()} is smaller than the largest sphere")
    rng = np.random.default_rng(seed)
    cell = 2 * r_max
    grid: dict[tuple, list[int]] = {}
    centers, radii = [], []
    misses = 0
    while len(radii) < count and misses < max_tries * max(count, 1):
        r = rng.uniform(r_min, r_max)
        c = rng.uniform(lo + r, hi - r)
        key = tuple((c // cell).astype(int))
        clear = True
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for k in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
                        if np.sum((centers[k] - c) ** 2) < (radii[k] + r) ** 2:
                            clear = False
                            break
        if not clear:
            misses += 1
            continue
        grid.setdefault(key, []).append(len(radii))
        centers.append(c)
        radii.append(r)
    return Packing(np.array(centers).reshape(-1, 3), np.array(radii), None)
