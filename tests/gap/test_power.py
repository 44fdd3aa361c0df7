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
