"""Colours of spheres: by material, by rock block, or a field through a matplotlib colour map."""
from __future__ import annotations

import matplotlib
import numpy as np

SOIL_COLOUR = (0.80, 0.68, 0.48)
ROCK_COLOUR = (0.47, 0.50, 0.58)


def field_colours(values: np.ndarray, cmap: str = "viridis", limits: tuple[float, float] | None = None,
                  symmetric: bool = False) -> tuple[np.ndarray, tuple[float, float]]:
    """(N, 3) RGB in [0, 1] of values through the colour map, and the limits used: given, or the
    2nd to 98th percentile (symmetric about 0 when asked); values beyond clamp to the ends."""
    values = np.asarray(values, float)
    if limits is None:
        finite = values[np.isfinite(values)]
        if not len(finite):
            limits = (0.0, 1.0)
        elif symmetric:
            top = float(np.percentile(np.abs(finite), 98)) or 1.0
            limits = (-top, top)
        else:
            low, high = np.percentile(finite, [2, 98])
            limits = (float(low), float(high) if high > low else float(low) + 1.0)
    low, high = limits
    scaled = np.clip((values - low) / (high - low), 0.0, 1.0)
    scaled[~np.isfinite(scaled)] = 0.0
    return matplotlib.colormaps[cmap](scaled)[:, :3], (float(low), float(high))


def material_colours(clump: np.ndarray) -> np.ndarray:
    """(N, 3): soil spheres sand, rock members grey."""
    return np.where((np.asarray(clump) >= 0)[:, None], ROCK_COLOUR, SOIL_COLOUR)


def block_colours(clump: np.ndarray, seed: int = 0) -> np.ndarray:
    """(N, 3): each rock block its own colour (tab20, shuffled by seed), soil spheres light grey."""
    clump = np.asarray(clump)
    palette = matplotlib.colormaps["tab20"](np.arange(20))[:, :3]
    order = np.random.default_rng(seed).permutation(max(int(clump.max()) + 1, 1)) % 20
    colours = np.tile([0.85, 0.85, 0.85], (len(clump), 1))
    members = clump >= 0
    colours[members] = palette[order[clump[members]]]
    return colours
