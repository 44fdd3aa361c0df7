"""Random loose clouds of non-overlapping spheres in a box (like YADE's makeCloud)."""
from __future__ import annotations

import numpy as np
import trimesh

from geometry.polyhedra import face_planes
from tidem.io.packing import Packing


def random_cloud(lower, upper, radius_range: tuple[float, float], count: int | None = None, seed: int = 0,
                 max_tries: int = 200, obstacles: list[trimesh.Trimesh] = (),
                 solid_volume: float | None = None) -> Packing:
    """Spheres with radii uniform in radius_range (m) placed without overlap inside the
    box [lower, upper] (m) by random sequential addition on a cell grid, largest
    first, so that the radii keep their uniform distribution. How many: `count`,
    or as many as make up `solid_volume` (m3). No sphere enters a convex obstacle
    (a rock block): its centre must lie at least its radius outside one of the
    obstacle's face planes (conservative near edges).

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
    wanted = _radii(rng, r_min, r_max, count, solid_volume)
    cell = 2 * r_max
    grid: dict[tuple, list[int]] = {}
    centers, radii = [], []
    planes = [face_planes(m) for m in obstacles]
    hull_centers = np.array([m.centroid for m in obstacles]).reshape(-1, 3)
    hull_radii = np.array([np.max(np.linalg.norm(m.vertices - m.centroid, axis=1)) for m in obstacles])
    misses = 0
    draws = _unit_draws(rng)
    low, high = lo.tolist(), hi.tolist()
    while len(radii) < len(wanted) and misses < max_tries * len(wanted):
        r = float(wanted[len(radii)])
        # rng.uniform(lo + r, hi - r), drawn in blocks: the same numbers
        c = [(a + r) + ((b - r) - (a + r)) * u for a, b, u in zip(low, high, next(draws))]
        key = tuple(int(v // cell) for v in c)
        clear = not _overlaps_a_sphere(grid, centers, radii, c, r, key)
        if clear and len(obstacles):
            point = np.array(c)
            for k in np.flatnonzero(np.sum((hull_centers - point) ** 2, axis=1) < (hull_radii + r) ** 2):
                normals, offsets = planes[k]
                if np.max(normals @ point - offsets) < r:
                    clear = False
                    break
        if not clear:
            misses += 1
            continue
        grid.setdefault(key, []).append(len(radii))
        centers.append(c)
        radii.append(r)
    return Packing(np.array(centers).reshape(-1, 3), np.array(radii), None)


def _unit_draws(rng, block: int = 4096):
    """Triples of rng.random() in the order rng.uniform(low, high) (low + (high - low) u)
    would draw them, made a block at a time."""
    while True:
        yield from rng.random((block, 3)).tolist()


_NEIGHBOUR_CELLS = [(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)]


def _overlaps_a_sphere(grid: dict, centers: list, radii: list, c: list, r: float, key: tuple) -> bool:
    """Whether a sphere of centre c and radius r (m) overlaps one already placed, looked up in
    the 27 grid cells around its own (key). Plain floats: a try costs microseconds, and a
    cloud near jamming makes hundreds of thousands of tries."""
    x, y, z = c
    for dx, dy, dz in _NEIGHBOUR_CELLS:
        for k in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
            px, py, pz = centers[k]
            reach = radii[k] + r
            if (px - x) * (px - x) + (py - y) * (py - y) + (pz - z) * (pz - z) < reach * reach:
                return True
    return False


def _radii(rng, r_min: float, r_max: float, count: int | None, solid_volume: float | None) -> np.ndarray:
    """Uniform radii, largest first: `count` of them, or enough to reach solid_volume (m3)."""
    if (count is None) == (solid_volume is None):
        raise ValueError("give either count or solid_volume")
    if count is not None:
        return np.sort(rng.uniform(r_min, r_max, int(count)))[::-1]
    radii = np.zeros(0)
    while np.sum(4 / 3 * np.pi * radii ** 3) < solid_volume:
        radii = np.append(radii, rng.uniform(r_min, r_max, 1000))
    volume = np.cumsum(4 / 3 * np.pi * radii ** 3)
    return np.sort(radii[:int(np.searchsorted(volume, solid_volume)) + 1])[::-1]
