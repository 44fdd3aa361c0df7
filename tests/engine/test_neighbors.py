"""Neighbour rows: completeness for polydisperse spheres, capacity errors (tidem/engine/neighbors.py).
The scenes keep their spheres in the given order (Scene.sphere_order), so a row's index is the
sphere's id."""
import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from geometry.cloud import random_cloud
from tidem.engine import CapacityError, Material, Scene, Simulation, walls


def polydisperse_scene(max_neighbors=48):
    scene = Scene(gravity=(0, 0, 0), damping=0.0, max_neighbors=max_neighbors, sphere_order="given")
    m = scene.add_material(Material())
    big = random_cloud((0, 0, 0), (0.2, 0.2, 0.2), (0.015, 0.018), 40, seed=1)
    scene.add_spheres(big.centers, big.radii, m)
    small = random_cloud((0, 0, 0), (0.2, 0.2, 0.2), (0.005, 0.006), 3000, seed=2)
    keep = np.array([np.all(np.linalg.norm(big.centers - c, axis=1) > big.radii + r + 1e-4)
                     for c, r in zip(small.centers, small.radii)])
    scene.add_spheres(small.centers[keep], small.radii[keep], m)
    return scene


def row_partners(sim, i):
    """The partners in sphere i's packed row, in row order."""
    start, count = sim.sphere_start[i], sim.sphere_count[i]
    return sim.sphere_contacts.frictional.partner.to_numpy()[start: start + count]


def test_rows_hold_every_pair_within_the_skin_for_a_three_to_one_radius_ratio():
    sim = Simulation(polydisperse_scene())
    radius = sim.radii()
    assert radius.max() / radius.min() > 2.9
    sim.rebuild_neighbors()
    x = sim.positions()
    tree = cKDTree(x)
    expected = set()
    for i, j in tree.query_pairs(2 * radius.max() + sim.skin):
        if np.linalg.norm(x[i] - x[j]) < radius[i] + radius[j] + sim.skin:
            expected.add((min(i, j), max(i, j)))
    found = {(i, int(j)) for i in range(sim.n) for j in row_partners(sim, i)}
    assert expected and found == expected
    starts, counts = sim.sphere_start.to_numpy(), sim.sphere_count.to_numpy()
    np.testing.assert_array_equal(starts, np.cumsum(counts) - counts)  # packed: no gaps between rows


def test_a_full_contact_table_is_an_error_naming_the_capacity():
    sim = Simulation(polydisperse_scene(max_neighbors=1))
    with pytest.raises(CapacityError, match=r"capacity is \d+ \(1 per sphere on average\); raise Scene.max_neighbors"):
        sim.rebuild_neighbors()


def test_static_shear_force_survives_many_neighbor_rebuilds():
    """A held tangential force is identical after rebuilds that reshuffle the row."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0, sphere_order="given")
    m = scene.add_material(Material(young=40e6, poisson=0.5, friction_deg=30.0))
    scene.add_sphere((0, 0, 0), 0.01, m, blocked="xyzXYZ")
    scene.add_sphere((0.0199, 0, 0), 0.01, m, velocity=(0, 1e-3, 0), blocked="xyzXYZ")
    # a passer-by that enters and leaves sphere 0's row
    scene.add_sphere((-0.04, 0.0, 0.0205), 0.01, m, blocked="xyzXYZ")
    sim = Simulation(scene)
    sim.run(100)
    sim.set_velocity(1, velocity=(0, 0, 0))
    sim.set_velocity(2, velocity=(20.0, 0, 0))
    sim.step()
    held = sim.contacts()["shear_force"][0].copy()
    assert np.linalg.norm(held) > 0
    rows_seen = set()
    for _ in range(60):
        sim.rebuild_neighbors()
        sim.step()
        rows_seen.add(tuple(row_partners(sim, 0)))
    c = sim.contacts()
    k = int(np.flatnonzero((c["id1"] == 0) & (c["id2"] == 1))[0])
    assert len(rows_seen) > 1  # the row really changed
    np.testing.assert_array_equal(c["shear_force"][k], held)


def test_a_full_wall_table_is_an_error_naming_the_capacity():
    """A sphere in a box corner is within reach of three faces; a table of one entry per
    sphere on average (two for the two spheres) cannot hold them."""
    scene = Scene(gravity=(0, 0, 0), max_wall_contacts=1, sphere_order="given")
    m = scene.add_material(Material())
    for name, edge1, edge2 in (("floor", (1, 0, 0), (0, 1, 0)), ("x0", (0, 1, 0), (0, 0, 1)),
                               ("y0", (1, 0, 0), (0, 0, 1))):
        scene.add_wall(walls.rectangle(name, (0, 0, 0), edge1, edge2, m))
    scene.add_sphere((0.3, 0.3, 0.3), 0.01, m)
    scene.add_sphere((0.0105, 0.0105, 0.0105), 0.01, m)
    with pytest.raises(CapacityError, match=r"sphere-wall contact table is full: its rows need 3 entries but the "
                                            r"capacity is 2 \(1 per sphere on average\); raise Scene.max_wall_contacts"):
        Simulation(scene).rebuild_neighbors()
    scene.max_wall_contacts = 2
    sim = Simulation(scene)
    sim.rebuild_neighbors()  # four entries hold them: one sphere's row may exceed the average
    assert sim.wall_count.to_numpy().tolist() == [0, 3] and sim.wall_start.to_numpy().tolist() == [0, 0]


def test_wall_rows_hold_every_face_within_the_skin_of_tilted_and_folded_walls():
    """A rebuild skips a face when the sphere lies beyond reach of the plane of the face's first
    triangle by more than the face's other corners stray from it; its rows must still hold
    exactly the faces whose nearest point lies within the radius plus the skin (brute force:
    trimesh's closest points on every triangle). Walls: a box turned about two axes, and a
    quad folded by 0.2 mm that trimesh takes as one face, with a probe sphere within reach of
    the folded half but beyond reach of the first triangle's plane."""
    skin = 0.003
    scene = Scene(gravity=(0, 0, 0), sphere_order="given", skin=skin, max_wall_contacts=8)
    m = scene.add_material(Material())
    tilted = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    tilted.apply_transform(trimesh.transformations.euler_matrix(0.3, 0.5, 0.0))
    tilted.apply_translation((0.3, 0.1, 0.1))
    corners = np.array([[0, 0, 0], [0.2, 0, 0], [0.2, 0.2, 0], [0, 0.2, 2e-4]])  # (0, 2, 3) rises 1e-3 (y - x)
    folded = trimesh.Trimesh(corners, np.array([[0, 1, 2], [0, 2, 3]]), process=False)
    bodies = [walls.from_trimesh("tilted", tilted, m), walls.from_trimesh("folded", folded, m)]
    assert len(bodies[1].faces()) == 1
    for body in bodies:
        scene.add_wall(body)
    cloud = random_cloud((-0.05, -0.05, -0.05), (0.45, 0.3, 0.3), (0.004, 0.008), 1500, seed=3)
    scene.add_spheres(cloud.centers, cloud.radii, m)
    r = 0.006  # above (0.02, 0.18) the folded half lies at 1.6e-4 m: the probe is 5e-5 m inside reach
    scene.add_sphere((0.02, 0.18, 1.6e-4 + r + skin - 5e-5), r, m)
    sim = Simulation(scene)
    sim.rebuild_neighbors()
    x, radius = sim.positions(), sim.radii()
    expected, f = set(), 0
    for body in bodies:
        for group in body.faces():
            nearest = np.full(len(x), np.inf)
            for t in group:
                triangle = np.repeat(body.vertices[body.triangles[t]][None], len(x), axis=0)
                nearest = np.minimum(nearest, np.linalg.norm(trimesh.triangles.closest_point(triangle, x) - x, axis=1))
            expected |= {(int(i), f) for i in np.flatnonzero(nearest < radius + skin)}
            f += 1
    starts, counts = sim.wall_start.to_numpy(), sim.wall_count.to_numpy()
    partner = sim.wall_contacts.frictional.partner.to_numpy()
    found = {(i, int(partner[e])) for i in range(sim.n) for e in range(starts[i], starts[i] + counts[i])}
    probe = sim.n - 1
    assert (probe, f - 1) in expected and len(expected) > 100
    assert found == expected
