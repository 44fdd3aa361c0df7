"""Snapshots of a shear test: the particle, clump, contact and box state at one strain.

One compressed ``.npz`` per snapshot (``sigma_<kPa>/snapshots/strain_<s>.npz``),
readable with ``numpy.load``. Arrays (SI units):

- spheres: ``position`` (N, 3) m, ``radius`` (N,) m, ``clump`` (N,) clump id or -1,
  ``rotation`` (N, 3) cumulative rotation vector (rad, the sum of w dt; a clump
  member carries its clump's), ``velocity`` (N, 3) m/s;
- clumps: ``clump_position`` (K, 3) m (centre of mass), ``clump_rotation`` (K, 3) rad,
  ``clump_volume`` (K,) m3 (the rock block's polyhedron);
- sphere-sphere contacts (members of one clump never touch): ``contact_id1``,
  ``contact_id2``, ``contact_normal`` (C, 3, from 1 to 2), ``contact_normal_force``
  (C,) N (> 0 compression), ``contact_shear_force`` (C, 3) N, ``contact_point``
  (C, 3) m (the middle of the overlap);
- the box at that moment: ``upper_x`` and ``lower_x`` (2,) m, the x range of each
  half box, ``width`` m, ``floor_z`` and ``platen_z`` m, ``shear_plane_z`` m;
- scalars: ``step``, ``shear_strain``, ``shear_disp`` (m), ``normal_stress`` (Pa, the
  test's target).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from tidem.io.atomic import atomic_path


def capture(sim, block_volumes: np.ndarray, extra: dict) -> dict[str, np.ndarray]:
    """The arrays of a snapshot of a Simulation now; block_volumes: (K,) m3 of its clumps;
    extra: the box and scalar entries, stored as arrays."""
    position, radius, clump = sim.positions(), sim.radii(), sim.clump_ids()
    rotation = sim.rotations()
    clumps = sim.clump_state()
    members = clump >= 0
    rotation[members] = clumps["rotation"][clump[members]]
    c = sim.contacts()
    return {"position": position, "radius": radius, "clump": clump, "rotation": rotation,
            "velocity": sim.velocities(), "clump_position": clumps["position"],
            "clump_rotation": clumps["rotation"], "clump_volume": np.asarray(block_volumes, float),
            "contact_id1": c["id1"], "contact_id2": c["id2"], "contact_normal": c["normal"],
            "contact_normal_force": c["normal_force"], "contact_shear_force": c["shear_force"],
            "contact_point": contact_points(position, radius, c["id1"], c["id2"], c["normal"]),
            **{key: np.asarray(value) for key, value in extra.items()}}


def write(path: Path, arrays: dict) -> None:
    """Write a snapshot atomically (temporary file, then rename)."""
    with atomic_path(path, suffix=".tmp.npz") as tmp:
        np.savez_compressed(tmp, **arrays)


def read(path: Path) -> dict[str, np.ndarray]:
    """A snapshot's arrays (scalars as 0-d arrays)."""
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def name_for(strain: float) -> str:
    """File name of the snapshot at a nominal shear strain (-)."""
    return f"strain_{strain:.4f}.npz"


def in_run(run_dir: Path) -> list[Path]:
    """The snapshots of one normal stress's folder, in order of strain."""
    return sorted((Path(run_dir) / "snapshots").glob("strain_*.npz"))


def run_has_snapshots(run_dir: Path) -> bool:
    """Whether any normal stress of a run folder wrote snapshots."""
    return any(in_run(folder) for folder in Path(run_dir).glob("sigma_*"))


def contact_points(position: np.ndarray, radius: np.ndarray, id1: np.ndarray, id2: np.ndarray,
                   normal: np.ndarray) -> np.ndarray:
    """(C, 3) middle of each contact's overlap (m): from sphere 1 along the normal by r1 - overlap/2."""
    gap = np.linalg.norm(position[id2] - position[id1], axis=1)
    overlap = radius[id1] + radius[id2] - gap
    return position[id1] + normal * (radius[id1] - 0.5 * overlap)[:, None]
