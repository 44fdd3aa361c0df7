"""Sample preparation by radius growth (geometry/growth.py, `[soil] preparation = "growth"`):
the spheres reach exactly their full radii, inside the box, without overlapping more than
the preparation stress allows, and at rest; a target denser than the growth can reach jams
and is built again looser, as the report says; rock cases are refused."""
import numpy as np
import pytest

from geometry.cloud import random_cloud
from geometry.growth import grow
from geometry.sample import build_sample
from tidem.case import CaseError
from tidem.case_scene import preparation_materials
from tidem.packing import Packing
from tidem.sweep.spec import RunSpec

from tests.geometry.test_sample import TINY_SRM
from tests.sweep.test_executor import TINY

L = 0.1


def test_grown_spheres_reach_full_size_inside_the_box_without_overlap():
    case = RunSpec(TINY).case()
    scale = 0.75
    cloud = random_cloud((0, 0, 0), (L, L, L), (scale * 0.007, scale * 0.011), seed=4, solid_volume=0.22 * L ** 3)
    full = Packing(cloud.centers, cloud.radii / scale, None)
    soil, _, wall = preparation_materials(case)
    grown = grow(full, L, L, L, soil, wall, start_scale=scale, stress=2e3, growth_steps=4000)
    r = grown.report
    assert r["full_size"] and r["scale_reached"] == 1.0 and r["unbalanced_force"] < 0.02
    packing = grown.packing
    assert np.array_equal(packing.radii, full.radii)  # the drawn grading, exactly
    c, radius = packing.centers, packing.radii
    # inside the closed box: a wall contact overlaps by what the weight above it presses in
    assert np.all(c - radius[:, None] > -0.01 * radius[:, None]) and np.all(c + radius[:, None] < L + 0.01 * radius[:, None])
    gap = np.linalg.norm(c[:, None] - c[None], axis=2) - (radius[:, None] + radius[None])
    np.fill_diagonal(gap, np.inf)
    # Hertz-like overlap under about 1 kPa of weight on 40 MPa grains: far below 1 % of a radius
    assert gap.min() > -0.01 * radius.min()
    assert 4.0 < r["coordination_number"] < 8.0  # at rest, in a packing, not a gas


@pytest.mark.slow  # a tiny build in two or more passes, 19 s here; python -m pytest -m slow
def test_a_target_denser_than_growth_reaches_is_built_again_looser():
    case = RunSpec(TINY, {"soil.preparation": "growth", "soil.void_ratio": 0.4}).case()
    sample = build_sample(case)
    r = sample.report
    assert r["compaction"]["method"] == "growth" and r["compaction"]["full_size"]
    assert r["compaction"]["passes"] >= 2
    assert r["void_ratio"] > 0.42 and not r["void_ratio_reached"]
    assert np.all(sample.packing.radii >= 0.007) and np.all(sample.packing.radii <= 0.011)


def test_growth_is_refused_for_a_sample_with_rock():
    with pytest.raises(CaseError, match=r'preparation = "growth" is for soil samples'):
        RunSpec(TINY_SRM, {"soil.preparation": "growth"}).case()
    with pytest.raises(CaseError, match=r"preparation"):
        RunSpec(TINY, {"soil.preparation": "pluviation"}).case()
