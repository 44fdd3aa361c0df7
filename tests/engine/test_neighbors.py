"""Neighbour rows: completeness for polydisperse spheres, capacity errors (tidem/engine/simulation.py)."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from geometry.cloud import random_cloud
from tidem.engine import CapacityError, Material, Scene, Simulation


def polydisperse_scene(max_neighbors=48):
    scene = Scene(gravity=(0, 0, 0), damping=0.0, max_neighbors=max_neighbors)
    m = scene.add_material(Material())
    big = random_cloud((0, 0, 0), (0.2, 0.2, 0.2), (0.015, 0.018), 40, seed=1)
    scene.add_spheres(big.centers, big.radii, m)
    small = random_cloud((0, 0, 0), (0.2, 0.2, 0.2), (0.005, 0.006), 3000, seed=2)
    keep = np.array([np.all(np.linalg.norm(big.centers - c, axis=1) > big.radii + r + 1e-4)
                     for c, r in zip(small.centers, small.radii)])
    scene.add_spheres(small.centers[keep], small.radii[keep], m)
    return scene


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
    counts = sim.sphere_count.to_numpy()
    partners = sim.sphere_contacts.partner.to_numpy()
    found = {(i, int(partners[i, s])) for i in range(sim.n) for s in range(counts[i])}
    assert expected and found == expected


def test_a_full_contact_table_is_an_error_naming_the_capacity():
    sim = Simulation(polydisperse_scene(max_neighbors=2))
    with pytest.raises(CapacityError, match=r"capacity is 2 per sphere; raise Scene.max_neighbors"):
        sim.rebuild_neighbors()


def test_static_shear_force_survives_many_neighbor_rebuilds():
    """A held tangential force is identical after rebuilds that reshuffle the row."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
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
        rows_seen.add(tuple(sim.sphere_contacts.partner.to_numpy()[0, : sim.sphere_count[0]]))
    c = sim.contacts()
    k = int(np.flatnonzero((c["id1"] == 0) & (c["id2"] == 1))[0])
    assert len(rows_seen) > 1  # the row really changed
    np.testing.assert_array_equal(c["shear_force"][k], held)
