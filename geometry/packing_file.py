"""A user's own packing as the sample: ``[sample] file = "PACKING.txt"`` (x y z r [clump],
metres; YADE's ``SpherePack`` text format, tidem.io.packing), checked against the case before
any simulation.

Checks, each a CaseError naming ``[sample] file`` and the allowed range:
- the file reads and holds spheres;
- every sphere lies in the box (x in [0, length], y in [0, width], z >= 0, centres at most
  the box height; the top may stand above it by a radius, as a generated sample does). A
  packing settled under load presses into its walls as into its neighbours: a sphere may reach
  past a wall by up to WALL_PRESS_MAX x its own radius (the overlap its contacts are allowed).
  Such spheres are kept where they are (a wall pushes back as a contact does: its stiffness
  is about twice a soil contact's, the walls being far stiffer than the grains), and the
  sample's report says how many and by how much (``compaction.wall_press``);
- free spheres' radii lie in [soil] radius_min..radius_max and clump members' in [rock]
  radius_min..radius_max (the shear box's margins and time step are set from them);
- no two spheres of different bodies overlap by more than OVERLAP_MAX x the smaller radius.

Clump ids are renumbered 0..K-1 in increasing order. Each clump's rock block (its mass,
the analyses' block outlines) is read from ``blocks.npz`` next to the file when that holds
exactly K blocks (as ``tidem sample`` writes it), else it is the convex hull of the clump's
member spheres (each sphere's surface sampled by an icosphere's 642 vertices, which lie on
the sphere: a one-sphere hull holds 99.1 % of the sphere's volume), the block's mass being its
volume times the rock density, as for a generated block.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from tidem.case import Case, CaseError
from tidem.io.packing import Packing, read_packing

OVERLAP_MAX = 0.05  # of the smaller radius: the largest overlap between two bodies' spheres
WALL_PRESS_MAX = OVERLAP_MAX  # of a sphere's radius: how far it may reach past a wall
HULL_SUBDIVISIONS = 3  # icosphere of 642 vertices per member sphere


def packing_path(case: Case) -> Path:
    """The case's packing file; CaseError when it does not exist."""
    path = Path(case.sample.file)
    if not path.is_file():
        raise CaseError(f"[sample] file = {str(path)!r}: no such file")
    return path


def file_digest(case: Case) -> str:
    """SHA-256 of the packing file and of the blocks.npz beside it (when present)."""
    path = packing_path(case)
    digest = hashlib.sha256(path.read_bytes())
    blocks = path.with_name("blocks.npz")
    if blocks.is_file():
        digest.update(blocks.read_bytes())
    return digest.hexdigest()


def checked_packing(case: Case) -> tuple[Packing, dict]:
    """The case's packing file read, translated if asked and checked (module docstring), and how
    it presses into the walls: {"spheres" past a wall, "largest" reach over the sphere's radius}."""
    path = packing_path(case)
    where = f"[sample] file = {str(path)!r}"
    try:
        packing = read_packing(path)
    except (OSError, ValueError) as err:
        raise CaseError(f"{where}: {err}") from None
    _, clumps = np.unique(packing.clumps, return_inverse=True)
    free = packing.clumps < 0
    clumps = np.where(free, -1, clumps - int(np.any(free)))
    packing = Packing(packing.centers, packing.radii, clumps)
    if case.sample.translate:
        packing = Packing(packing.centers - packing.bounds()[0], packing.radii, packing.clumps)
    _check_radii(case, packing, where)
    pressed = _fitted_in_box(case, packing, where)
    _check_overlaps(packing, where)
    return packing, pressed


def _check_radii(case: Case, packing: Packing, where: str) -> None:
    free = packing.clumps < 0
    for section, members, low, high in (("soil", free, case.soil.radius_min, case.soil.radius_max),
                                        ("rock", ~free, case.rock.radius_min, case.rock.radius_max)):
        radii = packing.radii[members]
        if len(radii) and (radii.min() < low * (1 - 1e-9) or radii.max() > high * (1 + 1e-9)):
            kind = "free spheres" if section == "soil" else "clump members"
            raise CaseError(f"{where}: its {kind}' radii span [{radii.min():.6g}, {radii.max():.6g}] m, outside "
                            f"[{section}] radius_min..radius_max = [{low:g}, {high:g}] m; set those keys to "
                            f"cover the file's radii")


def _fitted_in_box(case: Case, packing: Packing, where: str) -> dict:
    """How the packing presses into the walls: {"spheres" that reach past one, "largest" reach
    over the sphere's radius}; CaseError for a sphere past a wall by more than WALL_PRESS_MAX x
    its radius."""
    box, c, r = case.box, packing.centers, packing.radii
    past = np.stack([r - c[:, 0], c[:, 0] + r - box.length, r - c[:, 1], c[:, 1] + r - box.width, r - c[:, 2],
                     c[:, 2] - box.height], axis=1).max(axis=1)  # the top is open: centres up to the height
    reach = np.maximum(past, 0.0) / r
    outside = reach > WALL_PRESS_MAX
    if np.any(outside):
        lo, hi = packing.bounds()
        hint = ("it is larger than the box, moved to its corner" if case.sample.translate else
                "set [sample] translate = true to move the packing's lower corner to the box's")
        raise CaseError(
            f"{where}: {int(outside.sum())} of {len(r)} spheres do not fit the box (they reach past a wall by up to "
            f"{reach.max():.3g} of their radius, more than {WALL_PRESS_MAX:g}): the packing spans "
            f"x [{lo[0]:.4g}, {hi[0]:.4g}], y [{lo[1]:.4g}, {hi[1]:.4g}], z [{lo[2]:.4g}, {hi[2]:.4g}] m, the box "
            f"x [0, {box.length:g}], y [0, {box.width:g}], z from 0 with centres up to {box.height:g} m ({hint})")
    return {"spheres": int((reach > 0).sum()), "largest": float(reach.max()) if len(r) else 0.0}


def _check_overlaps(packing: Packing, where: str) -> None:
    c, r = packing.centers, packing.radii
    i, j = _other_body_pairs(packing)
    overlap = (r[i] + r[j] - np.linalg.norm(c[i] - c[j], axis=1)) / np.minimum(r[i], r[j])
    if len(overlap) and overlap.max() > OVERLAP_MAX:
        worst = int(np.argmax(overlap))
        raise CaseError(f"{where}: {int(np.sum(overlap > OVERLAP_MAX))} sphere pairs overlap by more than "
                        f"{OVERLAP_MAX:g} x the smaller radius (the worst, lines of spheres {i[worst]} and "
                        f"{j[worst]} counted from 0, by {overlap[worst]:.3g}); a packing must be at rest")


def hull_blocks(packing: Packing) -> list[trimesh.Trimesh]:
    """One rock block per clump id 0..K-1: the convex hull of its member spheres (module
    docstring)."""
    count = int(packing.clumps.max()) + 1 if np.any(packing.clumps >= 0) else 0
    unit = trimesh.creation.icosphere(subdivisions=HULL_SUBDIVISIONS).vertices
    blocks = []
    for k in range(count):
        members = packing.clumps == k
        points = (packing.centers[members][:, None, :] + packing.radii[members][:, None, None] * unit).reshape(-1, 3)
        blocks.append(trimesh.convex.convex_hull(points))
    return blocks


def coordination_number(packing: Packing) -> float:
    """2 x the touching or overlapping sphere pairs of different bodies / the bodies (free
    spheres and clumps), as the compaction counts it."""
    i, j = _other_body_pairs(packing)
    c, r = packing.centers, packing.radii
    touching = int(np.sum(np.linalg.norm(c[i] - c[j], axis=1) <= r[i] + r[j]))
    bodies = int(np.sum(packing.clumps < 0)) + len(np.unique(packing.clumps[packing.clumps >= 0]))
    return 2.0 * touching / max(bodies, 1)


def _other_body_pairs(packing: Packing) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of spheres of different bodies closer than two largest radii."""
    clumps = packing.clumps
    pairs = cKDTree(packing.centers).query_pairs(2.0 * float(packing.radii.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    other_body = (clumps[i] < 0) | (clumps[i] != clumps[j])
    return i[other_body], j[other_body]
