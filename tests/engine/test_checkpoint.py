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


@pytest.mark.slow  # the servo and released-clump checkpoint below restores the same scene and more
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


def test_a_checkpoint_keeps_a_servo_and_a_released_clump(tmp_path):
    """The declared state (tidem.engine.fields.STATE_FIELDS) covers what the API changes during
    a run: a servo-controlled wall and a clump released into its spheres continue bitwise."""
    scene = scene_with_everything()
    scene.add_wall(walls.rectangle("lid", (0, 0, 0.06), (0.1, 0, 0), (0, 0.1, 0), 0))
    sim = Simulation(scene)
    sim.run(6000)
    sim.set_wall_servo("lid", (0, 0, 1), 0.5, max_speed=0.5, integral_gain=0.05)
    sim.release_clumps([0])
    sim.run(9000)  # the lid comes down onto the settled spheres
    checkpoint.save(sim, tmp_path / "state.npz")
    sim.run(800)
    restored = Simulation(scene)
    checkpoint.load(restored, tmp_path / "state.npz")
    restored.run(800)
    assert (restored.clump_ids() == -1).all() and restored.kinetic_energy() == sim.kinetic_energy()
    np.testing.assert_array_equal(restored.positions(), sim.positions())
    np.testing.assert_array_equal(restored.wall_forces(), sim.wall_forces())
    np.testing.assert_array_equal(restored.wall_velocities(), sim.wall_velocities())
    assert abs(restored.wall_forces()[1, 2]) > 0.0  # the lid carries load: the servo acted
