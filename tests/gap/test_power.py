"""The power to see an effect (tidem/gap/power.py) on a synthetic signature with a known answer."""
import pytest

from tidem.gap.power import detectable_strength
from tidem.gap.which import Signature

SCALE = {"peak@10": 1e3, "peak@20": 1e3}


def test_a_linear_effect_is_seen_from_the_strength_where_its_gap_reaches_the_threshold():
    # +10 kPa per unit strength on both peaks, scatter 1 kPa: z = 10 s, D(s) = 10 s below the Huber cap
    signature = Signature([0.0, 1.0], [{"peak@10": 0.0, "peak@20": 0.0}, {"peak@10": 10e3, "peak@20": 10e3}])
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
    signature = Signature([0.0, 1.0], [{"peak@10": 0.0, "peak@20": 0.0}, {"peak@10": 10e3, "peak@20": 10e3}])
    power = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 2.5})
    assert power["test_detectable_strength"] == pytest.approx(2.5 / (5 * 2 ** 0.5), abs=1 / 400)
    assert power["test_statistic_at_top"] == pytest.approx(4 * 2 ** 0.5 / 2)
    unseen = detectable_strength(signature, SCALE, threshold=2.0, test={"spread": 2.0, "critical": 6.24})
    assert unseen["test_detectable_strength"] is None and unseen["test_fraction_of_range"] is None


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
