"""Rock blocks: polyhedra, gradation, placement, sphere filling (geometry/)."""
import math

import numpy as np
import pytest
import trimesh
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from geometry.cloud import random_cloud
from geometry.filling import fill_polyhedron, protrusion
from geometry.gradation import Gradation, draw_blocks
from geometry.placement import place_blocks, separated, _axes
from geometry.polyhedra import BlockShape, equivalent_diameter, face_planes, random_polyhedron, sieve_size


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_polyhedron_is_a_valid_convex_hull_of_the_requested_size(seed):
    rng = np.random.default_rng(seed)
    shape = BlockShape(vertices_min=8, vertices_max=14, elongation=0.6, flatness=0.5, angularity=0.3)
    block = random_polyhedron(rng, 0.07, shape)
    assert block.is_watertight and block.is_convex and block.is_winding_consistent
    assert 4 <= len(block.vertices) <= 14
    assert block.volume == pytest.approx(math.pi * 0.07 ** 3 / 6, rel=1e-9)
    assert np.allclose(block.center_mass, 0.0, atol=1e-12)
    sieve = random_polyhedron(rng, 0.05, shape, measure="sieve")
    assert sieve_size(sieve) == pytest.approx(0.05, rel=1e-6)
    # the elongation and flatness show in the principal extents
    _, extents = trimesh.bounds.oriented_bounds(block)
    a, b, c = np.sort(extents)[::-1]
    assert c / a < 0.75


def test_random_polyhedron_is_reproducible_from_the_seed():
    a = random_polyhedron(np.random.default_rng(7), 0.05)
    b = random_polyhedron(np.random.default_rng(7), 0.05)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)


def test_face_planes_contain_the_block_and_touch_it():
    block = random_polyhedron(np.random.default_rng(4), 0.05)
    normals, offsets = face_planes(block)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    signed = block.vertices @ normals.T - offsets
    assert signed.max() < 1e-12
    assert np.all(np.sum(np.abs(signed) < 1e-12, axis=0) >= 3)  # each plane carries a face
    # the planes bound exactly the hull: the volume of their half-space intersection
    corners = HalfspaceIntersection(np.hstack([normals, -offsets[:, None]]), np.zeros(3)).intersections
    assert ConvexHull(corners).volume == pytest.approx(block.volume, rel=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_drawn_blocks_match_the_rock_volume_and_the_grading(seed):
    grading = Gradation((0.05, 0.07, 0.09, 0.11), (0.0, 30.0, 70.0, 100.0))
    rng = np.random.default_rng(seed)
    box_volume = 0.25 ** 3
    blocks = draw_blocks(grading, 0.3 * box_volume, lambda s: random_polyhedron(rng, s), rng)
    volumes = np.array([b.volume for b in blocks])
    # content within 1 % absolute of the box volume (the finest block is 0.4 % of it)
    assert abs(volumes.sum() / box_volume - 0.3) < 0.01
    achieved = grading.passing_of([equivalent_diameter(b) for b in blocks], volumes)
    assert achieved[0] == 0 and achieved[-1] == 100
    # with ~20 blocks a class is off by at most about one coarse block (~10 % of the volume)
    assert np.max(np.abs(achieved - np.array(grading.passing))) < 12.0


def test_many_small_blocks_follow_the_grading_closely():
    grading = Gradation.named("fuller", 0.02, 0.05)
    rng = np.random.default_rng(5)
    blocks = draw_blocks(grading, 0.02, lambda s: random_polyhedron(rng, s, BlockShape(6, 8)), rng)
    volumes = np.array([b.volume for b in blocks])
    assert len(blocks) > 300
    assert volumes.sum() == pytest.approx(0.02, rel=0.01)
    achieved = grading.passing_of([equivalent_diameter(b) for b in blocks], volumes)
    assert np.max(np.abs(achieved - np.array(grading.passing))) < 3.0


def test_bad_gradations_are_rejected_with_the_reason():
    with pytest.raises(ValueError, match="increasing"):
        Gradation((0.05, 0.04), (0.0, 100.0))
    with pytest.raises(ValueError, match="rise from 0 to 100"):
        Gradation((0.04, 0.05), (0.0, 90.0))


def _cube(center, side=1.0):
    mesh = trimesh.creation.box(extents=(side, side, side))
    mesh.apply_translation(center)
    return mesh


def test_separating_axis_test_knows_the_gap_between_two_cubes():
    a, b = _cube((0, 0, 0)), _cube((1.5, 0, 0))  # faces 0.5 apart
    assert separated(a.vertices, b.vertices, _axes(a), _axes(b), 0.49)
    assert not separated(a.vertices, b.vertices, _axes(a), _axes(b), 0.51)
    c = _cube((0.9, 0.9, 0.9))  # overlaps a at a corner
    assert not separated(a.vertices, c.vertices, _axes(a), _axes(c), 0.0)
    # edge against edge: a vertical edge of one (turned about z) and a horizontal edge of
    # the other (turned about y) 0.1 apart; only the cross product of the edges shows it
    d = _cube((0, 0, 0))
    d.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 4, (0, 0, 1)))
    e = _cube((0, 0, 0))
    e.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 4, (0, 1, 0)))
    e.apply_translation((math.sqrt(2) + 0.1, 0, 0))
    assert separated(d.vertices, e.vertices, _axes(d), _axes(e), 0.099)
    assert not separated(d.vertices, e.vertices, _axes(d), _axes(e), 0.101)


def _overlap(a: trimesh.Trimesh, b: trimesh.Trimesh) -> bool:
    """Is there a point inside both convex meshes? (an exact LP, independent of the SAT)."""
    na, da = face_planes(a)
    nb, db = face_planes(b)
    res = linprog(np.zeros(3), A_ub=np.vstack([na, nb]), b_ub=np.concatenate([da, db]) - 1e-9,
                  bounds=[(None, None)] * 3, method="highs")
    return res.status == 0


def test_placed_blocks_do_not_overlap_and_keep_clear_of_the_walls():
    rng = np.random.default_rng(2)
    blocks = [random_polyhedron(rng, s) for s in rng.uniform(0.04, 0.08, 25)]
    placed = place_blocks(blocks, (0, 0, 0), (0.3, 0.3, 0.4), 0.003, rng)
    for k, b in enumerate(placed):
        assert b.bounds.min() >= 0.003 - 1e-12 and np.all(b.bounds[1] <= np.array([0.3, 0.3, 0.4]) - 0.003 + 1e-12)
        assert b.volume == pytest.approx(blocks[k].volume)
        for other in placed[k + 1:]:
            assert not _overlap(b, other)


@pytest.mark.parametrize("seed", [1, 2])
def test_filled_block_spheres_do_not_overlap_or_protrude(seed):
    rng = np.random.default_rng(seed)
    block = random_polyhedron(rng, 0.07)
    centers, radii = fill_polyhedron(block, 0.006, 0.0095, rng)
    assert len(radii) > 10
    assert radii.min() >= 0.006 and radii.max() <= 0.0095
    gap = np.linalg.norm(centers[:, None] - centers[None], axis=2) - radii[:, None] - radii[None]
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > -1e-12
    assert protrusion(block, centers, radii) <= 1e-12
    fill = np.sum(4 / 3 * math.pi * radii ** 3) / block.volume
    assert 0.3 < fill < 0.74  # a real packing: not sparse, not beyond the densest


def test_cloud_spheres_stay_out_of_the_blocks():
    block = random_polyhedron(np.random.default_rng(3), 0.08)
    block.apply_translation((0.1, 0.1, 0.1))
    cloud = random_cloud((0, 0, 0), (0.2, 0.2, 0.2), (0.005, 0.008), 800, seed=1, obstacles=[block])
    normals, offsets = face_planes(block)
    outside = np.max(cloud.centers @ normals.T - offsets, axis=1)
    assert len(cloud) == 800 and np.all(outside >= cloud.radii - 1e-12)
