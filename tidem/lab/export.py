"""A laboratory's direct shear export read into observed curves (`tidem observed import`).

An import file (TOML) says how the export reads:

    box_length = 0.06                 # m
    box_width = 0.06                  # m
    min_strain = 0.05                 # optional: every curve must reach this shear strain
    [columns]                         # a tidem quantity = the export's column and its unit
    shear_disp = { name = "Horizontal displacement", unit = "mm" }
    shear_force = { name = "Shear load", unit = "N" }          # or shear_stress, in a stress unit
    normal_disp = { name = "Vertical displacement", unit = "mm", sign = -1 }   # optional
    normal_force = { name = "Normal load", unit = "N" }        # or normal_stress
    stage = { name = "Stage", shear = "Shear" }                 # optional: the shearing stage's rows
    [[specimen]]
    file = "DS-50-A.csv"              # relative to the import file
    sigma_kpa = 50                    # optional: else the export's normal load gives it
    height = 0.025                    # optional: the specimen's stated state, as in an index
    void_ratio = 0.63

sign = -1 flips a column whose positive direction is the other way (a vertical displacement
that counts settlement as positive: tidem's normal_disp is positive in dilation).

Each specimen's curve is cleaned, and every change is reported: the rows before the shearing
stage (the stage column, else the rows before the shear displacement starts to grow), a stage
restarted after a few rows (the rows before the restart), stale rows (a reading repeated
unchanged), rows whose displacement does not advance, and sign glitches near zero (a shear
stress of the wrong sign below 2 % of the peak, set to 0). A file that cannot be a measured
curve is an error naming it before anything is written: a column missing, a unit unknown, the
displacement going back after the start, the normal load not constant, a curve shorter than
min_strain, a shear stress implausible for its normal stress.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.case import CaseError
from tidem.lab.observed import STATE_KEYS, _stated_state, checked_curve

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

UNITS = {"length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "in": 0.0254},
         "force": {"N": 1.0, "kN": 1e3, "lbf": 4.4482216},
         "stress": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "psi": 6894.757}}
QUANTITIES = {"shear_disp": "length", "normal_disp": "length", "shear_force": "force", "shear_stress": "stress",
              "normal_force": "force", "normal_stress": "stress"}
NORMAL_LOAD_TOLERANCE = 0.05  # the normal stress during the shear may stray this far from its median
RESTART_SHARE = 0.2  # a displacement that falls back within this share of the record restarts the stage
GLITCH_SHARE = 0.02  # a shear stress of the wrong sign below this share of the peak is a glitch


@dataclass(frozen=True)
class Imported:
    """One specimen's cleaned curve (shear_strain, shear_stress Pa, normal_disp m), its normal
    stress (kPa), stated state and the list of changes made to it, in words."""
    curve: pd.DataFrame
    sigma_kpa: float
    state: dict
    changes: list
    source: str


def read_import_file(path: str | Path) -> dict:
    """The import file's settings, checked: the box, the columns with known units, the specimens."""
    path = Path(path)
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{path}: not valid TOML: {err}") from None
    for key in ("box_length", "box_width"):
        if not isinstance(spec.get(key), (int, float)) or not 0 < spec[key] <= 10:
            raise CaseError(f"{path}: {key} must be the box's inside in m, 0 to 10 (got {spec.get(key)!r})")
    columns = spec.get("columns")
    if not isinstance(columns, dict):
        raise CaseError(f"{path}: [columns] must name the export's columns")
    for need in (("shear_disp",), ("shear_force", "shear_stress"), ("normal_force", "normal_stress")):
        if not any(n in columns for n in need):
            raise CaseError(f"{path}: [columns] needs {' or '.join(need)}")
    for key, column in columns.items():
        if key == "stage":
            if not isinstance(column, dict) or not {"name", "shear"} <= set(column):
                raise CaseError(f"{path}: columns.stage needs name and shear (the stage's value on its rows)")
            continue
        if key not in QUANTITIES:
            raise CaseError(f"{path}: columns.{key} is unknown; allowed: {', '.join(QUANTITIES)}, stage")
        if not isinstance(column, dict) or "name" not in column:
            raise CaseError(f"{path}: columns.{key} needs the export's column name")
        units = UNITS[QUANTITIES[key]]
        if column.get("unit") not in units:
            raise CaseError(f"{path}: columns.{key} unit {column.get('unit')!r} is unknown; a {QUANTITIES[key]} "
                            f"is in {', '.join(units)}")
        if column.get("sign", 1) not in (1, -1):
            raise CaseError(f"{path}: columns.{key} sign must be 1 or -1")
    specimens = spec.get("specimen")
    if not isinstance(specimens, list) or not specimens:
        raise CaseError(f"{path}: name each export file in a [[specimen]] with its file")
    minimum = spec.get("min_strain", 0.0)
    if not isinstance(minimum, (int, float)) or not 0 <= minimum < 1:
        raise CaseError(f"{path}: min_strain must be a shear strain from 0 to 1 (got {minimum!r})")
    return {**spec, "min_strain": float(minimum), "folder": path.parent, "path": path}


def _si(frame: pd.DataFrame, columns: dict, name: str) -> pd.DataFrame:
    """The export's named columns in SI units and tidem's signs."""
    out = {}
    for key, column in columns.items():
        if key == "stage":
            continue
        if column["name"] not in frame:
            raise CaseError(f"{name}: no column {column['name']!r} (columns.{key}); its columns: "
                            f"{', '.join(map(str, frame.columns))}")
        values = pd.to_numeric(frame[column["name"]], errors="coerce")
        if values.isna().any():
            row = int(np.flatnonzero(values.isna().to_numpy())[0]) + 2
            raise CaseError(f"{name}: column {column['name']!r} holds no number on row {row}")
        out[key] = values.to_numpy(float) * UNITS[QUANTITIES[key]][column["unit"]] * column.get("sign", 1)
    return pd.DataFrame(out)


def _rows(indices) -> str:
    """File rows (1 is the header) of data indices, as ranges."""
    rows = sorted(int(i) + 2 for i in indices)
    spans, start = [], rows[0]
    for a, b in zip(rows, rows[1:] + [None]):
        if b != a + 1:
            spans.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(spans)


def clean_specimen(spec: dict, entry: dict) -> Imported:
    """One [[specimen]] of the import file read, cleaned and checked (module docstring)."""
    name = str(entry.get("file"))
    path = spec["folder"] / name
    if not path.exists():
        raise CaseError(f"{spec['path']}: [[specimen]] file {name!r} does not exist")
    raw = pd.read_csv(path, sep=None, engine="python")
    columns = spec["columns"]
    frame = _si(raw, columns, name)
    length, area = spec["box_length"], spec["box_length"] * spec["box_width"]
    tolerance = 1e-4 * length  # a displacement below this is no movement
    changes, keep = [], np.arange(len(frame))
    if "stage" in columns:
        stage = raw[columns["stage"]["name"]].astype(str).str.strip() == str(columns["stage"]["shear"])
        if not stage.any():
            raise CaseError(f"{name}: no row has {columns['stage']['name']} = {columns['stage']['shear']!r}")
        keep = np.flatnonzero(stage.to_numpy())
        if keep[0] > 0:
            changes.append(f"rows {_rows(range(keep[0]))} before the shearing stage dropped")
    else:
        disp = frame["shear_disp"].to_numpy()
        moving = np.flatnonzero(disp - disp[0] > tolerance)
        if not len(moving):
            raise CaseError(f"{name}: the shear displacement never grows")
        first = max(int(moving[0]) - 1, 0)
        if first > 0:
            changes.append(f"rows {_rows(range(first))} before the shear displacement grows dropped")
        keep = keep[first:]
    disp = frame["shear_disp"].to_numpy()[keep]
    falls = np.flatnonzero(np.diff(disp) < -tolerance)
    for fall in falls:
        if fall + 1 <= RESTART_SHARE * len(keep):
            changes.append(f"rows {_rows(keep[:fall + 1])} dropped: the stage restarted on row {keep[fall + 1] + 2}")
            keep, disp = keep[fall + 1:], disp[fall + 1:]
            break
        raise CaseError(f"{name}: the shear displacement goes back on row {keep[fall + 1] + 2} "
                        f"({1e3 * disp[fall]:.4g} to {1e3 * disp[fall + 1]:.4g} mm): it must increase")
    else:
        if len(falls):
            raise CaseError(f"{name}: the shear displacement goes back after the start")
    values = frame.iloc[keep].to_numpy()
    same = np.all(values[1:] == values[:-1], axis=1)
    stale = [keep[k + 1] for k in np.flatnonzero(same)]
    keep = np.array([i for k, i in enumerate(keep) if k == 0 or not same[k - 1]])
    if stale:
        changes.append(f"{len(stale)} stale rows (a reading repeated unchanged) dropped: rows {_rows(stale)}")
    disp = frame["shear_disp"].to_numpy()[keep]
    advancing = np.concatenate([[True], disp[1:] > np.maximum.accumulate(disp)[:-1]])
    if not advancing.all():
        changes.append(f"{int((~advancing).sum())} rows whose displacement did not advance dropped: rows "
                       f"{_rows(keep[~advancing])}")
        keep = keep[advancing]
    shear = (frame["shear_stress"].to_numpy() if "shear_stress" in frame else frame["shear_force"].to_numpy() / area)[keep]
    normal = (frame["normal_stress"].to_numpy() if "normal_stress" in frame else frame["normal_force"].to_numpy() / area)[keep]
    median = float(np.median(normal))
    if not median > 0:
        raise CaseError(f"{name}: the normal load is not positive (median {median:g} Pa)")
    stray = np.abs(normal / median - 1.0)
    if stray.max() > NORMAL_LOAD_TOLERANCE:
        raise CaseError(f"{name}: the normal load is not constant during the shear: {normal.min() / 1e3:.4g} to "
                        f"{normal.max() / 1e3:.4g} kPa (more than {100 * NORMAL_LOAD_TOLERANCE:g} % from its median)")
    sigma = float(entry.get("sigma_kpa", median / 1e3))
    if abs(sigma * 1e3 / median - 1.0) > NORMAL_LOAD_TOLERANCE:
        raise CaseError(f"{name}: sigma_kpa = {sigma:g} but the export's normal load gives {median / 1e3:.4g} kPa")
    peak = float(shear.max())
    glitch = (shear < 0) & (np.abs(shear) < GLITCH_SHARE * peak)
    if glitch.any():
        changes.append(f"{int(glitch.sum())} sign glitches near zero (shear stress below {100 * GLITCH_SHARE:g} % of "
                       f"the peak, of the wrong sign) set to 0: rows {_rows(keep[glitch])}")
        shear = np.where(glitch, 0.0, shear)
    disp = frame["shear_disp"].to_numpy()[keep]
    curve = pd.DataFrame({"shear_strain": (disp - disp[0]) / length, "shear_stress": shear})
    if "normal_disp" in frame:
        vertical = frame["normal_disp"].to_numpy()[keep]
        curve["normal_disp"] = vertical - vertical[0]
    end = float(curve["shear_strain"].iloc[-1])
    if end < spec["min_strain"]:
        raise CaseError(f"{name}: the curve reaches a shear strain of {end:.4g}, shorter than min_strain "
                        f"{spec['min_strain']:g}")
    checked_curve(curve, sigma, name)
    state = _stated_state({**entry, "sigma_kpa": sigma}, spec["path"])
    return Imported(curve, sigma, state, changes, name)


def import_export(import_file: str | Path) -> tuple[dict, list[Imported]]:
    """Every specimen of an import file, cleaned and checked; nothing is written."""
    spec = read_import_file(import_file)
    return spec, [clean_specimen(spec, entry) for entry in spec["specimen"]]


def index_text(spec: dict, specimens: list[Imported], files: list[str]) -> str:
    """The observed index (TOML) of the imported curves, their files named in `files`."""
    lines = ["# written by `tidem observed import`", f"box_length = {spec['box_length']!r}",
             f"box_width = {spec['box_width']!r}"]
    for specimen, file in zip(specimens, files):
        lines += ["", "[[curve]]", f"sigma_kpa = {specimen.sigma_kpa:.6g}", f'file = "{file}"',
                  f"# from {specimen.source}"]
        lines += [f"{key} = {specimen.state[key]!r}" for key in STATE_KEYS if key in specimen.state]
    return "\n".join(lines) + "\n"


def curve_files(specimens: list[Imported]) -> list[str]:
    """A file name per curve: observed_<kPa>kPa.csv, with _2, _3 ... for repeats."""
    seen, names = {}, []
    for specimen in specimens:
        key = f"{specimen.sigma_kpa:.6g}"
        seen[key] = seen.get(key, 0) + 1
        names.append(f"observed_{key}kPa" + ("" if seen[key] == 1 else f"_{seen[key]}") + ".csv")
    return names


def strain_at_peak(curve: pd.DataFrame) -> float:
    """The strain of the curve's largest shear stress."""
    return float(curve["shear_strain"].iloc[int(np.argmax(curve["shear_stress"].to_numpy()))])


def summary_line(specimen: Imported) -> str:
    """One line on a specimen's imported curve."""
    curve = specimen.curve
    text = (f"{specimen.source}: {specimen.sigma_kpa:.4g} kPa, {len(curve)} rows to strain "
            f"{curve['shear_strain'].iloc[-1]:.4g}, peak {curve['shear_stress'].max() / 1e3:.4g} kPa at "
            f"{strain_at_peak(curve):.4g}")
    return text + ("" if not specimen.changes else "; " + "; ".join(specimen.changes))
