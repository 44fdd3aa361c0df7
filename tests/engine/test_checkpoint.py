"""Checkpoints (tidem/engine/checkpoint.py): a restored simulation continues exactly."""
import numpy as np
import pytest

from geometry.cloud import random_cloud
from tidem.engine import Material, Scene, Simulation, checkpoint, walls


def scene_with_everything():
    scene = Scene(gravity=(0, 0, -9.81), damping=0.5)
    m = scene.add_material(Material(young=40e6, poisson=0.3, friction_deg=20, moment_law=True, eta_roll=0.1,
                                    normal_cohesion=1e3, shear_cohesion=1e3, is_cohesive=True))
    scene.add_wall(walls.box("box", (0, 0, 0), (0.1, 0.1, 0.1), m))
    cloud = random_cloud((0, 0, 0.02), (0.1, 0.1, 0.05), (0.005, 0.008), 40, seed=5)
    scene.add_spheres(cloud.centers, cloud.radii, m)
    scene.add_clump([[0.05, 0.05, 0.01], [0.06, 0.05, 0.01]], [0.005, 0.005], m)
    return scene


def test_a_restored_simulation_continues_bitwise_like_the_original(tmp_path):
    sim = Simulation(scene_with_everything())
    sim.run(16000)  # the cloud has landed: contacts, shear histories, wall contacts
    sim.set_cohesion_now()
    assert len(sim.contacts()["id1"]) >= 1 and len(sim.wall_contacts_table()["sphere"]) > 10
    checkpoint.save(sim, tmp_path / "state.npz")
    sim.run(500)
    expected = sim.positions(), sim.contacts()["shear_force"], sim.clump_state()["orientation"], sim.time

    restored = Simulation(scene_with_everything())
    checkpoint.load(restored, tmp_path / "state.npz")
    restored.run(500)
    np.testing.assert_array_equal(restored.positions(), expected[0])
    np.testing.assert_array_equal(restored.contacts()["shear_force"], expected[1])
    np.testing.assert_array_equal(restored.clump_state()["orientation"], expected[2])
    assert restored.time == expected[3]
    assert restored.contacts()["bonded"].any() and restored.wall_contacts_table()["bonded"].any()
    np.testing.assert_array_equal(restored.wall_contacts_table()["shear_force"], sim.wall_contacts_table()["shear_force"])


def test_a_checkpoint_of_another_scene_is_refused(tmp_path):
    sim = Simulation(scene_with_everything())
    checkpoint.save(sim, tmp_path / "state.npz")
    other = Scene(gravity=(0, 0, 0))
    other.add_material(Material())
    other.add_sphere((0, 0, 0), 0.01)
    with pytest.raises(ValueError, match="does not match this scene"):
        checkpoint.load(Simulation(other), tmp_path / "state.npz")
