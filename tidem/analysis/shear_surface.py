"""The shear surface (Fig. 10): the surface between the material that moved with the
upper box and the material that moved with the lower.

A particle moved with the upper box if its x displacement since the start of the
shear is closer to the upper box's than to the lower box's. Over a grid of columns
in the sample's plan (at the start of the shear), the surface's height in a column
is the height that misclassifies the fewest of the column's particles (upper-movers
below it plus lower-movers above it), midway between the two particles it separates.
Roughness: the standard deviation of the height map about its mean (m) and its range.
"""
from __future__ import annotations

import numpy as np
import pandas as pd


def separating_height(z: np.ndarray, moved_up: np.ndarray) -> float:
    """The height that best separates lower-movers (below) from upper-movers (above)."""
    order = np.argsort(z)
    z, up = z[order], moved_up[order]
    # misclassified if the cut lies after position k (k particles below): uppers below + lowers above
    uppers_below = np.concatenate([[0], np.cumsum(up)])
    lowers_above = (~up).sum() - np.concatenate([[0], np.cumsum(~up)])
    wrong = uppers_below + lowers_above
    best = np.flatnonzero(wrong == wrong.min())
    k = int(best[len(best) // 2])
    if k == 0:
        return float(z[0])
    if k == len(z):
        return float(z[-1])
    return float(0.5 * (z[k - 1] + z[k]))


def shear_surface(start_position: np.ndarray, displacement_x: np.ndarray, upper_disp: float,
                  lower_disp: float, x_range: tuple[float, float], y_range: tuple[float, float],
                  cell: float) -> pd.DataFrame:
    """Height map (rows x, y of the column centres in m, z_surface in m, particles) of the
    shear surface on a grid of square columns of side about `cell` (m)."""
    moved_up = np.abs(displacement_x - upper_disp) < np.abs(displacement_x - lower_disp)
    nx = max(1, int(round((x_range[1] - x_range[0]) / cell)))
    ny = max(1, int(round((y_range[1] - y_range[0]) / cell)))
    ix = np.clip(((start_position[:, 0] - x_range[0]) / (x_range[1] - x_range[0]) * nx).astype(int), 0, nx - 1)
    iy = np.clip(((start_position[:, 1] - y_range[0]) / (y_range[1] - y_range[0]) * ny).astype(int), 0, ny - 1)
    rows = []
    for a in range(nx):
        for b in range(ny):
            inside = (ix == a) & (iy == b)
            if inside.sum() >= 2:
                rows.append((x_range[0] + (a + 0.5) * (x_range[1] - x_range[0]) / nx,
                             y_range[0] + (b + 0.5) * (y_range[1] - y_range[0]) / ny,
                             separating_height(start_position[inside, 2], moved_up[inside]), int(inside.sum())))
    return pd.DataFrame(rows, columns=["x", "y", "z_surface", "particles"])


def roughness(surface: pd.DataFrame) -> dict:
    """Mean height, standard deviation and range (max - min) of the height map (m)."""
    z = surface["z_surface"].to_numpy()
    return {"mean_z": float(z.mean()), "std_z": float(z.std()), "range_z": float(z.max() - z.min()),
            "columns": int(len(z))}
