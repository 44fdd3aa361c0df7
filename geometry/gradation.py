"""Rock block gradation: a sieve curve (size, percent passing by volume) and the
drawing of blocks that fill a rock volume with that grading.

Named curves are sieve curves too: "uniform" (percent passing linear in size
between size_min and size_max) and "fuller" (Fuller-Thompson, P = 100
((d - dmin) / (dmax - dmin))^0.5 over [size_min, size_max]).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import trimesh

DISTRIBUTIONS = ("sieve", "uniform", "fuller")


@dataclass(frozen=True)
class Gradation:
    """Sieve sizes (m, increasing) and percent passing by volume at each
    (non-decreasing, from 0 at the first size to 100 at the last)."""

    sizes: tuple
    passing: tuple

    def __post_init__(self):
        s, p = np.asarray(self.sizes, float), np.asarray(self.passing, float)
        if len(s) < 2 or len(s) != len(p):
            raise ValueError(f"gradation needs at least two sieve sizes and as many passing values "
                             f"(got {len(s)} sizes, {len(p)} passing)")
        if np.any(s <= 0) or np.any(np.diff(s) <= 0):
            raise ValueError(f"gradation sieve sizes {s.tolist()} must be > 0 m and increasing")
        if np.any(np.diff(p) < 0) or p[0] != 0 or p[-1] != 100:
            raise ValueError(f"gradation percent passing {p.tolist()} must rise from 0 to 100")

    @classmethod
    def named(cls, name: str, size_min: float, size_max: float, points: int = 9) -> "Gradation":
        """A named curve between size_min and size_max (m) as a sieve curve."""
        if not 0 < size_min < size_max:
            raise ValueError(f"size_min = {size_min} m and size_max = {size_max} m need 0 < size_min < size_max")
        s = np.linspace(size_min, size_max, points)
        x = (s - size_min) / (size_max - size_min)
        if name == "uniform":
            p = 100 * x
        elif name == "fuller":
            p = 100 * np.sqrt(x)
        else:
            raise ValueError(f"distribution {name!r} must be one of {', '.join(DISTRIBUTIONS)}")
        return cls(tuple(s), tuple(p))

    def passing_of(self, sizes, volumes) -> np.ndarray:
        """Percent passing by volume at this curve's sieve sizes of blocks with the
        given sizes (m) and volumes (m3)."""
        sizes, volumes = np.asarray(sizes, float), np.asarray(volumes, float)
        total = volumes.sum()
        return np.array([100 * volumes[sizes <= s * (1 + 1e-9)].sum() / total for s in self.sizes])


def draw_blocks(gradation: Gradation, rock_volume: float, make_block: Callable[[float], trimesh.Trimesh],
                rng: np.random.Generator) -> list[trimesh.Trimesh]:
    """Blocks whose volumes add up to rock_volume (m3) with the given grading.

    Class by class from the coarsest, each class (between two sieve sizes)
    receives its share of the volume plus what the coarser classes missed;
    sizes are uniform within a class; a block is kept when it brings the class
    closer to its share. The total misses rock_volume by at most about half
    a block of the finest class.
    """
    if not rock_volume > 0:
        raise ValueError(f"rock volume must be > 0 m3 (got {rock_volume})")
    sizes, passing = np.asarray(gradation.sizes), np.asarray(gradation.passing)
    blocks: list[trimesh.Trimesh] = []
    owed = 0.0
    for k in range(len(sizes) - 2, -1, -1):
        owed += rock_volume * (passing[k + 1] - passing[k]) / 100
        while owed > 0:
            block = make_block(float(rng.uniform(sizes[k], sizes[k + 1])))
            if block.volume > 2 * owed:  # keeping it would overshoot more than leaving the gap
                if k > 0:
                    break  # a finer class takes the rest
                block = make_block(float(sizes[0]))  # the smallest block the grading allows
                if block.volume > 2 * owed:
                    break
            blocks.append(block)
            owed -= block.volume
    return blocks
