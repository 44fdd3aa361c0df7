"""The power to see an effect (tidem/gap/power.py) on a synthetic signature with a known answer."""
import numpy as np
import pytest

from tidem.gap.evidence import matched_critical, statistic
from tidem.gap.power import (POWER, across_packings, detectable_strength, pass_chance, power_text,
                              statistic_for_chance)
from tidem.gap.which import Signature

SCALE = {"peak@10": 1e3, "peak@20": 1e3}
LINEAR = Signature([0.0, 1.0], [{"peak@10": 0.0, "peak@20": 0.0}, {"peak@10": 10e3, "peak@20": 10e3}])  # z = 10 s


def test_a_linear_effect_is_seen_from_the_strength_where_its_gap_reaches_the_threshold():
    # +10 kPa per unit strength on both peaks, scatter 1 kPa: z = 10 s, D(s) = 10 s below the Huber cap
    signature = LINEAR
    power = detectable_strength(signature, SCALE, threshold=2.0)
    assert power["detectable_strength"] == pytest.approx(0.2)
    assert power["fraction_of_range"] == pytest.approx(0.2)
    assert power["gap_index_at_top"] == pytest.approx((2 * 4 * 10 - 16) ** 0.5)  # beyond the cap: linear


def test_an_effect_too_weak_for_the_scatter_is_not_within_its_range():
    signature = Signature([0.0, 0.5], [{"peak@10": 0.0, "peak@20": 0.0}, {"peak@10": 1e3, "peak@20": 1e3}])
    power = detectable_strength(signature, SCALE, threshold=2.0)
    assert power["detectable_strength"] is None and power["gap_index_at_top"] == pytest.approx(1.0)


def test_the_effects_own_test_sees_it_from_where_the_gap_along_it_reaches_the_critical_value():
    # z = 10 s on both peaks: along the signature p = 10 s sqrt(2) while s < 0.4 (the clip at 4
    # per feature then holds it at 4 sqrt(2)); over the seeds' spread 2 the statistic is
    # 5 sqrt(2) s, at most 2.83: a critical value of 2.5 is reached at s = 2.5 / (5 sqrt(2)) = 0.354
    signature = LINEAR
    power = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 2.5, "seeds": 5})
    assert power["test_detectable_strength"] == pytest.approx(2.5 / (5 * 2 ** 0.5), abs=1 / 400)
    assert power["test_statistic_at_top"] == pytest.approx(4 * 2 ** 0.5 / 2)
    unseen = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 6.24, "seeds": 5})
    assert unseen["test_detectable_strength"] is None and unseen["test_fraction_of_range"] is None


def _matched_passes(shift: float, shift_spread: float, critical: float, seeds: int, draws: int,
                    rng: np.random.Generator) -> float:
    """The share of `draws` Gaussian observations on which the matched test of
    tidem/gap/evidence.py passes: 100 features that move together (one factor, as a strong
    packing raises every peak, plus a tenth as much of each feature's own), `seeds` seeds, the
    observation shifted along the factor by `shift` plus a normal draw of sd `shift_spread`
    (both in units of the spread along the factor, sqrt(1 + 1/n) in: the statistic's units).
    The features' spread along the factor, 0.4 x 10 = 4, keeps the floor max(1, S) and the
    clip at 4 away."""
    features, spread = 100, 0.4
    keys = [f"f{j}" for j in range(features)]
    scale = dict.fromkeys(keys, 1.0)
    factor_sd = spread * np.sqrt(1 + 1 / seeds) * np.sqrt(features)   # sigma along u
    signature = Signature([0.0, 1.0], [dict.fromkeys(keys, 0.0), dict.fromkeys(keys, 1.0)])
    passed = 0
    for _ in range(draws):
        common = rng.normal(size=(seeds + 1, 1)) * spread
        own = rng.normal(size=(seeds + 1, features)) * spread / 10
        values = common + own   # seeds 0..n-1, then the observation
        runs = [dict(zip(keys, row)) for row in values[:seeds]]
        mean = values[:seeds].mean(axis=0)
        moved = (shift + shift_spread * rng.normal()) * factor_sd / np.sqrt(features)
        gap = dict(zip(keys, values[seeds] + moved - mean))
        passed += statistic(signature, gap, scale, runs)["statistic"] > critical
    return passed / draws


def test_the_chance_its_test_passes_is_the_noncentral_t_law_of_the_statistic():
    """With 5 seeds and an observation shifted by the noncentrality that POWER needs, the
    matched test passes on POWER of 4,000 draws within three binomial standard deviations
    (0.019), and on 1 % (its false-alarm rate, one test) with no shift."""
    rng = np.random.default_rng(7)
    seeds, draws = 5, 4000
    critical = matched_critical(0.01, 1, seeds)
    for chance, shift in ((POWER, statistic_for_chance(POWER, critical, seeds)), (0.01, 0.0)):
        passed = _matched_passes(shift, 0.0, critical, seeds, draws, rng)
        assert passed == pytest.approx(chance, abs=3 * np.sqrt(chance * (1 - chance) / draws))
    assert pass_chance(critical, critical, seeds) == pytest.approx(0.5, abs=0.1)


def test_an_effect_that_varies_from_packing_to_packing_is_seen_less_often_as_the_law_says():
    """The effect's own change drawn anew for each observation, with a spread of twice the
    seeds' (in the statistic's units), at the noncentrality that gives POWER with no spread:
    the test passes on pass_chance(..., effect_spread=2) of 4,000 draws (0.70) within three
    binomial standard deviations (0.022), below POWER; with no spread the law is the plain one."""
    rng = np.random.default_rng(11)
    seeds, draws, spread = 5, 4000, 2.0
    critical = matched_critical(0.01, 1, seeds)
    shift = statistic_for_chance(POWER, critical, seeds)
    chance = pass_chance(shift, critical, seeds, effect_spread=spread)
    assert chance < POWER - 0.08
    assert pass_chance(shift, critical, seeds, effect_spread=0.0) == pytest.approx(POWER)
    passed = _matched_passes(shift, spread, critical, seeds, draws, rng)
    assert passed == pytest.approx(chance, abs=3 * np.sqrt(chance * (1 - chance) / draws))


def test_an_effect_is_seen_with_the_stated_chance_from_where_its_statistic_reaches_that_noncentrality():
    # the statistic of the linear signature above: 5 sqrt(2) s up to s = 0.4, 2.83 at the top;
    # at a critical value of 1.0 with 5 seeds, POWER needs a noncentrality below 2.83
    signature = LINEAR
    power = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 1.0, "seeds": 5})
    needed = statistic_for_chance(POWER, 1.0, 5)
    assert 1.0 < needed < 4 * 2 ** 0.5 / 2
    assert power["test_strength_for_power"] == pytest.approx(needed / (5 * 2 ** 0.5), abs=1 / 400)
    assert power["test_fraction_for_power"] == pytest.approx(power["test_strength_for_power"])
    assert power["test_chance_at_top"] == pytest.approx(pass_chance(4 * 2 ** 0.5 / 2, 1.0, 5))
    assert power["test_chance_at_top"] > POWER and power["power"] == POWER
    hard = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 2.5, "seeds": 5})
    assert hard["test_strength_for_power"] is None and hard["test_chance_at_top"] < POWER
    top = f"the chance at the range's top {100 * hard['test_chance_at_top']:.0f} %"
    assert power_text(hard) == f"not within its range ({top})"
    assert power_text(power).startswith(f"from {power['test_strength_for_power']:.4g} (")


def test_an_effect_measured_on_several_packings_sets_the_expected_statistic_and_its_spread():
    """Three packings whose own tests give 4, 2 and 3 (the signature's packing first): on
    average the effect is 3 / 4 of the signature's, varying by sd 1 over mean 3. On the
    linear signature (statistic 5 sqrt(2) s up to s = 0.4) that ratio moves the test-detectable
    strength at a critical value of 2 from 0.283 to 0.283 / 0.75 = 0.377 and the chance at the
    top to the law's with that spread; the gap index's detectable strength stays 0.2."""
    across = across_packings([4.0, 2.0, 3.0])
    assert across["packings"] == 3 and across["ratio"] == pytest.approx(0.75)
    assert across["variation"] == pytest.approx(1.0 / 3.0)
    assert across_packings([4.0]) == {"packings": 1, "statistics": [4.0], "ratio": 1.0, "variation": 0.0}
    test = {"spread": 2.0, "critical": 2.0, "seeds": 5}
    plain = detectable_strength(LINEAR, SCALE, threshold=2.0, test=test)
    scaled = detectable_strength(LINEAR, SCALE, threshold=2.0, test={**test, "across_packings": across})
    assert plain["test_detectable_strength"] == pytest.approx(2.0 / (5 * 2 ** 0.5), abs=1 / 400)
    assert scaled["test_detectable_strength"] == pytest.approx(2.0 / (0.75 * 5 * 2 ** 0.5), abs=1 / 400)
    assert scaled["detectable_strength"] == plain["detectable_strength"]
    top = 0.75 * 4 * 2 ** 0.5 / 2
    assert scaled["test_statistic_at_top"] == pytest.approx(top)
    assert scaled["test_chance_at_top"] == pytest.approx(pass_chance(top, 2.0, 5, effect_spread=top / 3.0))
    assert scaled["effect_across_packings"] == across and "effect_across_packings" not in plain
    assert "from its change on 3 packings, 0.75 x the signature's on average, varying by 33 %" in power_text(scaled)
    # where the effect varies, the chance stays below that of a noncentrality 1 / v being positive
    assert pass_chance(1e6, 2.5, 5, effect_spread=0.5e6) == pytest.approx(pass_chance(2.0, 0.0, 5), abs=1e-4)


def test_an_effect_is_named_with_confidence_only_where_it_is_told_from_its_alternatives():
    """z = 10 s on both peaks (scatter 1 kPa). An alternative that moves them the opposite
    ways explains none of it (fitted at 0), so it is told from the effect by the effect's own
    Huber loss, 2 huber(10 s) = 160 s - 32 past the cap of 4: a needed difference of 50 is
    reached at s = 82 / 160 = 0.5125 (named at the next strength tried, every 0.025), one of
    200 nowhere in the range (128 at its top). An alternative of the same shape is never told
    from it."""
    zero = {"peak@10": 0.0, "peak@20": 0.0}
    signature = Signature([0.0, 1.0], [zero, {"peak@10": 10e3, "peak@20": 10e3}])
    opposite = Signature([0.0, 1.0], [zero, {"peak@10": 10e3, "peak@20": -10e3}])
    named = detectable_strength(signature, SCALE, threshold=2.0, alternatives={"opposite": (opposite, 50.0)})
    assert 0.5125 <= named["nameable_strength"] < 0.5125 + 0.025 + 1e-12
    assert named["nameable_fraction_of_range"] == pytest.approx(named["nameable_strength"])
    assert named["not_separable_at_top"] == []
    far = detectable_strength(signature, SCALE, threshold=2.0, alternatives={"opposite": (opposite, 200.0)})
    assert far["nameable_strength"] is None
    assert far["not_separable_at_top"] == [{"alternative": "opposite", "scaled_loss_difference": pytest.approx(128.0),
                                            "needed": 200.0}]
    same = detectable_strength(signature, SCALE, threshold=2.0, alternatives={"same": (signature, 3.84)})
    assert same["nameable_strength"] is None and same["not_separable_at_top"][0]["alternative"] == "same"


def test_the_reports_power_table_gives_each_effect_a_full_row_with_its_chance():
    from tidem.gap.report import POWER_COLUMNS, power_rows
    signature = LINEAR
    seen = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 1.0, "seeds": 5})
    plain = detectable_strength(signature, SCALE, threshold=2.0)
    rows = power_rows({"power": {"seen": seen, "plain": plain}, "acts_on": {"seen": {"part": "peak"}}})
    assert all(len(row) == len(POWER_COLUMNS) for row in rows)
    assert rows[0][4] == "peak" and rows[0][5] == power_text(seen) and rows[1][5] == "-"
