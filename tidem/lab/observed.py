"""Observed shear curves: their index file, read into frames; twin data made from a run.

An index (docs/reference/observed-curves.md) is a TOML or JSON file naming one CSV per normal
stress (columns shear_strain, shear_stress in Pa, optionally normal_disp in m) and the box
size:

    box_length = 0.2        # m
    box_width = 0.2         # m
    [[curve]]
    sigma_kpa = 13.9
    file = "obs_13.9.csv"   # relative to the TOML file
    profile = "profile_13.9.csv"   # optional: the end-of-shear height profile (tidem/gap/regions.py)
    void_ratio = 0.78       # optional: the specimen's state (tidem/lab/specimen.py): its void ratio
    height = 0.2            # (voids / all solids) or dry_density (kg/m3), and its height (m)

Several curves at one sigma_kpa are repeats (specimens prepared alike). A curve's profile
is read into its frame's ``attrs["profile"]``; the gap diagnosis uses it, the calibration
does not. A specimen's stated state goes into ``Observed.specimens``; the
diagnosis and the calibration build the model's samples to it.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.case import CaseError
from tidem.io.atomic import atomic_write_text
from tidem.lab.repeats import mean_curve, mean_std
from tidem.gap.regions import layer_profile, read_profile, run_profile

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib


@dataclass(frozen=True)
class Observed:
    """Measured curves by normal stress (kPa), the box they were measured in (m) and the
    specimens' stated states {normal stress kPa: {"void_ratio" | "dry_density", "height"}}
    (only what the index states). Several specimens at one normal stress are repeats: their
    frames are in ``repeats`` {normal stress kPa: [frame, ...]}, ``curves`` holds their mean
    curve (tidem/lab/repeats.py) and ``specimens`` the mean of their stated states."""

    curves: dict
    box_length: float
    box_width: float
    specimens: dict = field(default_factory=dict)
    repeats: dict = field(default_factory=dict)


STATE_KEYS = ("void_ratio", "dry_density", "height")


def _stated_state(entry: dict, path: Path) -> dict:
    """A curve entry's stated specimen state, each value a positive number; CaseError naming
    the curve and the key otherwise, or when both void_ratio and dry_density are given."""
    state = {k: entry[k] for k in STATE_KEYS if k in entry}
    where = f"{path}: [[curve]] sigma_kpa = {entry['sigma_kpa']}"
    for key, value in state.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise CaseError(f"{where}: {key} = {value!r} must be a number > 0")
    if "void_ratio" in state and "dry_density" in state:
        raise CaseError(f"{where}: give void_ratio or dry_density, not both")
    return {k: float(v) for k, v in state.items()}


def read_observed(path: str | Path) -> Observed:
    """Observed curves from their TOML/JSON index (format in the module docstring); CaseError
    naming the file and what is wrong for a curve that cannot be a measured one (see
    checked_curve)."""
    path = Path(path)
    text = path.read_text()
    data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    for key in ("box_length", "box_width", "curve"):
        if key not in data:
            raise CaseError(f"{path}: the observed data needs '{key}'")
    repeats, states = {}, {}
    for entry in data["curve"]:
        sigma = float(entry["sigma_kpa"])
        frame = checked_curve(pd.read_csv(path.parent / entry["file"]), sigma, entry["file"])
        if "profile" in entry:
            try:
                frame.attrs["profile"] = read_profile(path.parent / entry["profile"])
            except ValueError as err:
                raise CaseError(str(err)) from None
        repeats.setdefault(sigma, []).append(frame)
        state = _stated_state(entry, path)
        if state:
            states.setdefault(sigma, []).append(state)
    specimens = {sigma: {key: float(np.mean([s[key] for s in stated if key in s]))
                         for key in STATE_KEYS if any(key in s for s in stated)}
                 for sigma, stated in states.items()}
    for sigma, stated in specimens.items():
        if "void_ratio" in stated and "dry_density" in stated:
            raise CaseError(f"{path}: the repeats at {sigma:g} kPa state void_ratio and dry_density: give one of them")
    return Observed({sigma: mean_curve(frames) for sigma, frames in repeats.items()}, float(data["box_length"]),
                    float(data["box_width"]), specimens, repeats)


STRESS_RATIO = (0.02, 3.0)  # shear stress over normal stress a soil's measured peak lies within


def checked_curve(frame: pd.DataFrame, sigma_kpa: float, name: str) -> pd.DataFrame:
    """A curve as measured, or CaseError naming the file: a column missing or not numeric, a
    strain that does not increase from row to row or looks like a percentage, a peak shear
    stress whose ratio to the normal stress lies outside STRESS_RATIO (a unit slip: kPa for Pa)."""
    missing = {"shear_strain", "shear_stress"} - set(frame.columns)
    if missing:
        raise CaseError(f"{name}: missing column(s) {sorted(missing)}")
    for column in ("shear_strain", "shear_stress", "normal_disp"):
        if column in frame and not (pd.api.types.is_numeric_dtype(frame[column])
                                    and np.isfinite(frame[column].to_numpy()).all()):
            raise CaseError(f"{name}: column {column} must hold numbers on every row")
    if len(frame) < 2:
        raise CaseError(f"{name}: {len(frame)} row(s); a curve needs at least 2")
    strain = frame["shear_strain"].to_numpy()
    back = np.flatnonzero(np.diff(strain) <= 0)
    if len(back):
        k = int(back[0])
        raise CaseError(f"{name}: shear_strain must increase from row to row; row {k + 3} has {strain[k + 1]:g} "
                        f"after {strain[k]:g} (clean the export with `tidem observed import`)")
    if strain[-1] > 1.0:
        raise CaseError(f"{name}: shear_strain reaches {strain[-1]:g}; a strain is a fraction (0.05, not 5 %)")
    ratio = float(frame["shear_stress"].max()) / (1e3 * sigma_kpa)
    if not STRESS_RATIO[0] <= ratio <= STRESS_RATIO[1]:
        slip = " (kPa written where Pa is meant?)" if ratio < STRESS_RATIO[0] else " (Pa where kPa is meant?)"
        raise CaseError(f"{name}: the peak shear stress is {ratio:.3g} x the normal stress {sigma_kpa:g} kPa, outside "
                        f"{STRESS_RATIO[0]:g}-{STRESS_RATIO[1]:g}: shear_stress must be in Pa{slip}")
    return frame


def with_noise(curve: pd.DataFrame, noise: float, rng: np.random.Generator) -> pd.DataFrame:
    """The curve with Gaussian noise of `noise` x its peak added to its shear stress (the
    measurement noise model of twin data)."""
    stress = curve["shear_stress"]
    return curve.assign(shear_stress=stress + noise * stress.max() * rng.standard_normal(len(curve)))


def observed_from_run(run_dir: str | Path, index: str | Path, noise: float = 0.0, seed: int = 0,
                      sample_report: dict | None = None) -> Path:
    """Observed data made from a tidem run (twin data): each normal stress's shear_strain,
    shear_stress and normal_disp, with Gaussian noise of `noise` x the curve's peak added to
    the stress, and, when the run wrote snapshots, its end-of-shear profile as one marker
    per layer (noise-free); written beside the TOML index `index`. With the run's
    `sample_report` (geometry/sample.py), each specimen's state too: the void ratio the
    sample reached and its height."""
    run_dir, index = Path(run_dir), Path(index)
    index.parent.mkdir(parents=True, exist_ok=True)
    case = json.loads((run_dir / "case.json").read_text())
    rng = np.random.default_rng(seed)
    lines = [f"box_length = {case['box']['length']}", f"box_width = {case['box']['width']}"]
    for folder in sorted(run_dir.glob("sigma_*")):
        frame = with_noise(pd.read_csv(folder / "shear.csv")[["shear_strain", "shear_stress", "normal_disp"]],
                           noise, rng)
        name = f"observed_{folder.name}.csv"
        atomic_write_text(index.parent / name, frame.to_csv(index=False))
        lines += ["[[curve]]", f"sigma_kpa = {folder.name.removeprefix('sigma_')}", f'file = "{name}"']
        if sample_report is not None:
            lines += [f"void_ratio = {sample_report['void_ratio']!r}", f"height = {sample_report['sample_height']!r}"]
        profile = run_profile(folder)
        if profile is not None:
            atomic_write_text(index.parent / f"profile_{folder.name}.csv", layer_profile(profile).to_csv(index=False))
            lines.append(f'profile = "profile_{folder.name}.csv"')
    atomic_write_text(index, "\n".join(lines) + "\n")
    return index


def check_same_box(case, observed: Observed) -> None:
    """CaseError unless the observed curves come from a box of the case's length and width."""
    if not (np.isclose(case.box.length, observed.box_length) and np.isclose(case.box.width, observed.box_width)):
        raise CaseError(f"the observed box is {observed.box_length} x {observed.box_width} m, the case's "
                        f"{case.box.length} x {case.box.width} m: stresses would not compare")


COMPARED = ("peak", "residual", "softening", "peak_position", "contraction", "max_dilation", "cohesion",
            "friction_deg")


def run_curves(run_dir: str | Path) -> dict[float, pd.DataFrame]:
    """A run's curves {normal stress kPa: its shear.csv frame}."""
    return {float(f.name.removeprefix("sigma_")): pd.read_csv(f / "shear.csv")
            for f in Path(run_dir).glob("sigma_*") if (f / "shear.csv").exists()}


def compared_to_observed(model_runs: list[dict[float, pd.DataFrame]], observed: Observed) -> list[dict]:
    """Model against observed, on the normal stresses both have: per stress (sigma_kpa None for
    the envelope) and COMPARED feature (tidem/gap/features.py, read alike from both), the
    model's mean over its runs (one per seed), their sample standard deviation (None for one
    run), the observed value, model - observed, and z = (model - observed) / that deviation."""
    from tidem.gap.features import features_of, split_key
    common = sorted(set(observed.curves).intersection(*model_runs))
    if not common:
        raise CaseError(f"the observed normal stresses {sorted(observed.curves)} kPa include none the model ran "
                        f"({sorted(model_runs[0])} kPa)")
    seen = features_of({s: observed.curves[s] for s in common}, observed.box_length)
    model = [features_of({s: run[s] for s in common}, observed.box_length) for run in model_runs]
    rows = []
    for key, value in seen.items():
        name, sigma = split_key(key)
        if name not in COMPARED or not math.isfinite(value):
            continue
        stat = mean_std([m[key] for m in model])
        difference = None if stat["mean"] is None else stat["mean"] - value
        rows.append({"sigma_kpa": sigma, "quantity": name, "model": stat["mean"], "model_std": stat["std"],
                     "observed": value, "difference": difference,
                     "z": difference / stat["std"] if difference is not None and stat["std"] else None})
    return rows
