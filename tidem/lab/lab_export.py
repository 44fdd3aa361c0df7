"""A model's curve written as a laboratory's export, with the quirks real exports have, so
that the import (tidem/lab/export.py) and what follows it are checked on data the model did
not make tidy: twin data for the lab chain (benchmarks/yade_lab_twin.py).

The export (semicolon separated, the columns of IMPORT_COLUMNS: mm, N, the vertical
displacement counting settlement as positive) holds per curve: CONSOLIDATION_ROWS rows of
the consolidation stage, a shear stage restarted after RESTART_ROWS rows, the curve with
Gaussian noise of `noise` x its peak on the shear load, a stale reading repeated for 5-11
rows at a random place, and two sign glitches near zero (a shear load of the wrong sign at
the start).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from tidem.io.atomic import atomic_write_text

CONSOLIDATION_ROWS = 6
RESTART_ROWS = 3
IMPORT_COLUMNS = """[columns]
shear_disp = { name = "Horizontal displacement", unit = "mm" }
shear_force = { name = "Shear load", unit = "N" }
normal_disp = { name = "Vertical displacement", unit = "mm", sign = -1 }
normal_force = { name = "Normal load", unit = "N" }
stage = { name = "Stage", shear = "Shear" }
"""


def export_rows(curve: pd.DataFrame, area: float, sigma_kpa: float, rng: np.random.Generator,
                noise: float = 0.0) -> pd.DataFrame:
    """The export's rows for one curve (shear_disp m, shear_stress Pa, normal_disp m up = dilation,
    as in shear.csv), module docstring; `area` the box's (m2)."""
    load = sigma_kpa * 1e3 * area
    mm = 1e3
    rows = [("Consolidation", 0.0, 0.0, 0.01 * k, load) for k in range(CONSOLIDATION_ROWS)]
    step = float(np.median(np.diff(curve["shear_disp"])))
    rows += [("Shear", mm * step * k, 0.3 * k, 0.06, load) for k in range(RESTART_ROWS)]
    tau = curve["shear_stress"].to_numpy(float)
    force = (tau + noise * tau.max() * rng.standard_normal(len(tau))) * area
    force[1:3] = -0.01 * tau.max() * area  # sign glitches near zero
    stale_at, stale_rows = int(rng.integers(len(tau) // 4, 3 * len(tau) // 4)), int(rng.integers(5, 12))
    for k, (x, f, z) in enumerate(zip(curve["shear_disp"], force, curve["normal_disp"])):
        rows.append(("Shear", mm * x, f, 0.06 - mm * z, load))
        if k == stale_at:
            rows += [rows[-1]] * stale_rows
    return pd.DataFrame(rows, columns=["Stage", "Horizontal displacement", "Shear load", "Vertical displacement",
                                       "Normal load"])


def write_lab_export(curves: dict[str, tuple[pd.DataFrame, float, dict]], folder: Path, box_length: float,
                     box_width: float, min_strain: float, seed: int = 0, noise: float = 0.0) -> Path:
    """Each {file name: (curve, sigma kPa, stated state {height, void_ratio})} as an export in
    FOLDER, and FOLDER/import.toml that reads them; returns the import file."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    text = f"box_length = {box_length!r}\nbox_width = {box_width!r}\nmin_strain = {min_strain!r}\n\n{IMPORT_COLUMNS}"
    for name, (curve, sigma, state) in curves.items():
        rows = export_rows(curve, box_length * box_width, sigma, rng, noise)
        atomic_write_text(folder / name, rows.to_csv(index=False, sep=";"))
        text += f'\n[[specimen]]\nfile = "{name}"\n' + "".join(f"{k} = {v!r}\n" for k, v in state.items())
    atomic_write_text(folder / "import.toml", text)
    return folder / "import.toml"
