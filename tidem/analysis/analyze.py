"""`tidem analyze RUN_DIR`: the section-6 analyses of every normal stress of a run,
from its snapshots, after the fact (a finished or an interrupted run).

Writes, per normal stress, ``sigma_<kPa>/analysis/``:

- ``rotation_profile.csv``: shear_strain, z (m), mean_abs_rot_y (rad), mean_rot (rad), particles;
- ``rotation_section.csv``: the particles cut by the middle cross-section y = W/2 at
  each snapshot: shear_strain, x, y, z (m), is_block, diameter (m), rot_x, rot_y, rot_z, rot (rad);
- ``volumetric_strain_profile.csv``: shear_strain, z (m), mean_volumetric_strain (-, Eq. 2), particles;
- ``bands.csv``: per snapshot the rotation zone and the dilation zone (width, lower,
  upper edge, m; criterion in tidem/analysis/bands.py);
- ``fabric.csv`` and ``rose.csv``: contact-force fabric of the contacts inside the
  localization band (the dilation zone at the end of the shear), per snapshot;
- ``shear_surface.csv``: the height map of the shear surface at the end (x, y, z_surface, m);
- ``fields/<snapshot>.npz``: per sphere cell_volume (m3), volumetric_strain (-, its
  particle's) and moved_with_upper, for renders;
- ``analysis.json``: the headline numbers, also added to the run's summary.json.

Height bins are half a mean soil diameter; particles count as in
tidem/analysis/particles.py; a particle sits in the bin of its current height.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.analysis import snapshot as snapshot_io
from tidem.analysis.bands import band_width, height_profile
from tidem.analysis.fabric import fabric_summary, rose
from tidem.analysis.particles import box_shifts, mean_soil_diameter, particles_of
from tidem.analysis.rotation import middle_section, particle_rotations, rotation_profile, rotation_zone
from tidem.analysis.shear_surface import roughness, shear_surface
from tidem.analysis.voronoi import StepDomain, cell_volumes, particle_volumes, volumetric_strain
from tidem.io.atomic import atomic_write_text


def analyze_test(run_dir: Path) -> dict:
    """All analyses of one normal stress's folder; returns the headline numbers."""
    paths = snapshot_io.in_run(run_dir)
    if len(paths) < 2:
        raise ValueError(f"{run_dir}: the analyses need at least 2 snapshots (found {len(paths)}); "
                         f"run with [test] snapshot_every_strain > 0")
    out = run_dir / "analysis"
    (out / "fields").mkdir(parents=True, exist_ok=True)
    start = snapshot_io.read(paths[0])
    d_mean = mean_soil_diameter(start)
    bin_height = 0.5 * d_mean
    p0 = particles_of(start)
    v0 = particle_volumes(cell_volumes(start["position"], start["radius"], StepDomain.of(start)), p0.members,
                          len(p0.position))
    tables = {name: [] for name in ("rotation_profile", "rotation_section", "volumetric_strain_profile", "bands")}
    snaps = []
    for path in paths:
        snap = snapshot_io.read(path)
        snaps.append(snap)
        strain = float(snap["shear_strain"])
        bottom, top = float(snap["floor_z"]), float(snap["platen_z"])
        rotations = particle_rotations(start, snap)
        profile = rotation_profile(rotations, bottom, top, bin_height)
        tables["rotation_profile"].append(profile.assign(shear_strain=strain))
        tables["rotation_section"].append(middle_section(rotations, 0.5 * float(snap["width"])).assign(shear_strain=strain))
        cells = cell_volumes(snap["position"], snap["radius"], StepDomain.of(snap))
        p = particles_of(snap)
        strain_v = volumetric_strain(v0, particle_volumes(cells, p.members, len(p.position)))
        centres, mean_strain, counts = height_profile(p.position[:, 2], strain_v, bottom, top, bin_height)
        tables["volumetric_strain_profile"].append(pd.DataFrame(
            {"shear_strain": strain, "z": centres, "mean_volumetric_strain": mean_strain, "particles": counts}))
        rotation_band, dilation_band = rotation_zone(profile), band_width(centres, mean_strain)
        tables["bands"].append({"shear_strain": strain, **{f"rotation_zone_{k}": v for k, v in rotation_band.items()},
                                **{f"dilation_zone_{k}": v for k, v in dilation_band.items()}})
        np.savez_compressed(out / "fields" / path.name, cell_volume=cells, volumetric_strain=strain_v[p.members],
                            moved_with_upper=_moved_with_upper(start, snap)[p.members])
    for name, parts in tables.items():
        frame = pd.DataFrame(parts) if name == "bands" else pd.concat(parts, ignore_index=True)
        _write_csv(out / f"{name}.csv", _strain_first(frame))
    bands = pd.DataFrame(tables["bands"])
    final = bands.iloc[-1]
    plane = float(start["shear_plane_z"])
    band = (final["dilation_zone_lower"], final["dilation_zone_upper"])
    if not np.isfinite(band[0]):
        band = (plane - 2 * d_mean, plane + 2 * d_mean)
    fabric_rows, rose_rows = [], []
    for snap in snaps:
        z = snap["contact_point"][:, 2]
        inside = (z >= band[0]) & (z <= band[1])
        normal, force = snap["contact_normal"][inside], snap["contact_normal_force"][inside]
        strain = float(snap["shear_strain"])
        fabric_rows.append({"shear_strain": strain, **fabric_summary(normal, force)})
        rose_rows.append(rose(normal, force).assign(shear_strain=strain))
    fabric = pd.DataFrame(fabric_rows)
    _write_csv(out / "fabric.csv", fabric)
    _write_csv(out / "rose.csv", _strain_first(pd.concat(rose_rows, ignore_index=True)))
    surface = _shear_surface_of(start, snaps[-1], d_mean)
    _write_csv(out / "shear_surface.csv", surface)
    peak = int(np.nanargmax(fabric["a_f"].to_numpy())) if fabric["a_f"].notna().any() else 0
    headline = {
        "mean_soil_diameter": d_mean, "bin_height": bin_height, "snapshots": len(paths),
        "final_shear_strain": float(final["shear_strain"]),
        "rotation_zone_width": float(final["rotation_zone_width"]),
        "rotation_zone_width_in_d": float(final["rotation_zone_width"] / d_mean),
        "dilation_zone_width": float(final["dilation_zone_width"]),
        "dilation_zone_width_in_d": float(final["dilation_zone_width"] / d_mean),
        "localization_band": [float(band[0]), float(band[1])],
        "anisotropy_peak_strain": float(fabric["shear_strain"].iloc[peak]),
        "force_anisotropy_peak": float(fabric["a_f"].iloc[peak]),
        "force_direction_at_peak_deg": float(fabric["theta_f_deg"].iloc[peak]),
        "shear_surface": roughness(surface),
    }
    headline = _nan_to_none(headline)
    atomic_write_text(out / "analysis.json", json.dumps(headline, indent=2))
    return headline


def analyze_run(run_dir: Path) -> dict[str, dict]:
    """analyze_test for every sigma_* folder with snapshots; adds each result to summary.json."""
    run_dir = Path(run_dir)
    folders = sorted(f for f in run_dir.glob("sigma_*") if snapshot_io.in_run(f))
    if not folders:
        raise ValueError(f"{run_dir}: no sigma_*/snapshots/ to analyze (is it a run directory made with "
                         f"[test] snapshot_every_strain > 0?)")
    results = {folder.name: analyze_test(folder) for folder in folders}
    summary_file = run_dir / "summary.json"
    if summary_file.exists():
        summary = json.loads(summary_file.read_text())
        for test in summary.get("tests", []):
            name = f"sigma_{test['sigma_n'] / 1e3:g}"
            if name in results:
                test["analysis"] = results[name]
        atomic_write_text(summary_file, json.dumps(summary, indent=2))
    return results


def _nan_to_none(value):
    """NaN (an undetected band) as None, JSON's null, in nested dicts and lists."""
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_to_none(v) for v in value]
    return None if isinstance(value, float) and not np.isfinite(value) else value


def _moved_with_upper(start: dict, now: dict) -> np.ndarray:
    """Per particle: its x displacement is closer to the upper box's than to the lower box's."""
    dx = particles_of(now).position[:, 0] - particles_of(start).position[:, 0]
    up, low = box_shifts(start, now)
    return np.abs(dx - up) < np.abs(dx - low)


def _shear_surface_of(start: dict, end: dict, d_mean: float) -> pd.DataFrame:
    p0, p1 = particles_of(start), particles_of(end)
    up, low = box_shifts(start, end)
    x_range = (float(start["lower_x"][0]), float(start["lower_x"][1]))
    return shear_surface(p0.position, p1.position[:, 0] - p0.position[:, 0], up, low, x_range,
                         (0.0, float(start["width"])), cell=d_mean)


def _strain_first(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[["shear_strain"] + [c for c in frame.columns if c != "shear_strain"]]


def _write_csv(path: Path, frame: pd.DataFrame) -> None:
    atomic_write_text(path, frame.to_csv(index=False))
