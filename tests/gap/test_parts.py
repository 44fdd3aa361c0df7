"""The gap's attribution by part of the curve (tidem/gap/parts.py) on synthetic signatures
whose shares are known exactly."""
import pytest

from tidem.gap.parts import acting_parts, by_part, verdict_sentence
from tidem.gap.which import Signature, signature_of

# observed peak position 0.1: window_0_0.08 is pre-peak, peak@10 is the peak, residual@10 post-peak
OBSERVED = {"peak_position@10": 0.1, "peak_position@20": 0.1}
SCALE = {"window_0_0.08@10": 1e3, "peak@10": 1e3, "peak@20": 1e3, "residual@10": 1e3, "residual@20": 1e3}
# the observation: +8 kPa of peak and residual at both stresses (8 scatter units), and a pre-peak
# mismatch of -15 kPa that no effect makes
GAP = {"window_0_0.08@10": -15e3, "peak@10": 8e3, "peak@20": 8e3, "residual@10": 8e3, "residual@20": 8e3}


def stronger(s):
    """+8 kPa of peak and residual per unit strength, the pre-peak untouched."""
    return {"window_0_0.08@10": 0.0, "peak@10": 8e3 * s, "peak@20": 8e3 * s, "residual@10": 8e3 * s,
            "residual@20": 8e3 * s}


def peak_only(s):
    """+8 kPa of peak per unit strength and -8 kPa of residual (it makes the post-peak gap worse)."""
    return {"window_0_0.08@10": 0.0, "peak@10": 8e3 * s, "peak@20": 8e3 * s, "residual@10": -8e3 * s,
            "residual@20": -8e3 * s}


SIGNATURES = {name: Signature([0.0, 1.0], [f(0.0), f(1.0)]) for name, f in (("stronger", stronger),
                                                                          ("peak_only", peak_only))}


def test_each_part_gets_the_share_its_features_give():
    rows = by_part(GAP, SCALE, OBSERVED, SIGNATURES, {"stronger": 1.0, "peak_only": 1.0})
    whole = {r["part"]: r for r in rows if r["sigma_kpa"] is None}
    assert list(whole) == ["pre-peak", "peak", "post-peak"]  # the parts in the curve's order
    assert whole["peak"]["explained"]["stronger"] == pytest.approx(1.0)
    assert whole["post-peak"]["explained"]["stronger"] == pytest.approx(1.0)
    assert whole["pre-peak"]["explained"]["stronger"] == pytest.approx(0.0)
    assert whole["peak"]["explained"]["peak_only"] == pytest.approx(1.0)
    # the residual gap 8 turned to 16, both beyond the Huber cap 4: 1 - huber(16) / huber(8)
    assert whole["post-peak"]["explained"]["peak_only"] == pytest.approx(1 - (2 * 4 * 16 - 16) / (2 * 4 * 8 - 16))
    assert whole["pre-peak"]["gap_index"] == pytest.approx((2 * 4 * 15 - 16) ** 0.5)
    per_stress = [r for r in rows if r["part"] == "peak" and r["sigma_kpa"] is not None]
    assert [r["sigma_kpa"] for r in per_stress] == [10.0, 20.0]


def test_a_part_within_the_scatter_has_no_share_and_the_sentence_names_what_is_left():
    gap = {**GAP, "window_0_0.08@10": 0.5e3}  # half a scatter unit: no pre-peak gap
    rows = by_part(gap, SCALE, OBSERVED, SIGNATURES, {"stronger": 1.0, "peak_only": 1.0})
    pre = next(r for r in rows if r["part"] == "pre-peak" and r["sigma_kpa"] is None)
    assert pre["explained"] == {"stronger": None, "peak_only": None}
    assert verdict_sentence("stronger", rows, 0.5) == "stronger explains the peak (1.00), post-peak (1.00) gaps"
    rows = by_part(GAP, SCALE, OBSERVED, SIGNATURES, {"stronger": 1.0, "peak_only": 1.0})
    assert verdict_sentence("stronger", rows, 0.5) == ("stronger explains the peak (1.00), post-peak (1.00) gaps; "
                                                       "the pre-peak (D 10.2) gap stays unexplained")


def test_an_effect_acts_on_the_part_its_signature_moves_most_in_scatter_units():
    observed = {"peak_position@10": 0.2}
    base = {"peak@10": 30e3, "residual@10": 20e3, "window_0_0.08@10": 10e3, "max_dilation@10": 0.01}
    strong = {**base, "peak@10": 33e3, "residual@10": 20.5e3, "window_0_0.08@10": 10.2e3}
    scale = {"peak@10": 1e3, "residual@10": 0.25e3, "window_0_0.08@10": 0.1e3, "max_dilation@10": 1e-3}
    parts = acting_parts({"e": signature_of([0.0, 1.0], [base, strong])}, scale, observed)["e"]
    # 3.0 scatter units at the peak, 2.0 post-peak and pre-peak (the window ends before the peak), 0 in dilation
    assert parts["index_at_top"] == pytest.approx({"pre-peak": 2.0, "peak": 3.0, "post-peak": 2.0, "dilation": 0.0})
    assert parts["part"] == "peak"
    smaller_scale = {**scale, "residual@10": 0.1e3}  # the same change is 5 units of a tighter residual
    assert acting_parts({"e": signature_of([0.0, 1.0], [base, strong])}, smaller_scale, observed)["e"]["part"] \
        == "post-peak"
