"""Where the gap lies: each feature's gap (observed - model) in units of its scale
(tidem/gap/scatter.py), ranked, and summarised by feature, normal stress and part of the
curve. A window feature's part is read from the observed curve: "pre-peak" when the
window ends before the observed peak position, "peak" when it holds it, "post-peak" after.
Region features (observed end-of-shear profiles, tidem/gap/regions.py) are the part
"region" and are also summarised by layer of the sample.

The size of a gap over a set of features is its gap index D = sqrt(mean_f rho(z_f)), with
rho the Huber loss (z^2 up to |z| = Z_CAP, then growing linearly, 2 Z_CAP |z| - Z_CAP^2):
about 1 when the observation is another draw of the model's own scatter; SIGNIFICANT_GAP or
more is a gap, unless one of the model's own seeds is as far from the others
(tidem/gap/scatter.py: seed_null_gaps). A DEM feature's scatter over a few seeds has heavy tails (one packing locks
late and its curve keeps rising), so one feature far out counts linearly, not squared; a
real effect moves several."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tidem.gap.features import is_region, region_parts, split_key, unit_of
from tidem.gap.regions import layer_label

SIGNIFICANT_GAP = 2.0   # D at or above this: a significant gap (twice the scatter, RMS)
Z_CAP = 4.0             # beyond this |z| a feature counts linearly in the gap index (Huber)

_PARTS = {"stiffness": "pre-peak", "peak": "peak", "peak_position": "peak", "residual": "post-peak",
          "softening": "post-peak", "contraction": "dilation", "contraction_position": "dilation",
          "max_dilation": "dilation", "dilation_rate": "dilation", "dilation_rate_at_peak": "dilation",
          "cohesion": "envelope", "friction_deg": "envelope"}


def part_of(key: str, observed: dict) -> str:
    """The part of the curve a feature describes (module docstring)."""
    name, sigma = split_key(key)
    if is_region(name):
        return "region"
    if not name.startswith("window_"):
        return _PARTS[name]
    lo, hi = (float(x) for x in name.removeprefix("window_").split("_"))
    peak = observed.get(f"peak_position@{sigma:g}", math.nan)
    return "pre-peak" if hi <= peak else ("peak" if lo <= peak else "post-peak")


def z_scores(observed: dict, model: dict, scale: dict) -> dict:
    """(observed - model) / scale for every feature finite in both."""
    return {k: (observed[k] - model[k]) / scale[k] for k in model
            if k in observed and np.isfinite(observed[k]) and np.isfinite(model[k])}


def huber(z) -> np.ndarray:
    """rho(z) of the module docstring, elementwise."""
    a = np.abs(np.asarray(z, float))
    return np.where(a <= Z_CAP, a ** 2, 2 * Z_CAP * a - Z_CAP ** 2)


def gap_index(z: dict) -> float:
    """D = sqrt(mean rho(z)) (0 for no features)."""
    return float(np.sqrt(np.mean(huber(list(z.values()))))) if z else 0.0


def gap_table(observed: dict, model: dict, scale: dict) -> pd.DataFrame:
    """One row per feature, largest |z| first: feature, sigma_kpa, part, region (the layer of
    a region feature, else None), unit, observed, model, gap (observed - model), scale, z."""
    z = z_scores(observed, model, scale)
    rows = [{"feature": split_key(k)[0], "sigma_kpa": split_key(k)[1], "part": part_of(k, observed),
             "region": layer_label(region_parts(split_key(k)[0])[1]) if is_region(split_key(k)[0]) else None,
             "unit": unit_of(k), "observed": observed[k], "model": model[k], "gap": observed[k] - model[k],
             "scale": scale[k], "z": value} for k, value in z.items()]
    table = pd.DataFrame(rows, columns=["feature", "sigma_kpa", "part", "region", "unit", "observed", "model",
                                        "gap", "scale", "z"])
    return table.reindex(table["z"].abs().sort_values(ascending=False).index).reset_index(drop=True)


def where_summary(table: pd.DataFrame) -> dict:
    """RMS z by feature, by normal stress, by part of the curve and by layer of the sample
    (region features only; empty without them), each largest first."""
    def by(column):
        groups = table.dropna(subset=[column]).groupby(column)["z"]
        d = {str(k): float(np.sqrt(np.mean(v ** 2))) for k, v in groups}
        return dict(sorted(d.items(), key=lambda kv: -kv[1]))
    return {"by_feature": by("feature"), "by_sigma_kpa": by("sigma_kpa"), "by_part": by("part"),
            "by_region": by("region")}
