"""The shape of the curves, observed against the model, in a test of its own and in words.

A gap index over fifty features of the whole curve lets the few that tell a curve's shape
(does it peak and soften, does it contract first: SHAPE_FEATURES) drown among the many that
agree, so a model that hardens to the end against specimens that peak and soften could pass
as "no significant gap". The diagnosis therefore also states the gap index over the shape
features alone, against its own yardstick: the largest shape gap that one of the model's
own packing seeds makes against the others (the same null as the whole index). The gap is
significant when either index passes its yardstick.

shape_sentences() says what the curves show in words, read from the features averaged over
the normal stresses: "the model has no peak; the specimens peak at 40 % of the end strain
and soften by 17 %".
"""
from __future__ import annotations

import numpy as np

from tidem.gap.features import ABSOLUTE_FLOORS, PEAK_SOFTENING, split_key
from tidem.gap.where import gap_index

SHAPE_FEATURES = ("softening", "peak_position", "contraction", "contraction_position", "dilation_rate_at_peak")
PEAKS = PEAK_SOFTENING / 2           # a curve that softens by 5 % or more after its maximum has a peak
CONTRACTS = 3 * ABSOLUTE_FLOORS["contraction"]  # a platen that goes down by 30 um or more contracts first
ALIKE = 0.05                         # peaks, softening within 5 % (relative, or of the peak) read as alike


def shape_only(values: dict) -> dict:
    """The entries of a feature dict (or z dict) that are SHAPE_FEATURES."""
    return {k: v for k, v in values.items() if split_key(k)[0] in SHAPE_FEATURES}


def shape_gap(z: dict) -> float:
    """The gap index over the shape features of z alone."""
    return gap_index(shape_only(z))


def shape_null_gaps(nulls: list[tuple[dict, dict]]) -> list[float]:
    """Each seed's shape gap against the other seeds (nulls: scatter.seed_null_residuals)."""
    return [shape_gap({f: g / scale[f] for f, g in shape_only(gap).items() if np.isfinite(g)})
            for gap, scale in nulls]


def _mean(features: dict, name: str) -> float:
    values = [v for k, v in features.items() if split_key(k)[0] == name and split_key(k)[1] is not None
              and np.isfinite(v)]
    return float(np.mean(values)) if values else float("nan")


def _peak_words(who: str, softening: float, position: float) -> str:
    return f"{who} peak{'s' if who == 'the model' else ''} at {100 * position:.0f} % of the end strain and " \
           f"soften{'s' if who == 'the model' else ''} by {100 * softening:.0f} %"


def shape_sentences(observed: dict, model: dict) -> list[str]:
    """What the curves show, observed against the model (feature dicts of tidem/gap/features.py,
    the model's a mean over its seeds), in plain words: the peak, the softening, the initial
    contraction, the peak stress and the dilation, averaged over the normal stresses."""
    soft_o, soft_m = _mean(observed, "softening"), _mean(model, "softening")
    pos_o, pos_m = _mean(observed, "peak_position"), _mean(model, "peak_position")
    said = []
    if np.isfinite(soft_o) and np.isfinite(soft_m):
        peak_o, peak_m = soft_o >= PEAKS, soft_m >= PEAKS
        if peak_o and not peak_m:
            said.append(f"the model has no peak (it hardens to the end); {_peak_words('the specimens', soft_o, pos_o)}")
        elif peak_m and not peak_o:
            said.append(f"the specimens have no peak; {_peak_words('the model', soft_m, pos_m)}")
        elif peak_o and peak_m:
            alike = abs(soft_o - soft_m) < ALIKE
            said.append(f"both peak{' and soften alike' if alike else ''}: {_peak_words('the specimens', soft_o, pos_o)}"
                        f", {_peak_words('the model', soft_m, pos_m)}")
        else:
            said.append("neither the specimens nor the model has a peak: both harden to the end or flatten")
    con_o, con_m = _mean(observed, "contraction"), _mean(model, "contraction")
    if np.isfinite(con_o) and np.isfinite(con_m):
        if con_o >= CONTRACTS and con_m < CONTRACTS:
            said.append(f"the specimens contract by {1e3 * con_o:.2f} mm before they dilate; the model does not "
                        f"({1e3 * con_m:.3f} mm)")
        elif con_m >= CONTRACTS and con_o < CONTRACTS:
            said.append(f"the model contracts by {1e3 * con_m:.2f} mm before it dilates; the specimens do not "
                        f"({1e3 * con_o:.3f} mm)")
        elif con_o >= CONTRACTS:
            said.append(f"both contract first: the specimens by {1e3 * con_o:.2f} mm, the model by {1e3 * con_m:.2f} mm")
    peak_ratio = _mean(model, "peak") / _mean(observed, "peak")
    if np.isfinite(peak_ratio) and abs(peak_ratio - 1) >= ALIKE:
        said.append(f"the model's peaks are {100 * abs(peak_ratio - 1):.0f} % "
                    f"{'higher' if peak_ratio > 1 else 'lower'} than the specimens'")
    dilation_ratio = _mean(model, "max_dilation") / _mean(observed, "max_dilation")
    if np.isfinite(dilation_ratio) and dilation_ratio > 0 and not 0.8 <= dilation_ratio <= 1.25:
        said.append(f"the model dilates {dilation_ratio:.2g} times as much as the specimens")
    return said
