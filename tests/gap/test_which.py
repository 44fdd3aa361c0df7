"""Fitting an effect's strength to a gap (tidem/gap/which.py) on synthetic signatures."""
import numpy as np
import pytest

from tidem.gap.which import explained_fraction, fit_strength, signature_of

BASE = {"peak@10": 20e3, "peak@20": 30e3, "max_dilation@10": 2e-3}
SCALE = {"peak@10": 1e3, "peak@20": 1e3, "max_dilation@10": 1e-4}


def linear_effect(strength):
    """A made-up effect: +10 kPa of peak and +1 mm of dilation per unit strength."""
    return {"peak@10": BASE["peak@10"] + 10e3 * strength, "peak@20": BASE["peak@20"] + 10e3 * strength,
            "max_dilation@10": BASE["max_dilation@10"] + 1e-3 * strength}


def test_a_gap_made_by_the_effect_is_explained_at_its_strength():
    signature = signature_of([0.0, 0.5, 1.0], [BASE, linear_effect(0.5), linear_effect(1.0)])
    gap = {k: linear_effect(0.3)[k] - BASE[k] for k in BASE}
    fit = fit_strength(signature, gap, SCALE)
    assert fit["strength"] == pytest.approx(0.3, abs=1.0 / 400)   # the grid's spacing
    assert fit["explained_fraction"] == pytest.approx(1.0, abs=1e-3)


def test_an_effect_that_acts_half_as_much_on_other_packings_is_fitted_twice_as_strong():
    """The gap the linear effect makes at 0.3 on its signature's packing, fitted with the
    signature scaled to half its size (the effect's mean size over other packings, from
    `gap diagnose --effect-seeds`), comes out at 0.6: the scaled signature there is that gap."""
    signature = signature_of([0.0, 0.5, 1.0], [BASE, linear_effect(0.5), linear_effect(1.0)])
    gap = {k: linear_effect(0.3)[k] - BASE[k] for k in BASE}
    half = signature.scaled(0.5)
    assert half.strengths == signature.strengths
    assert fit_strength(half, gap, SCALE)["strength"] == pytest.approx(0.6, abs=1.0 / 400)


def test_a_nonlinear_signature_is_followed_between_its_probes():
    quadratic = lambda s: {k: BASE[k] + (v - BASE[k]) * s for k, v in linear_effect(s).items()}  # change ~ s^2
    signature = signature_of([0.0, 0.5, 1.0], [BASE, quadratic(0.5), quadratic(1.0)])
    gap = {k: quadratic(0.75)[k] - BASE[k] for k in BASE}
    # piecewise linear through 0.25 and 1 at 0.5 and 1: 0.5625 is reached at s = 0.5 + 0.3125/0.75 * 0.5
    assert fit_strength(signature, gap, SCALE)["strength"] == pytest.approx(0.5 + 0.3125 / 0.75 * 0.5, abs=0.003)


def test_a_gap_of_another_shape_is_not_explained():
    signature = signature_of([0.0, 1.0], [BASE, linear_effect(1.0)])
    # peaks lower at 10 kPa and higher at 20 kPa by the same amount, no dilation change
    gap = {"peak@10": -5e3, "peak@20": 5e3, "max_dilation@10": 0.0}
    fit = fit_strength(signature, gap, SCALE)
    assert fit["explained_fraction"] == pytest.approx(0.0, abs=1e-9) and fit["strength"] == 0.0


def test_explained_fraction_definition():
    g = np.array([3.0, 4.0])
    assert explained_fraction(g, g) == 1.0
    assert explained_fraction(g, np.zeros(2)) == 0.0
    assert explained_fraction(g, 2 * g) == 0.0          # overshooting by the whole gap explains nothing
    assert explained_fraction(g, np.array([3.0, 0.0])) == pytest.approx(1 - 16 / 25)


def test_a_confirmation_run_joins_the_signature_in_strength_order():
    signature = signature_of([0.0, 1.0], [BASE, linear_effect(1.0)])
    # a run at 0.5 found twice the linear change: the signature now bends there
    refined = signature.with_point(0.5, {k: 2 * (linear_effect(0.5)[k] - BASE[k]) for k in BASE})
    assert refined.strengths == [0.0, 0.5, 1.0]
    assert refined.at(0.25, ["peak@10"])[0] == pytest.approx(5e3)      # half of the 10 kPa found at 0.5
    assert signature.at(0.25, ["peak@10"])[0] == pytest.approx(2.5e3)  # the original is unchanged


def test_a_gap_made_by_two_effects_is_explained_by_their_joint_fit():
    from tidem.gap.which import fit_pair
    peak_effect = lambda s: {"peak@10": BASE["peak@10"] + 10e3 * s, "peak@20": BASE["peak@20"] + 10e3 * s,
                             "max_dilation@10": BASE["max_dilation@10"]}
    dilation_effect = lambda s: {**BASE, "max_dilation@10": BASE["max_dilation@10"] + 1e-3 * s}
    first = signature_of([0.0, 1.0], [BASE, peak_effect(1.0)])
    second = signature_of([0.0, 1.0], [BASE, dilation_effect(1.0)])
    # 0.5 of the first and 0.25 of the second (both on the 81-point grid): neither alone explains it
    gap = {k: peak_effect(0.5)[k] + dilation_effect(0.25)[k] - 2 * BASE[k] for k in BASE}
    assert fit_strength(first, gap, SCALE)["explained_fraction"] < 0.9
    assert fit_strength(second, gap, SCALE)["explained_fraction"] < 0.9
    pair = fit_pair(first, second, gap, SCALE)
    assert pair["strengths"] == pytest.approx([0.5, 0.25])
    assert pair["explained_fraction"] == pytest.approx(1.0)
