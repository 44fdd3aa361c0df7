"""Which effect explains which part of the gap: the calibration gap split by part of the
curve (tidem/gap/where.py: pre-peak, peak, post-peak, dilation, envelope, region) and
normal stress, and per effect, at its fitted strength, the share of each part's gap it
explains (the explained fraction of tidem/gap/which.py restricted to the part's features):

    share_P = 1 - |g_P - d_P(s*)|^2 / |g_P|^2        (Huber loss, as for the whole gap)

A part whose own gap index is below PART_GAP (within the model's scatter) has no gap to
explain: its shares are None. The sentence of a verdict reads from the shares summed over
the normal stresses: the parts an effect explains (share >= the verdict's MIN_EXPLAINED)
and the parts whose gap stays unexplained.

Where an effect acts (:func:`acting_parts`) is read from its own signature: the gap index,
in scatter units, that its change at the top of its range makes in each part over all
normal stresses; the part where that is largest is the part it acts on.
"""
from __future__ import annotations

import numpy as np

from tidem.gap.features import split_key
from tidem.gap.where import gap_index, part_of
from tidem.gap.which import Signature, explained_fraction

PART_GAP = 1.0          # a part's gap index below this: no gap there
PART_ORDER = ("pre-peak", "peak", "post-peak", "dilation", "envelope", "region")


def _groups(keys: list[str], observed: dict) -> dict[tuple[str, float | None], list[str]]:
    """Feature keys by (part, normal stress kPa; None for the envelope and the whole part)."""
    groups: dict = {}
    for k in keys:
        part, sigma = part_of(k, observed), split_key(k)[1]
        groups.setdefault((part, sigma), []).append(k)
        if sigma is not None:
            groups.setdefault((part, None), []).append(k)
    return groups


def by_part(gap: dict, scale: dict, observed: dict, signatures: dict[str, Signature],
            strengths: dict[str, float]) -> list[dict]:
    """One row per part and normal stress (sigma_kpa None: the part over all normal stresses),
    in PART_ORDER: its features, its gap index and {effect: share of its gap (None: no gap)}.
    gap: observed - model per feature (calibration); scale: the features' scatter."""
    keys = [k for k in gap if np.isfinite(gap[k]) and np.isfinite(scale.get(k, np.nan))]
    rows = []
    for (part, sigma), members in _groups(keys, observed).items():
        g = np.array([gap[k] / scale[k] for k in members])
        index = gap_index(dict(zip(members, g)))
        shares = {}
        for name, signature in signatures.items():
            d = signature.at(strengths[name], members) / np.array([scale[k] for k in members])
            finite = np.isfinite(d)
            shares[name] = (explained_fraction(g[finite], d[finite]) if index >= PART_GAP and finite.any()
                            else None)
        rows.append({"part": part, "sigma_kpa": sigma, "features": len(members), "gap_index": index,
                     "explained": shares})
    rows.sort(key=lambda r: (PART_ORDER.index(r["part"]), r["sigma_kpa"] is not None, r["sigma_kpa"] or 0.0))
    return rows


def acting_parts(signatures: dict[str, Signature], scale: dict, observed: dict) -> dict[str, dict]:
    """{effect: {"part": the part its signature moves most, "index_at_top": {part: gap index of
    its change at the top of its range, in scatter units}}} (module docstring); the parts
    are classified by the observed curve, as the by-part rows are."""
    out = {}
    for name, signature in signatures.items():
        top = signature.changes[-1]
        keys = [k for k in top if np.isfinite(top[k]) and np.isfinite(scale.get(k, np.nan)) and scale[k] > 0]
        index = {part: gap_index({k: top[k] / scale[k] for k in members})
                 for (part, sigma), members in _groups(keys, observed).items() if sigma is None}
        ordered = {part: index[part] for part in PART_ORDER if part in index}
        out[name] = {"part": max(ordered, key=ordered.get) if ordered else None, "index_at_top": ordered}
    return out


def verdict_sentence(effect: str | None, rows: list[dict], min_explained: float) -> str:
    """"<effect> explains the peak (0.82), post-peak (0.75) gaps; the pre-peak (D 14.2) gap
    stays unexplained" from the parts over all normal stresses."""
    whole = [r for r in rows if r["sigma_kpa"] is None and r["gap_index"] >= PART_GAP]
    if not whole:
        return "no part of the curve has a gap above the model's scatter"
    explained = [r for r in whole if effect and (r["explained"].get(effect) or 0.0) >= min_explained]
    left = [r for r in whole if r not in explained]
    parts = []
    if explained:
        listed = ", ".join(f"{r['part']} ({r['explained'][effect]:.2f})" for r in explained)
        parts.append(f"{effect} explains the {listed} gap{'s' if len(explained) > 1 else ''}")
    if left:
        listed = ", ".join(f"{r['part']} (D {r['gap_index']:.1f})" for r in left)
        parts.append((f"the {listed} gaps stay unexplained" if len(left) > 1 else f"the {listed} gap stays unexplained")
                     if explained or not effect else f"{effect} explains no part's gap: {listed}")
    return "; ".join(parts)
