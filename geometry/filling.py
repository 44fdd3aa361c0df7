"""Filling a convex polyhedron with non-overlapping spheres (a constructive packing).

Greedy best fit on a cloud of candidate centres: each candidate knows the
largest sphere it can hold (its distance to the nearest face plane, and to
the surface of every sphere placed so far). A radius is drawn uniformly in
[r_min, r_max]; the sphere goes to the candidate that holds it most tightly
(the smallest room that is still large enough), so spheres nest against the
faces and each other. When no candidate holds the drawn radius, the largest
room left (if >= r_min) is used; the fill stops when no room >= r_min is
left. Every sphere lies inside every face plane by construction (protrusion
0 up to rounding) and no two spheres overlap.
"""
from __future__ import annotations

import numpy as np
import trimesh

from geometry.polyhedra import face_planes


def fill_polyhedron(mesh: trimesh.Trimesh, radius_min: float, radius_max: float, rng: np.random.Generator,
                    candidate_spacing: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centres (N, 3) and radii (N,) (m) of spheres packed inside the convex mesh.

    candidate_spacing (m, default r_min / 4) sets the candidate cloud's density.
    Returns empty arrays when not even one r_min sphere fits.
    """
    if not 0 < radius_min <= radius_max:
        raise ValueError(f"radius_min = {radius_min} m, radius_max = {radius_max} m: need 0 < min <= max")
    normals, offsets = face_planes(mesh)
    spacing = candidate_spacing or radius_min / 4
    count = int(np.clip(mesh.volume / spacing ** 3, 2000, 400_000))
    lo, hi = mesh.bounds
    points = rng.uniform(lo, hi, size=(int(count * np.prod(hi - lo) / mesh.volume) + 1, 3))
    room = np.min(offsets[None, :] - points @ normals.T, axis=1)
    keep = room >= radius_min
    points, room = points[keep], room[keep]
    centers, radii = [], []
    while len(room):
        r = rng.uniform(radius_min, radius_max)
        fits = room >= r
        if fits.any():
            k = np.flatnonzero(fits)[np.argmin(room[fits])]
        else:
            k = int(np.argmax(room))
            r = float(room[k])
        c = points[k]
        centers.append(c)
        radii.append(r)
        room = np.minimum(room, np.linalg.norm(points - c, axis=1) - r)
        keep = room >= radius_min
        points, room = points[keep], room[keep]
    return np.array(centers).reshape(-1, 3), np.array(radii)


def protrusion(mesh: trimesh.Trimesh, centers: np.ndarray, radii: np.ndarray) -> float:
    """Largest distance (m) by which a sphere reaches outside the mesh's face planes
    (<= 0 when every sphere is inside)."""
    normals, offsets = face_planes(mesh)
    if len(radii) == 0:
        return -np.inf
    return float(np.max(centers @ normals.T - offsets[None, :] + radii[:, None]))
