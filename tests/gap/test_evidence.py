"""The evidence for naming an effect (tidem/gap/evidence.py): the matched test's false-alarm
rate is the one its chi-square value states (Gaussian gaps, a linear signature); an effect
that moves a few features passes its test while the overall gap index misses it; an
alternative with nearly the same signature is not separable, one of another shape is; a
fit at the top of its range is flagged; below the overall threshold only effects that passed
their tests are candidates for confirmation and for the pair."""
import numpy as np
import pytest

from tidem.gap.evidence import (SEPARATION, chi2_critical, consistent_verdict, matched_tests, null_exceedances,
                                separation, statistic)
from tidem.gap.where import gap_index
from tidem.gap.which import Signature, fit_strength

FEATURES = [f"f{k}" for k in range(40)]
UNIT = {k: 1.0 for k in FEATURES}


def linear(direction: np.ndarray, top: float = 1.0, reach: float = 10.0) -> Signature:
    """A signature linear in the strength, 0 at 0, `reach` scatter units along `direction` at `top`."""
    step = reach * direction / np.linalg.norm(direction)
    return Signature([0.0, top], [dict.fromkeys(FEATURES, 0.0), dict(zip(FEATURES, step))])


def test_the_false_alarm_rate_of_the_matched_test_is_what_its_chi_square_value_states():
    """T = max(0, g . u)^2 for Gaussian g and a unit direction u: P(T > c) = P(chi2_1 > c) / 2."""
    rng = np.random.default_rng(0)
    signature = linear(rng.standard_normal(len(FEATURES)))
    critical = chi2_critical(0.05, 1)
    draws = 1500
    over = sum(statistic(signature, dict(zip(FEATURES, rng.standard_normal(len(FEATURES)))), UNIT) > critical
               for _ in range(draws))
    # binomial: 0.05 +- 3 standard deviations of a rate over 1,500 draws (0.017)
    assert abs(over / draws - 0.05) < 3 * np.sqrt(0.05 * 0.95 / draws), over / draws
    assert critical == pytest.approx(2.7055, abs=1e-3)  # chi2_1 at 10 %: the one-sided test at 5 %
    assert chi2_critical(0.05, 5) == pytest.approx(5.4119, abs=1e-3)  # Bonferroni over five effects: 1 % each


def test_an_effect_on_four_features_passes_its_test_though_the_overall_index_misses_it():
    rng = np.random.default_rng(1)
    direction = np.zeros(len(FEATURES))
    direction[:4] = 1.0
    signature = linear(direction, top=2.0, reach=12.0)     # 6 scatter units per feature at the top
    noise = 0.5 * rng.standard_normal(len(FEATURES))
    gap = dict(zip(FEATURES, noise + 3.0 * direction))    # the effect at half its range: 3 units on 4 features
    assert gap_index(gap) < 2.0                            # the overall index: no gap
    nulls = [(dict(zip(FEATURES, rng.standard_normal(len(FEATURES)))), UNIT) for _ in range(5)]
    tests = matched_tests({"effect": signature, "other": linear(1.0 - direction)}, gap, UNIT, nulls)
    t = tests["effect"]
    assert t["passed"] and t["statistic"] > 30.0 and t["critical"] == max(t["chi2_critical"], *t["null_statistics"])
    assert not tests["other"]["passed"] and len(t["null_statistics"]) == 5 and t["seeds"] == 5
    assert fit_strength(signature, gap, UNIT)["strength"] == pytest.approx(1.0, abs=0.15)
    counted = null_exceedances(tests)
    assert counted["of"] == 10 and counted["stated_rate_per_test"] == 0.025
    assert counted["exceeding"] == sum(v > t["chi2_critical"] for x in tests.values() for v in x["null_statistics"])


def test_a_near_twin_of_the_effect_is_not_separable_another_shape_is_and_the_range_top_is_flagged():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(len(FEATURES))
    near = u + 0.05 * np.linalg.norm(u) * rng.standard_normal(len(FEATURES)) / np.sqrt(len(FEATURES))
    other = rng.standard_normal(len(FEATURES))
    signatures = {"lead": linear(u), "near (not registered)": linear(near), "other": linear(other)}
    gap = dict(zip(FEATURES, 12.0 * u / np.linalg.norm(u)))  # beyond the lead's top (10 units)
    fits = {name: {**fit_strength(s, gap, UNIT), "range": [0.0, 1.0]} for name, s in signatures.items()}
    kinds = {"lead": "registered", "near (not registered)": "unregistered", "other": "registered"}
    sep = separation("lead", fits, kinds)
    rows = {r["alternative"]: r for r in sep["alternatives"]}
    assert not rows["near (not registered)"]["separable"] and rows["other"]["separable"]
    assert rows["near (not registered)"]["loss_difference"] < SEPARATION < rows["other"]["loss_difference"]
    assert sep["not_separable_from"] == ["near (not registered)"] and sep["at_edge"]
    assert consistent_verdict("lead", sep["not_separable_from"]) == \
        "consistent with lead, not separable from near (not registered)"
    inside = separation("lead", {**fits, "lead": {**fits["lead"], "strength": 0.5}}, kinds)
    assert not inside["at_edge"]


def test_below_the_overall_threshold_only_effects_that_passed_their_test_are_candidates():
    from tidem.gap.diagnose import candidates_of
    ranking = [{"effect": "a", "predicted_explained_fraction": 0.6, "test_passed": False},
               {"effect": "b", "predicted_explained_fraction": 0.3, "test_passed": True},
               {"effect": "c", "predicted_explained_fraction": 0.0, "test_passed": True}]
    assert [r["effect"] for r in candidates_of(ranking, any_gap=False)] == ["b"]  # so no pair can be made
    assert [r["effect"] for r in candidates_of(ranking, any_gap=True)] == ["a", "b"]


def test_an_effect_seen_by_its_own_test_alone_is_not_told_from_the_packing_scatter():
    from tidem.gap.diagnose import unresolved_alternatives
    separated = {"not_separable_from": ["rolling_resistance"]}
    assert unresolved_alternatives(separated, True, 3.1, 2.9) == ["rolling_resistance"]
    assert unresolved_alternatives({"not_separable_from": []}, False, 1.78, 2.89) == \
        ["the packing scatter (overall gap index 1.78 below 2.89)"]
    assert consistent_verdict("wall_friction", unresolved_alternatives(None, False, 1.2, 2.0)) == \
        "consistent with wall_friction, not separable from the packing scatter (overall gap index 1.20 below 2.00)"
