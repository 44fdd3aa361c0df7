"""Particles of a snapshot as the analyses count them: each free soil sphere and
each rock block (clump) is one particle; a block sits at its centre of mass and
turns with its clump."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Particles:
    """position (P, 3) m, rotation (P, 3) rad (cumulative rotation vector), is_block (P,),
    diameter (P,) m (a block's: its volume-equivalent diameter), members: for each sphere
    of the snapshot, the index of the particle it belongs to."""

    position: np.ndarray
    rotation: np.ndarray
    is_block: np.ndarray
    diameter: np.ndarray
    members: np.ndarray


def particles_of(snap: dict) -> Particles:
    """The free spheres (in sphere order) then the clumps (in clump order) of a snapshot."""
    clump = snap["clump"]
    free = np.flatnonzero(clump < 0)
    n_blocks = len(snap["clump_position"])
    members = np.empty(len(clump), dtype=np.int64)
    members[free] = np.arange(len(free))
    members[clump >= 0] = len(free) + clump[clump >= 0]
    block_d = np.cbrt(6 * snap["clump_volume"] / np.pi) if n_blocks else np.zeros(0)
    return Particles(position=np.concatenate([snap["position"][free], snap["clump_position"].reshape(-1, 3)]),
                     rotation=np.concatenate([snap["rotation"][free], snap["clump_rotation"].reshape(-1, 3)]),
                     is_block=np.concatenate([np.zeros(len(free), bool), np.ones(n_blocks, bool)]),
                     diameter=np.concatenate([2 * snap["radius"][free], block_d]), members=members)


def mean_soil_diameter(snap: dict) -> float:
    """Mean diameter of the free soil spheres (m)."""
    return float(2 * snap["radius"][snap["clump"] < 0].mean())


def box_shifts(start: dict, now: dict) -> tuple[float, float]:
    """x displacement (m) of the upper and of the lower box between two snapshots."""
    return float(now["upper_x"][0] - start["upper_x"][0]), float(now["lower_x"][0] - start["lower_x"][0])
