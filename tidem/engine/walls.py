"""Rigid wall bodies made of triangle facets.

A wall body is one triangle mesh (trimesh) with one material that moves as a
rigid body by a prescribed velocity (or a controller acting on that velocity).
Coplanar adjacent triangles are grouped into *faces*: a sphere has at most one
contact (one shear history) with each face, so sliding across the diagonal of a
rectangular wall neither doubles the contact nor loses its history.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh


@dataclass
class WallBody:
    """A rigid triangle mesh. vertices (V, 3) m, triangles (T, 3) indices,
    material index, velocity (m/s), name for reports."""

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    material: int
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def faces(self) -> list[np.ndarray]:
        """Triangle index groups: coplanar adjacent triangles form one face."""
        mesh = trimesh.Trimesh(self.vertices, self.triangles, process=False)
        grouped = [np.asarray(f, dtype=np.int64) for f in mesh.facets]
        seen = np.zeros(len(self.triangles), dtype=bool)
        for group in grouped:
            seen[group] = True
        singles = [np.array([t]) for t in np.flatnonzero(~seen)]
        return grouped + singles

    @property
    def reference_point(self) -> np.ndarray:
        """Point (m) about which the wall's torque is reported: the vertex centroid."""
        return self.vertices.mean(axis=0)


def from_trimesh(name: str, mesh: trimesh.Trimesh, material: int, velocity=(0.0, 0.0, 0.0)) -> WallBody:
    """Wall body from any trimesh mesh."""
    return WallBody(name, np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64), material,
                    tuple(float(v) for v in velocity))


def rectangle(name: str, corner, edge_u, edge_v, material: int, velocity=(0.0, 0.0, 0.0)) -> WallBody:
    """A planar rectangle wall spanned by corner + s edge_u + t edge_v, s, t in [0, 1]."""
    c = np.asarray(corner, float)
    u = np.asarray(edge_u, float)
    v = np.asarray(edge_v, float)
    vertices = np.array([c, c + u, c + u + v, c + v])
    return WallBody(name, vertices, np.array([[0, 1, 2], [0, 2, 3]]), material,
                    tuple(float(x) for x in velocity))


def box(name: str, lower, upper, material: int) -> WallBody:
    """A closed axis-aligned box mesh from lower to upper corner (m), spheres inside."""
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    if np.any(hi <= lo):
        raise ValueError(f"box '{name}': upper corner {hi.tolist()} must exceed lower corner {lo.tolist()}")
    mesh = trimesh.creation.box(extents=hi - lo)
    mesh.apply_translation((lo + hi) / 2)
    return from_trimesh(name, mesh, material)
