"""Sample preparation by radius growth (geometry/growth.py, `[soil] preparation = "growth"`):
the spheres reach exactly their full radii, inside the box, without overlapping more than
the preparation stress allows, and at rest; a target denser than the growth can reach jams
and is built again looser, as the report says; in an S-RM sample the soil grows around rigid
blocks that keep their member spheres inside them."""
import numpy as np
import pytest

from geometry.cloud import random_cloud
from geometry.growth import grow
from geometry.placement import PlacementError
from geometry.polyhedra import face_planes
from geometry.sample import LID_RISE_MAX, build_sample, void_ratio_missed
from tidem.case import CaseError
from tidem.case_scene import preparation_materials
from tidem.io.packing import Packing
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
    assert r["jammed_at_scale"] is None and r["unbalanced_force"] < 0.02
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


@pytest.mark.slow  # two tiny builds, 20 s here; python -m pytest -m slow
def test_a_target_denser_than_the_spheres_pack_to_jams_and_the_lid_rises_to_the_densest_packing():
    case = RunSpec(TINY, {"soil.preparation": "growth", "soil.void_ratio": 0.4,
                          "soil.preparation_friction_deg": 0.0}).case()
    sample = build_sample(case)
    r = sample.report
    c = r["compaction"]
    assert c["method"] == "growth" and c["jammed_at_scale"] is not None
    # the lid rose and holds the preparation stress (2 kPa), at rest; the sample is as tall as the lid
    assert c["lid_height"] > 0.1 and c["lid_stress"] == pytest.approx(2e3, rel=0.05) and c["unbalanced_force"] < 0.02
    assert r["sample_height"] == pytest.approx(c["lid_height"], abs=1e-3 * 0.1)
    assert r["void_ratio"] > 0.42 and not r["void_ratio_reached"]
    assert "the growth jammed" in void_ratio_missed(r)
    assert np.all(sample.packing.radii >= 0.007) and np.all(sample.packing.radii <= 0.011)
    # it is the densest: a target 0.02 looser than it is reached, within 0.01
    looser = build_sample(RunSpec(TINY, {"soil.preparation": "growth", "soil.void_ratio": r["void_ratio"] + 0.02,
                                         "soil.preparation_friction_deg": 0.0}).case()).report
    assert looser["void_ratio_reached"] and looser["compaction"]["lid_height"] < 0.1 * (1 + LID_RISE_MAX)


# blocks placed in the box itself need room: a box 3-7 block sizes wide and a wide grading
GROWN_SRM = {**TINY_SRM, "box": {"length": 0.15, "width": 0.15, "height": 0.12},
             "soil": {"radius_min": 0.005, "radius_max": 0.008, "preparation_stress_kpa": 10.0,
                      "preparation": "growth", "void_ratio": 0.9},
             "rock": {**TINY_SRM["rock"], "content": 0.2, "sieve_sizes": [0.02, 0.045], "size_measure": "equivalent",
                      "radius_min": 0.003, "radius_max": 0.005}}


@pytest.mark.slow  # 1,787 spheres (928 soil) and 31 blocks grown, 28 s here; python -m pytest -m slow
def test_srm_soil_grows_around_rigid_blocks_that_keep_their_spheres_inside():
    sample = build_sample(RunSpec(GROWN_SRM).case())
    r, packing = sample.report, sample.packing
    assert r["compaction"]["method"] == "growth" and r["compaction"]["jammed_at_scale"] is None
    assert r["compaction"]["unbalanced_force"] < 0.02
    # the blocks were placed in the box and none was trimmed: the rock content is the drawn one
    assert r["blocks"] == len(sample.blocks) >= 10 and abs(r["rock_content"] - 0.2) < 0.01
    # the soil drawn fills the space the blocks leave at the target void ratio; it settles a
    # little below the lid, denser (0.868 for 0.9 here)
    free = packing.clumps < 0
    space = 0.15 * 0.15 * 0.12 - sum(b.volume for b in sample.blocks)
    assert np.sum(4 / 3 * np.pi * packing.radii[free] ** 3) == pytest.approx(space / 1.9, rel=0.01)
    assert 0.8 < r["soil_matrix_void_ratio"] <= 0.92 and 0.95 * 0.12 < r["sample_height"] <= 0.12 + 1e-12
    assert np.all(packing.radii[free] >= 0.005) and np.all(packing.radii[free] <= 0.008)
    assert np.all(packing.radii[~free] >= 0.003) and np.all(packing.radii[~free] <= 0.005)  # blocks do not grow
    for k, block in enumerate(sample.blocks):
        # each block moved as its clump did: its member spheres still lie inside it
        normals, offsets = face_planes(block)
        members = packing.clumps == k
        reach = packing.centers[members] @ normals.T - offsets + packing.radii[members, None]
        assert reach.max() < 1e-9
    c, radius = packing.centers, packing.radii
    gap = np.linalg.norm(c[:, None] - c[None], axis=2) - (radius[:, None] + radius[None])
    same_body = (packing.clumps[:, None] == packing.clumps[None]) & ~free[:, None]
    gap[same_body] = np.inf
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > -0.01 * radius.min()  # at rest under its weight: overlaps far below 1 % of a radius


def test_blocks_too_large_for_growth_in_the_box_get_a_clear_error():
    with pytest.raises(PlacementError, match=r'"growth" places the blocks in the box itself.*"deposition"'):
        build_sample(RunSpec(TINY_SRM, {"soil.preparation": "growth"}).case())
    with pytest.raises(CaseError, match=r"preparation"):
        RunSpec(TINY, {"soil.preparation": "pluviation"}).case()
