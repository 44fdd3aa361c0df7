"""Placement of convex blocks in a box without overlap (random sequential addition).

Blocks go in largest first at uniformly random positions (each keeps the
random orientation it was drawn with); a position is taken when the block
keeps `clearance` (m) to the box faces and to every block already placed.
Separation is proved with the separating axis theorem: the two hulls are at
least `clearance` apart if their projections on some axis (a face normal of
either, or a cross product of an edge of each) leave a gap of `clearance`;
any axis gap is a lower bound of the true distance, so the test never
accepts an overlap.
"""
from __future__ import annotations

import numpy as np
import trimesh


class PlacementError(RuntimeError):
    """The blocks could not all be placed without overlap."""


def _axes(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    normals = np.unique(np.round(mesh.face_normals, 12), axis=0)
    edges = mesh.vertices[mesh.edges_unique[:, 1]] - mesh.vertices[mesh.edges_unique[:, 0]]
    edges /= np.linalg.norm(edges, axis=1, keepdims=True)
    return normals, edges


def separated(a: np.ndarray, b: np.ndarray, a_axes, b_axes, clearance: float) -> bool:
    """True if the convex hulls of vertex sets a and b (m) are provably at least
    `clearance` (m) apart (separating axis theorem)."""
    face_axes = np.vstack([a_axes[0], b_axes[0]])
    if _gap_found(a, b, face_axes, clearance):
        return True
    cross = np.cross(a_axes[1][:, None, :], b_axes[1][None, :, :]).reshape(-1, 3)
    norm = np.linalg.norm(cross, axis=1)
    keep = norm > 1e-9
    return _gap_found(a, b, cross[keep] / norm[keep, None], clearance)


def _gap_found(a, b, axes, clearance) -> bool:
    pa, pb = a @ axes.T, b @ axes.T
    gap = np.maximum(pb.min(0) - pa.max(0), pa.min(0) - pb.max(0))
    return bool(np.any(gap >= clearance))


def place_blocks(blocks: list[trimesh.Trimesh], lower, upper, clearance: float, rng: np.random.Generator,
                 tries_per_block: int = 2000) -> list[trimesh.Trimesh]:
    """Translated copies of `blocks` (centred meshes) inside the box [lower, upper]
    (m), largest first, no two closer than `clearance` (m), none closer than
    `clearance` to a box face. Raises PlacementError when a block finds no room."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    order = np.argsort([-b.volume for b in blocks])
    placed_vertices: list[np.ndarray] = []
    placed_axes = []
    centers, radii = np.zeros((0, 3)), np.zeros(0)
    out: list[trimesh.Trimesh | None] = [None] * len(blocks)
    for count, k in enumerate(order):
        block = blocks[k]
        axes = _axes(block)
        radius = float(np.max(np.linalg.norm(block.vertices, axis=1)))
        low = lo + clearance - block.vertices.min(0)
        high = hi - clearance - block.vertices.max(0)
        if np.any(high < low):
            raise PlacementError(f"block {k} (extent {np.ptp(block.vertices, 0).round(4).tolist()} m) does not "
                                 f"fit in the box {(hi - lo).tolist()} m with clearance {clearance} m")
        for _ in range(tries_per_block):
            c = rng.uniform(low, high)
            near = np.flatnonzero(np.linalg.norm(centers - c, axis=1) < radii + radius + clearance)
            verts = block.vertices + c
            if all(separated(verts, placed_vertices[j], axes, placed_axes[j], clearance) for j in near):
                break
        else:
            raise PlacementError(f"no room for block {count + 1} of {len(blocks)} (volume {block.volume:.3g} m3) "
                                 f"after {tries_per_block} tries: lower the rock content or the clearance, "
                                 f"or enlarge the domain")
        placed_vertices.append(verts)
        placed_axes.append(axes)
        centers = np.vstack([centers, c])
        radii = np.append(radii, radius)
        out[k] = block.copy()
        out[k].apply_translation(c)
    return out
