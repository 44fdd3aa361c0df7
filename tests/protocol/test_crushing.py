"""Breakable rock blocks ([rock] crushing_strength_kpa, DirectShearTest.crush_blocks) on a
tiny S-RM sample: blocks stronger than any force on them change nothing, bitwise; blocks as
strong as the normal stress crush (into their member spheres, which then move freely) and
the sample's peak drops."""
import dataclasses

import numpy as np
import pytest

from geometry.sample import build_sample
from tests.geometry.test_sample import TINY_SRM
from tidem.case import parse_case
from tidem.protocol.direct_shear import DirectShearTest

SIGMA_KPA = 50.0


@pytest.fixture(scope="module")
def srm():
    case = parse_case({**TINY_SRM, "test": {**TINY_SRM["test"], "normal_stresses_kpa": [SIGMA_KPA],
                                             "shear_strain_end": 0.03, "log_every_strain": 0.005,
                                             "inertial_number": 2e-3}})
    return case, build_sample(case)


def sheared(srm, strength_kpa, tmp_path):
    case, sample = srm
    case = dataclasses.replace(case, rock=dataclasses.replace(case.rock, crushing_strength_kpa=strength_kpa))
    test = DirectShearTest(case, sample, SIGMA_KPA * 1e3)
    test.consolidate()
    return test, test.shear(tmp_path / f"shear_{strength_kpa:g}.csv")


@pytest.mark.slow  # 47 s here (a tiny S-RM sample sheared twice); python -m pytest -m slow
def test_strong_blocks_never_crush_and_weak_ones_crush_and_lower_the_peak(srm, tmp_path):
    whole, curve = sheared(srm, 0.0, tmp_path)
    strong, strong_curve = sheared(srm, 1e6, tmp_path)
    weak, weak_curve = sheared(srm, SIGMA_KPA, tmp_path)
    assert whole.whole_blocks().all() and strong.whole_blocks().all()
    np.testing.assert_array_equal(strong_curve.to_numpy(), curve.to_numpy())  # no crushing: the same run
    crushed = ~weak.whole_blocks()
    assert 0 < crushed.sum() < len(crushed)
    # a crushed block's spheres are free now, the others still clumps of the block they were
    clump = weak.sim.clump_ids()
    assert not np.isin(np.flatnonzero(crushed), clump).any() and np.isin(np.flatnonzero(~crushed), clump).all()
    assert weak_curve["shear_stress"].max() < 0.8 * curve["shear_stress"].max()
