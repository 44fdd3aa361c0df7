"""Mass properties of rigid clumps of spheres (numpy, SI units).

Non-overlapping members: mass, centre of mass and inertia tensor are sums
with parallel-axis terms. Overlapping members: the union is integrated on a
voxel grid so that shared volume counts once. The tensor is diagonalised:
principal moments and the rotation from the body (principal) frame to the
global frame, as a unit quaternion (w, x, y, z).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClumpProperties:
    """mass (kg), center (3,) m, principal_inertia (3,) kg m2, orientation (w, x, y, z) of
    the body frame, offsets (M, 3): member centres in the body frame (m)."""

    mass: float
    center: np.ndarray
    principal_inertia: np.ndarray
    orientation: np.ndarray
    offsets: np.ndarray


def sphere_sum_inertia(centers: np.ndarray, radii: np.ndarray, densities: np.ndarray):
    """Mass, centre and inertia tensor (about the centre) of non-overlapping spheres."""
    masses = densities * 4.0 / 3.0 * np.pi * radii ** 3
    mass = masses.sum()
    center = (masses[:, None] * centers).sum(0) / mass
    d = centers - center
    tensor = np.zeros((3, 3))
    for m, r, di in zip(masses, radii, d):
        tensor += (0.4 * m * r * r + m * di @ di) * np.eye(3) - m * np.outer(di, di)
    return mass, center, tensor


def voxel_inertia(centers: np.ndarray, radii: np.ndarray, density: float, cells_per_radius: int = 12):
    """Mass, centre and inertia tensor of the union of (overlapping) spheres, integrated on a
    grid of spacing min(radius) / cells_per_radius with uniform density."""
    h = radii.min() / cells_per_radius
    lo = (centers - radii[:, None]).min(0)
    hi = (centers + radii[:, None]).max(0)
    axes = [np.arange(a + h / 2, b, h) for a, b in zip(lo, hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    inside = np.zeros(len(grid), dtype=bool)
    for c, r in zip(centers, radii):
        inside |= np.sum((grid - c) ** 2, axis=1) <= r * r
    points = grid[inside]
    cell_mass = density * h ** 3
    mass = cell_mass * len(points)
    center = points.mean(0)
    d = points - center
    tensor = cell_mass * (np.sum(d * d) * np.eye(3) - d.T @ d) + mass * h * h / 6 * np.eye(3)
    return mass, center, tensor


def quaternion_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a proper rotation matrix."""
    m = rot
    trace = np.trace(m)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        k = int(np.argmax(np.diag(m)))
        i, j = (k + 1) % 3, (k + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[k, k] - m[i, i] - m[j, j])
        q = np.zeros(4)
        q[0] = (m[j, i] - m[i, j]) / s
        q[1 + k] = 0.25 * s
        q[1 + i] = (m[i, k] + m[k, i]) / s
        q[1 + j] = (m[j, k] + m[k, j]) / s
    q = np.asarray(q, float)
    return q / np.linalg.norm(q)


def clump_properties(centers, radii, densities, *, overlapping: bool = False, mass: float | None = None,
                     cells_per_radius: int = 12) -> ClumpProperties:
    """Mass properties of one clump.

    densities: per-member density (kg/m3); overlapping: integrate the union on
    a voxel grid (uniform density, the members' mean) instead of summing;
    mass: the block's own mass (kg, e.g. rock density x polyhedron volume),
    which rescales the inertia in proportion.
    """
    centers = np.asarray(centers, float).reshape(-1, 3)
    radii = np.asarray(radii, float).reshape(-1)
    densities = np.broadcast_to(np.asarray(densities, float), radii.shape)
    if overlapping:
        m, com, tensor = voxel_inertia(centers, radii, float(densities.mean()), cells_per_radius)
    else:
        m, com, tensor = sphere_sum_inertia(centers, radii, densities)
    if mass is not None:
        if not mass > 0:
            raise ValueError(f"clump mass must be > 0 kg (got {mass})")
        tensor = tensor * (mass / m)
        m = mass
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    offsets = (centers - com) @ axes  # body-frame coordinates
    return ClumpProperties(float(m), com, moments, quaternion_from_matrix(axes), offsets)
