"""Samples built from a case (geometry/sample.py): soil alone and S-RM, with the DEM compaction."""
import numpy as np
import pytest

from geometry import sample as samples
from geometry.polyhedra import face_planes
from tidem.case import parse_case

TINY_SRM = {
    "name": "tiny-srm",
    "box": {"length": 0.12, "width": 0.12, "height": 0.12},
    "soil": {"radius_min": 0.007, "radius_max": 0.011, "preparation_stress_kpa": 10.0},
    "rock": {"content": 0.25, "sieve_sizes": [0.04, 0.055], "passing_percent": [0.0, 100.0],
             "radius_min": 0.005, "radius_max": 0.007},
    "test": {"seed": 3},
}


@pytest.fixture(scope="module")
def srm():
    return samples.build_sample(parse_case(TINY_SRM))


def test_srm_sample_reaches_its_rock_content_with_rigid_blocks_inside_their_polyhedra(srm):
    r = srm.report
    assert r["blocks"] == len(srm.blocks) >= 3
    assert abs(r["rock_content"] - 0.25) < 0.01
    assert r["protrusion_max"] <= 1e-12  # as filled
    clumps = srm.packing.clumps
    for k, block in enumerate(srm.blocks):
        members = clumps == k
        assert members.sum() >= 1
        # after compaction the members are still inside their block moved by the clump's rigid motion
        normals, offsets = face_planes(block)
        reach = srm.packing.centers[members] @ normals.T - offsets + srm.packing.radii[members, None]
        assert reach.max() < 1e-9
    assert r["soil_spheres"] + r["rock_spheres"] == len(srm.packing)
    # the void ratio is that of the sample volume and the solids below its top
    assert 0.2 < r["void_ratio"] < 1.2 and r["soil_matrix_void_ratio"] > r["void_ratio"]


@pytest.mark.slow  # the bitwise resume and Dask-vs-pool tests exercise the same determinism by default
def test_sample_build_is_deterministic_from_the_seed(srm):
    again = samples.build_sample(parse_case(TINY_SRM))
    assert np.array_equal(again.packing.centers, srm.packing.centers)
    assert np.array_equal(again.packing.clumps, srm.packing.clumps)


def test_an_unreachable_void_ratio_is_reported_not_hidden():
    case = parse_case({"name": "dense", "box": {"length": 0.1, "width": 0.1, "height": 0.1},
                       "soil": {"radius_min": 0.007, "radius_max": 0.011, "void_ratio": 0.3,
                                "preparation_friction_deg": 0.0, "preparation_stress_kpa": 10.0}})
    s = samples.build_sample(case)
    r = s.report
    # e = 0.3 is denser than a random packing of spheres (solid fraction 0.77 > 0.64)
    assert not r["compaction"]["platen_at_target_height"] and not r["void_ratio_reached"]
    assert r["void_ratio"] > 0.45
    assert r["sample_height"] <= 0.1 + 1e-12 and np.all(s.packing.centers[:, 2] <= 0.1)


@pytest.mark.slow
def test_a_loose_target_is_reached():
    case = parse_case({"name": "loose", "box": {"length": 0.1, "width": 0.1, "height": 0.1},
                       "soil": {"radius_min": 0.007, "radius_max": 0.011, "void_ratio": 0.95,
                                "preparation_friction_deg": 20.0}})
    r = samples.build_sample(case).report
    # the platen stops at the target height, or comes to rest at the preparation stress just above it
    # (0.18 mm above on this machine: the packing's realization decides which comes first)
    assert r["compaction"]["platen_height"] == pytest.approx(r["compaction"]["target_height"], rel=0.01)
    assert r["void_ratio"] == pytest.approx(0.95, abs=0.05)


def test_cached_sample_is_reused_and_written_whole(tmp_path, monkeypatch, srm):
    monkeypatch.setenv("TIDEM_CACHE", str(tmp_path))
    case = parse_case(TINY_SRM)
    monkeypatch.setattr(samples, "build_sample", lambda case, progress=None: srm)
    first, folder, built = samples.cached_sample(case)
    assert built and sorted(p.name for p in folder.iterdir()) == ["blocks.csv", "blocks.npz", "blocks.obj",
                                                                    "sample.json", "sample.txt"]
    second, _, built_again = samples.cached_sample(case)
    assert not built_again
    assert np.allclose(second.packing.centers, srm.packing.centers, rtol=0, atol=1e-15)
    assert np.array_equal(second.packing.clumps, srm.packing.clumps)
    assert np.allclose(second.block_volumes, srm.block_volumes, rtol=1e-12)
    assert all(np.array_equal(a.vertices, b.vertices) for a, b in zip(second.blocks, srm.blocks))
    other = parse_case({**TINY_SRM, "test": {"seed": 4}})
    assert samples.sample_key(other) != samples.sample_key(case)
    # the build does not use the box gap or the wall friction: such runs share the sample
    same = parse_case({**TINY_SRM, "box": {**TINY_SRM["box"], "gap": 0.005}, "wall": {"friction_deg": 30.0}})
    assert samples.sample_key(same) == samples.sample_key(case)
