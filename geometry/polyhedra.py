"""Random convex polyhedral rock blocks (convex hulls of perturbed ellipsoid points).

A block is the convex hull of `vertices` random points on an ellipsoid with
axes 1 : elongation : elongation x flatness (Zingg's ratios: intermediate/long
and short/intermediate), each point pushed in or out radially by up to
`angularity` (a fraction of its radius), then scaled to the requested size.
Fewer vertices and more angularity give blockier, more irregular blocks.

Size measures (m): "equivalent" is the volume-equivalent sphere diameter,
"sieve" the intermediate dimension of the block's oriented bounding box (the
square mesh a block passes through is set by that dimension).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

SIZE_MEASURES = ("equivalent", "sieve")


@dataclass(frozen=True)
class BlockShape:
    """Shape controls: hull vertex count range, elongation and flatness (0, 1],
    angularity in [0, 0.5)."""

    vertices_min: int = 10
    vertices_max: int = 20
    elongation: float = 0.8
    flatness: float = 0.8
    angularity: float = 0.2

    def __post_init__(self):
        if not 4 <= self.vertices_min <= self.vertices_max <= 200:
            raise ValueError(f"vertices_min = {self.vertices_min}, vertices_max = {self.vertices_max}: "
                             f"need 4 <= vertices_min <= vertices_max <= 200")
        for name in ("elongation", "flatness"):
            if not 0.1 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} = {getattr(self, name)} must be in [0.1, 1]")
        if not 0.0 <= self.angularity < 0.5:
            raise ValueError(f"angularity = {self.angularity} must be in [0, 0.5)")


def equivalent_diameter(mesh: trimesh.Trimesh) -> float:
    """Diameter (m) of the sphere with the mesh's volume."""
    return (6.0 * mesh.volume / math.pi) ** (1.0 / 3.0)


def sieve_size(mesh: trimesh.Trimesh) -> float:
    """Intermediate extent (m) of the mesh's minimum-volume oriented bounding box."""
    _, extents = trimesh.bounds.oriented_bounds(mesh)
    return float(np.sort(extents)[1])


def block_size(mesh: trimesh.Trimesh, measure: str) -> float:
    """The block's size (m) by the named measure."""
    if measure not in SIZE_MEASURES:
        raise ValueError(f"size measure {measure!r} must be one of {', '.join(SIZE_MEASURES)}")
    return equivalent_diameter(mesh) if measure == "equivalent" else sieve_size(mesh)


def random_polyhedron(rng: np.random.Generator, size: float, shape: BlockShape = BlockShape(),
                      measure: str = "equivalent") -> trimesh.Trimesh:
    """One random convex block of the given size (m) centred on its centroid,
    randomly oriented. Watertight, outward normals."""
    if not size > 0:
        raise ValueError(f"block size must be > 0 m (got {size})")
    count = int(rng.integers(shape.vertices_min, shape.vertices_max + 1))
    for _ in range(100):
        directions = rng.normal(size=(count, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        stretch = 1.0 + shape.angularity * rng.uniform(-1.0, 1.0, size=(count, 1))
        points = directions * stretch * np.array([1.0, shape.elongation, shape.elongation * shape.flatness])
        mesh = trimesh.convex.convex_hull(points)
        if mesh.is_volume and len(mesh.vertices) >= 4 and mesh.volume > 1e-3:
            break
    else:
        raise RuntimeError("could not draw a non-degenerate convex hull in 100 tries")
    mesh.apply_translation(-mesh.center_mass)
    mesh.apply_transform(_rotation_matrix(Rotation.random(random_state=rng).as_matrix()))
    mesh.apply_scale(size / block_size(mesh, measure))
    return mesh


def _rotation_matrix(rot: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rot
    return out


def face_planes(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (F, 3) and offsets (F,) of the block's distinct face
    planes: a point x is inside when normals @ x <= offsets."""
    normals, offsets = [], []
    for facet_normal, faces in _facets(mesh):
        normals.append(facet_normal)
        offsets.append(float(facet_normal @ mesh.vertices[mesh.faces[faces[0], 0]]))
    return np.array(normals), np.array(offsets)


def _facets(mesh: trimesh.Trimesh):
    grouped = np.zeros(len(mesh.faces), bool)
    for normal, faces in zip(mesh.facets_normal, mesh.facets):
        grouped[faces] = True
        yield normal, faces
    for f in np.flatnonzero(~grouped):
        yield mesh.face_normals[f], [f]
