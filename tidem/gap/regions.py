"""Where in the sample: the end-of-shear height profile, as features of the gap.

A profile describes the particles (free soil spheres and rock blocks, as
tidem/analysis/particles.py counts them) by their height at the start of the shear,
relative to the shear plane and over the sample height: z_rel in [-1/2, 1/2]. Per
particle it gives

- disp_ratio (-): its x displacement during the shear, relative to the lower box's,
  over the upper box's relative to the lower box's (0: moved with the lower box,
  1: with the upper box), what coloured marker layers or PIV through a side wall
  measure;
- rotation (rad): |rotation about y|, the axis the shear turns particles about (X-ray CT).

Its REGION_LAYERS horizontal layers of equal thickness (layer 0 the lowest) give the
features ``region_<quantity>_<layer>@<sigma kPa>``: the mean of each quantity over the
layer's particles (a measured profile may have any number of markers per layer and
either column). A curve frame carries its profile in ``frame.attrs["profile"]`` (model
runs: from their first and last snapshots; observed data: the file a curve's
``profile = "..."`` names), so features_of reads it with the curve.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from tidem.analysis import snapshot as snapshot_io
from tidem.analysis.particles import box_shifts, particles_of

REGION_LAYERS = 6
QUANTITIES = {"disp_ratio": "-", "rotation": "rad"}
PROFILE_COLUMNS = ["z_rel", *QUANTITIES]


def particle_profile(start: dict, end: dict) -> pd.DataFrame:
    """The profile (module docstring) of the particles between two snapshots of a shear."""
    p0, p1 = particles_of(start), particles_of(end)
    up, low = box_shifts(start, end)
    if not up - low > 0:
        raise ValueError("the snapshots are not a shear: the boxes did not move apart")
    height = float(start["platen_z"] - start["floor_z"])
    z_rel = (p0.position[:, 2] - float(start["shear_plane_z"])) / height
    dx = p1.position[:, 0] - p0.position[:, 0]
    return pd.DataFrame({"z_rel": z_rel, "disp_ratio": (dx - low) / (up - low),
                         "rotation": np.abs(p1.rotation[:, 1] - p0.rotation[:, 1])})


def run_profile(sigma_dir: Path) -> pd.DataFrame | None:
    """The profile of one normal stress's folder, from its first and last snapshots (None
    without two snapshots)."""
    paths = snapshot_io.in_run(sigma_dir)
    if len(paths) < 2:
        return None
    return particle_profile(snapshot_io.read(paths[0]), snapshot_io.read(paths[-1]))


def layer_of(z_rel: np.ndarray) -> np.ndarray:
    """The layer index of each relative height (heights outside [-1/2, 1/2] go to the end layers)."""
    return np.clip(np.floor((np.asarray(z_rel, float) + 0.5) * REGION_LAYERS), 0, REGION_LAYERS - 1).astype(int)


def layer_label(layer: int) -> str:
    """'z/H -0.17..0.00' for a layer index."""
    lo = layer / REGION_LAYERS - 0.5
    return f"z/H {lo:+.2f}..{lo + 1 / REGION_LAYERS:+.2f}"


def region_features(profile: pd.DataFrame) -> dict[str, float]:
    """``region_<quantity>_<layer>``: each quantity's mean over each layer (NaN where the
    layer has no particle or the profile lacks the quantity)."""
    layer = layer_of(profile["z_rel"].to_numpy())
    out = {}
    for quantity in QUANTITIES:
        values = profile[quantity].to_numpy(float) if quantity in profile else None
        for k in range(REGION_LAYERS):
            inside = layer == k
            if values is not None:
                inside &= np.isfinite(values)
            out[f"region_{quantity}_{k}"] = float(values[inside].mean()) if values is not None and inside.any() \
                else float("nan")
    return out


def read_profile(path: Path) -> pd.DataFrame:
    """An observed profile CSV: z_rel and at least one quantity column (module docstring)."""
    frame = pd.read_csv(path)
    if "z_rel" not in frame or not set(QUANTITIES) & set(frame.columns):
        raise ValueError(f"{path}: a profile needs the column z_rel and one of {list(QUANTITIES)}")
    return frame


def layer_profile(profile: pd.DataFrame) -> pd.DataFrame:
    """The profile as one marker per layer (its centre height and the layer means), for the
    observed data of a twin."""
    features = region_features(profile)
    rows = [{"z_rel": (k + 0.5) / REGION_LAYERS - 0.5, **{q: features[f"region_{q}_{k}"] for q in QUANTITIES}}
            for k in range(REGION_LAYERS)]
    return pd.DataFrame(rows, columns=PROFILE_COLUMNS)
