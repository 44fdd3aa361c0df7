"""The evidence for naming an effect (tidem/gap/evidence.py): the matched test's spread is
the seeds' measured scatter along the signature (correlated features: the analytic variance
of a common factor), its critical value keeps the stated false-alarm rate for a heavy-tailed
scatter where a Gaussian value does not; an effect that moves a few features passes its
test while the overall gap index misses it; an alternative with nearly the same signature
is not separable, one of another shape is, and one that differs from the lead along the
packing's common factor is weighed by the seeds' spread there; a fit at the top of its range is flagged; below
the overall threshold only effects that passed their tests are candidates for confirmation
and for the pair."""
import numpy as np
import pytest
from scipy import stats

from tidem.gap.evidence import (SEPARATION, cantelli_critical, consistent_verdict, matched_critical, matched_tests,
                                null_exceedances, separation, statistic)
from tidem.gap.where import gap_index
from tidem.gap.which import Signature, fit_strength

FEATURES = [f"f{k}" for k in range(40)]
UNIT = {k: 1.0 for k in FEATURES}


def linear(direction: np.ndarray, top: float = 1.0, reach: float = 10.0) -> Signature:
    """A signature linear in the strength, 0 at 0, `reach` scatter units along `direction` at `top`."""
    step = reach * direction / np.linalg.norm(direction)
    return Signature([0.0, top], [dict.fromkeys(FEATURES, 0.0), dict(zip(FEATURES, step))])


def as_features(rows: np.ndarray) -> list[dict]:
    return [dict(zip(FEATURES, r)) for r in rows]


def test_the_spread_along_the_signature_is_the_common_factors_analytic_scatter():
    """z_f = a + e_f (a common factor of variance v, independent unit e): along u = 1 / sqrt(m)
    the scatter is sqrt(1 + m v), not the 1 that independent features would give."""
    rng = np.random.default_rng(3)
    seeds, v = 400, 0.1
    x = np.sqrt(v) * rng.standard_normal((seeds, 1)) + rng.standard_normal((seeds, len(FEATURES)))
    t = statistic(linear(np.ones(len(FEATURES))), dict.fromkeys(FEATURES, 0.0), UNIT, as_features(x))
    expected = np.sqrt((1 + len(FEATURES) * v) * (1 + 1 / seeds))   # 2.24
    # the standard deviation of 400 draws: 1 / sqrt(2 x 400) = 3.5 % relative error; 4 of them
    assert t["spread"] == pytest.approx(expected, rel=0.14), t["spread"]


def test_students_t_keeps_its_rate_orthogonal_to_the_nuisance_that_the_strong_packings_move_along():
    """Five seeds and the observation from a mixture: a fifth of the packings raise every
    feature together by 3.5 units (the strong packings of a small sample, along the
    nuisance change n), the rest scatter by 1 along n, with independent noise of 2 on top
    (twice the scale, so that the floor max(1, S) of the spread seldom acts);
    the signature makes 60 degrees with n. Along the signature's part orthogonal to n the
    common factor drops out and t has Student's law: the critical value keeps its rate.
    Along the whole signature the strong packings pass it far more often; Cantelli's bound,
    which holds for any law, keeps its rate there."""
    rng = np.random.default_rng(0)
    m, seeds, draws = len(FEATURES), 5, 2000
    n = np.ones(m) / np.sqrt(m)
    side = rng.standard_normal(m)
    side -= (side @ n) * n
    signature = linear(0.5 * n + np.sqrt(0.75) * side / np.linalg.norm(side))
    scale = dict.fromkeys(FEATURES, float(np.sqrt(1 + 1 / seeds)))
    nuisance = [dict(zip(FEATURES, n))]
    critical = matched_critical(0.05, 1, seeds)
    orthogonal, whole = [], []
    for _ in range(draws):
        common = np.where(rng.random(seeds + 1) < 0.2, 3.5, 0.0) + rng.standard_normal(seeds + 1)
        x = common[:, None] + 2.0 * rng.standard_normal((seeds + 1, m))
        gap = dict(zip(FEATURES, x[seeds] - x[:seeds].mean(axis=0)))
        orthogonal.append(statistic(signature, gap, scale, as_features(x[:seeds]), against=nuisance)["statistic"])
        whole.append(statistic(signature, gap, scale, as_features(x[:seeds]))["statistic"])
    sd = np.sqrt(0.05 * 0.95 / draws)                  # binomial, 0.0049
    assert 0.05 - 3 * sd < np.mean(np.array(orthogonal) > critical) < 0.05 + 3 * sd
    assert np.mean(np.array(whole) > critical) > 0.05 + 3 * sd
    assert np.mean(np.array(whole) > cantelli_critical(0.05, 1)) < 0.05 + sd
    assert critical == pytest.approx(stats.t.isf(0.05, 4)) == pytest.approx(2.1318, abs=1e-4)
    assert cantelli_critical(0.05, 5) == pytest.approx(np.sqrt(99.0))


def test_along_the_signatures_part_orthogonal_to_a_nuisance_the_packings_common_factor_drops_out():
    """The packings move every feature along a nuisance direction n (variance v of a common
    factor there, unit independent noise elsewhere); the signature d makes the angle theta
    with n. Along d itself the seeds spread by sqrt(1 + m v cos^2 theta); along its part
    orthogonal to n by 1, and a gap that is only a change along n gives p = 0 there, while
    an effect's gap a d keeps a |d| sin theta of it."""
    rng = np.random.default_rng(4)
    m, seeds, v, theta = len(FEATURES), 400, 0.1, np.pi / 3
    n = np.ones(m) / np.sqrt(m)
    side = rng.standard_normal(m)
    side -= (side @ n) * n
    d = np.cos(theta) * n + np.sin(theta) * side / np.linalg.norm(side)
    x = np.sqrt(m * v) * rng.standard_normal((seeds, 1)) * n + rng.standard_normal((seeds, m))
    nuisance = [dict(zip(FEATURES, 0.3 * n))]
    effect = linear(d, reach=1.0)
    plain = statistic(effect, dict(zip(FEATURES, 2.5 * n)), UNIT, as_features(x))
    projected = statistic(effect, dict(zip(FEATURES, 2.5 * n)), UNIT, as_features(x), against=nuisance)
    widen = np.sqrt(1 + 1 / seeds)
    assert plain["spread"] == pytest.approx(np.sqrt(1 + m * v * np.cos(theta) ** 2) * widen, rel=0.14)
    assert projected["spread"] == pytest.approx(widen, rel=0.14)   # 3.5 % a draw, as above
    assert projected["kept"] == pytest.approx(np.sin(theta))
    assert abs(np.array(list(projected["direction"].values())) @ n) < 1e-12
    assert projected["along"] == pytest.approx(0.0, abs=1e-12) and plain["along"] == pytest.approx(2.5 * np.cos(theta))
    gap = dict(zip(FEATURES, 3.0 * d + 2.5 * n))
    assert statistic(effect, gap, UNIT, as_features(x), against=nuisance)["along"] == pytest.approx(3.0 * np.sin(theta))
    along_n = statistic(linear(n), gap, UNIT, as_features(x), against=nuisance)
    assert along_n["statistic"] == 0.0 and along_n["kept"] == 0.0   # an effect that is the nuisance: no test


def test_three_seeds_that_agree_along_the_signature_do_not_shrink_its_spread_below_the_scale():
    direction = np.ones(len(FEATURES))
    seeds = as_features(np.array([[0.01], [0.0], [-0.01]]) * direction)
    t = statistic(linear(direction), dict.fromkeys(FEATURES, 0.5), UNIT, seeds)
    assert t["spread"] < 0.1 and t["statistic"] == pytest.approx(t["along"]) == pytest.approx(0.5 * np.sqrt(40))


def test_an_effect_on_six_features_passes_its_test_though_the_overall_index_misses_it():
    rng = np.random.default_rng(1)
    direction = np.zeros(len(FEATURES))
    direction[:6] = 1.0
    signature = linear(direction, top=2.0, reach=6.0 * np.sqrt(6))   # 6 scatter units per feature at the top
    noise = 0.5 * rng.standard_normal(len(FEATURES))
    gap = dict(zip(FEATURES, noise + 3.6 * direction))    # the effect at 0.6 of its range: 3.6 units on 6 features
    assert gap_index(gap) < 2.0                            # the overall index: no gap
    seeds = as_features(rng.standard_normal((5, len(FEATURES))))
    nulls = [(dict(zip(FEATURES, rng.standard_normal(len(FEATURES)))), UNIT) for _ in range(5)]
    tests = matched_tests({"effect": signature, "other": linear(1.0 - direction)}, gap, UNIT, seeds, nulls)
    t = tests["effect"]
    assert t["passed"] and t["statistic"] > t["critical"] == pytest.approx(stats.t.isf(0.025, 4))  # two effects
    assert not tests["other"]["passed"] and len(t["null_statistics"]) == 5 and t["seeds"] == 5
    assert fit_strength(signature, gap, UNIT)["strength"] == pytest.approx(1.2, abs=0.15)
    counted = null_exceedances(tests)
    assert counted["of"] == 10 and counted["stated_rate_per_test"] == 0.025
    assert t["null_critical"] == pytest.approx(stats.t.isf(0.025, 3))   # each null rests on 4 seeds
    assert t["null_critical"] > t["critical"]
    assert counted["exceeding"] == sum(v > t["null_critical"] for x in tests.values() for v in x["null_statistics"])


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


def test_an_effect_that_explains_a_gap_but_fails_its_own_test_is_not_named_with_confidence():
    """The overall gap is above the scatter and the effect explains it, but the seeds'
    packings move the curves along its signature as far (its matched test does not pass):
    the packing scatter is an alternative it is not told from; a passed test adds none."""
    from tidem.gap.diagnose import unresolved_alternatives
    failed = {"statistic": 4.674, "critical": 9.95, "passed": False}
    assert unresolved_alternatives({"not_separable_from": []}, True, 6.78, 2.82, failed) == \
        ["the packing scatter (its own test 4.67 below 9.95)"]
    assert unresolved_alternatives({"not_separable_from": ["b"]}, True, 6.78, 2.82, {**failed, "passed": True}) == ["b"]


def test_a_separation_along_the_packings_common_factor_is_weighed_by_the_seeds_spread_there():
    """The gap is 8 scatter units along u = 1 / sqrt(m) (every feature up alike, as a strong
    packing makes); the lead reaches it, the alternative only half of it (4 units, its top):
    the two fits are 4 units apart, a loss difference of 16. Seeds whose features share a
    common factor of variance 0.1 spread by sqrt(1 + 40 x 0.1) = 2.24 along u, so the
    difference counts as 16 / 5 = 3.2, below 3.84: not separable. Independent seeds (spread
    about 1, floored at 1) keep it separable."""
    rng = np.random.default_rng(5)
    ones = np.ones(len(FEATURES))
    signatures = {"lead": linear(ones), "short (not registered)": linear(ones, reach=4.0)}
    gap = dict(zip(FEATURES, 8.0 * ones / np.sqrt(len(FEATURES))))
    fits = {name: {**fit_strength(s, gap, UNIT), "range": [0.0, 1.0]} for name, s in signatures.items()}
    kinds = {"lead": "registered", "short (not registered)": "unregistered"}
    seeds, v = 400, 0.1
    common = np.sqrt(v) * rng.standard_normal((seeds, 1)) + rng.standard_normal((seeds, len(FEATURES)))
    independent = rng.standard_normal((seeds, len(FEATURES)))
    row = separation("lead", fits, kinds, as_features(common), UNIT)["alternatives"][0]
    assert row["loss_difference"] == pytest.approx(16.0, rel=0.01)
    assert row["spread"] == pytest.approx(np.sqrt((1 + len(FEATURES) * v) * (1 + 1 / seeds)), rel=0.1)
    assert row["scaled_loss_difference"] == pytest.approx(16.0 / row["spread"] ** 2)
    assert row["scaled_loss_difference"] < SEPARATION and not row["separable"]
    alone = separation("lead", fits, kinds, as_features(independent), UNIT)["alternatives"][0]
    assert alone["spread"] == pytest.approx(1.0, abs=0.1) and alone["separable"]
    # without the seeds the loss difference counts as it is
    assert separation("lead", fits, kinds)["alternatives"][0]["separable"]


def test_an_alternative_whose_own_packings_the_lead_explains_as_well_is_not_separable():
    """A probe's change is 2 units along v, but each packing it re-draws also moves a x u
    along the lead's signature (a ~ N(0, 4^2)), which the base seeds do not. On one draw of
    that probe (a = 5) the lead, which reaches 10 units along u, leaves about 2^2 of loss and
    the probe about 5^2: a scaled loss difference of 15, which the chi-square rule calls
    separable. The probe's six runs, each taken as the observation against the other seeds
    (probe_truth_fits), show the lead beating the true probe by up to 38 (critical 80), so
    the lead is not told from it. An observation that is the lead's own signature stays
    separable."""
    from tidem.gap.evidence import truth_critical
    from tidem.gap.probes import probe_signature, probe_truth_fits
    rng = np.random.default_rng(7)
    u, v = np.linalg.qr(rng.standard_normal((len(FEATURES), 2)))[0].T
    seeds = 6
    base = as_features(rng.standard_normal((seeds, len(FEATURES))))
    a = 4.0 * rng.standard_normal(seeds)
    sides = [as_features(2.0 * v + a[:, None] * u + rng.standard_normal((seeds, len(FEATURES))))]
    lead = linear(u)
    truth = probe_truth_fits(lead, base, sides, sides, UNIT)
    assert len(truth) == seeds
    probe = probe_signature(base, *sides)
    mean = np.mean([[b[k] for k in FEATURES] for b in base], axis=0)
    kinds = {"lead": "registered", "probe (not registered)": "unregistered"}

    def row(observed, truths):
        gap = dict(zip(FEATURES, observed - mean))
        fits = {"lead": {**fit_strength(lead, gap, UNIT), "range": [0.0, 1.0]},
                "probe (not registered)": {**fit_strength(probe, gap, UNIT), "range": [-1.0, 1.0]}}
        return separation("lead", fits, kinds, base, UNIT, truths)["alternatives"][0]

    drawn = 2.0 * v + 5.0 * u + rng.standard_normal(len(FEATURES))
    assert row(drawn, None)["scaled_loss_difference"] > SEPARATION and row(drawn, None)["separable"]
    weighed = row(drawn, {"probe (not registered)": truth})
    assert weighed["when_true_critical"] == pytest.approx(truth_critical(weighed["when_true"]))
    assert max(weighed["when_true"]) > 0.0 and not weighed["separable"]
    own = row(10.0 * u + rng.standard_normal(len(FEATURES)), {"probe (not registered)": truth})
    assert own["scaled_loss_difference"] > own["when_true_critical"] and own["separable"]


def test_the_critical_difference_is_the_mean_plus_cantellis_k_standard_deviations_at_least_the_largest():
    from tidem.gap.evidence import truth_critical
    assert truth_critical([1.0, 2.0, 3.0]) == pytest.approx(2.0 + np.sqrt(19.0))
    assert truth_critical([5.0, 5.0]) == 5.0
    assert truth_critical([4.0]) == -np.inf
