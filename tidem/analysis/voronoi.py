"""Voronoi volumetric strain (Eq. 1 and 2 of the paper): radical (power) Voronoi
cells of the spheres through Voro++ (pyvoro2), bounded by the moved split box.

The sample fills a stepped domain: above the shear plane the upper box's x range,
below it the lower box's, y in [0, W], z from the floor to the platen. Voro++
tessellates the bounding box of that domain; the cells that reach into its two
empty corners (beside the upper half at one end and the lower half at the other)
lose the part there, computed as the convex cell clipped by the corner's planes.
Cells are then exactly the power cells of the spheres inside the box walls, as
Voro++ wall planes would cut them. A rock block's cell is the union of its member
spheres' cells.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvoro2
from scipy.spatial import ConvexHull, QhullError


@dataclass(frozen=True)
class StepDomain:
    """The split box at one moment (m): x range of the upper and lower halves, width
    (y from 0), floor and platen heights, the shear plane's height."""

    upper_x: tuple[float, float]
    lower_x: tuple[float, float]
    width: float
    floor_z: float
    platen_z: float
    shear_plane_z: float

    @classmethod
    def of(cls, snap: dict) -> "StepDomain":
        return cls(tuple(map(float, snap["upper_x"])), tuple(map(float, snap["lower_x"])), float(snap["width"]),
                   float(snap["floor_z"]), float(snap["platen_z"]), float(snap["shear_plane_z"]))

    @property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        return ((min(self.upper_x[0], self.lower_x[0]), max(self.upper_x[1], self.lower_x[1])),
                (0.0, self.width), (self.floor_z, self.platen_z))

    @property
    def volume(self) -> float:
        upper = (self.upper_x[1] - self.upper_x[0]) * (self.platen_z - self.shear_plane_z)
        lower = (self.lower_x[1] - self.lower_x[0]) * (self.shear_plane_z - self.floor_z)
        return self.width * (upper + lower)

    def empty_corners(self) -> list[np.ndarray]:
        """The parts of the bounding box outside the domain, as (2, 3) [min, max] boxes."""
        (x0, x1), (y0, y1), (z0, z1) = self.bounds
        p = self.shear_plane_z
        corners = [(x0, self.upper_x[0], p, z1), (self.upper_x[1], x1, p, z1),
                   (x0, self.lower_x[0], z0, p), (self.lower_x[1], x1, z0, p)]
        return [np.array([[a, y0, c], [b, y1, d]]) for a, b, c, d in corners if b > a and d > c]


def cell_volumes(position: np.ndarray, radius: np.ndarray, domain: StepDomain) -> np.ndarray:
    """(N,) volume (m3) of each sphere's power cell inside the domain."""
    cells = pyvoro2.compute(np.asarray(position, float), domain=pyvoro2.Box(domain.bounds), mode="power",
                            radii=np.asarray(radius, float), output="cells", return_adjacency=False,
                            return_faces=False, include_empty=True)
    volumes = np.zeros(len(position))
    corners = domain.empty_corners()
    for cell in cells:
        volume = float(cell["volume"])
        vertices = np.asarray(cell.get("vertices") or np.zeros((0, 3)), float)
        if len(vertices) >= 4:
            low, high = vertices.min(0), vertices.max(0)
            for corner in corners:
                if np.all(high > corner[0]) and np.all(low < corner[1]):
                    volume -= _volume_inside_box(vertices, corner)
        volumes[cell["id"]] = volume
    return volumes


def _volume_inside_box(vertices: np.ndarray, box: np.ndarray) -> float:
    """Volume (m3) of the convex hull of vertices clipped to an axis-aligned box."""
    points = vertices
    for axis in range(3):
        for sign, bound in ((-1.0, box[0, axis]), (1.0, box[1, axis])):
            normal = np.zeros(3)
            normal[axis] = sign
            points = _clip(points, normal, sign * bound)
            if len(points) < 4:
                return 0.0
    try:
        return float(ConvexHull(points).volume)
    except QhullError:  # flat: no volume left
        return 0.0


def _clip(points: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """Vertices of the convex hull of points cut to normal . x <= offset (a superset of
    its corners: the cut points of every hull edge, face diagonals included)."""
    distance = points @ normal - offset
    if np.all(distance <= 0):
        return points
    if np.all(distance >= 0):
        return np.zeros((0, 3))
    try:
        simplices = ConvexHull(points).simplices
    except QhullError:
        return np.zeros((0, 3))
    edges = np.unique(np.sort(np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [0, 2]]]),
                              axis=1), axis=0)
    a, b = distance[edges[:, 0]], distance[edges[:, 1]]
    crossing = (a < 0) & (b > 0) | (a > 0) & (b < 0)
    i, j = edges[crossing, 0], edges[crossing, 1]
    f = (distance[i] / (distance[i] - distance[j]))[:, None]
    cut = points[i] + f * (points[j] - points[i])
    return np.concatenate([points[distance <= 0], cut])


def particle_volumes(cell_volume: np.ndarray, members: np.ndarray, n_particles: int) -> np.ndarray:
    """(P,) each particle's cell volume (m3): a sphere's cell, or the union of a block's member cells."""
    return np.bincount(members, weights=cell_volume, minlength=n_particles)


def volumetric_strain(volume_start: np.ndarray, volume_now: np.ndarray) -> np.ndarray:
    """Eq. 1: (V(t) - V(0)) / V(0) per cell (-), > 0 dilation."""
    return volume_now / volume_start - 1.0
