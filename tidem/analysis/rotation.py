"""Particle rotation over the shear (Fig. 11): each particle's rotation since the
start of the shear, its y component (the shear's rotation axis), a profile of its
magnitude over height and the width of the rotation localized zone."""
from __future__ import annotations

import numpy as np
import pandas as pd

from tidem.analysis.bands import band_width, height_profile
from tidem.analysis.particles import particles_of


def particle_rotations(start: dict, now: dict) -> pd.DataFrame:
    """One row per particle: x, y, z now (m), is_block, diameter (m), rotation since
    the start of the shear, rot_x, rot_y, rot_z and its norm rot (rad). The rotation is
    the difference of the cumulative rotation vectors (the integral of w dt)."""
    p0, p = particles_of(start), particles_of(now)
    turn = p.rotation - p0.rotation
    return pd.DataFrame({"x": p.position[:, 0], "y": p.position[:, 1], "z": p.position[:, 2],
                         "is_block": p.is_block, "diameter": p.diameter, "rot_x": turn[:, 0],
                         "rot_y": turn[:, 1], "rot_z": turn[:, 2], "rot": np.linalg.norm(turn, axis=1)})


def middle_section(rotations: pd.DataFrame, y_middle: float) -> pd.DataFrame:
    """The particles cut by the middle cross-section y = y_middle (their sphere, or their
    block's volume-equivalent sphere, reaches the plane)."""
    return rotations[np.abs(rotations["y"] - y_middle) < 0.5 * rotations["diameter"]]


def rotation_profile(rotations: pd.DataFrame, bottom: float, top: float, bin_height: float) -> pd.DataFrame:
    """Mean |rot_y| (rad) and mean rotation magnitude per height bin, all particles."""
    z = rotations["z"].to_numpy()
    centres, abs_y, counts = height_profile(z, np.abs(rotations["rot_y"].to_numpy()), bottom, top, bin_height)
    _, magnitude, _ = height_profile(z, rotations["rot"].to_numpy(), bottom, top, bin_height)
    return pd.DataFrame({"z": centres, "mean_abs_rot_y": abs_y, "mean_rot": magnitude, "particles": counts})


def rotation_zone(profile: pd.DataFrame) -> dict:
    """The rotation localized zone: band_width of the mean |rot_y| profile."""
    return band_width(profile["z"].to_numpy(), profile["mean_abs_rot_y"].to_numpy())
