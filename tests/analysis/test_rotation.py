"""Particle rotation (tidem/analysis/rotation.py) from engine snapshots."""
import numpy as np
import pandas as pd
import pytest

from tidem.analysis import snapshot
from tidem.analysis.rotation import middle_section, particle_rotations, rotation_profile, rotation_zone
from tidem.engine import Material, Scene, Simulation

SOIL = Material(young=40e6, poisson=0.05, friction_deg=18.0, density=2350.0)
BOX = {"upper_x": [0.0, 1.0], "lower_x": [0.0, 1.0], "width": 1.0, "floor_z": 0.0, "platen_z": 1.0,
       "shear_plane_z": 0.5}


def test_the_rotation_of_a_rigidly_spinning_sample_is_recovered():
    """Free spheres and a rock block (a 27-sphere cube: isotropic inertia, so a constant
    spin) all spinning at w about y, far apart: every particle turned by w t about y."""
    w = np.array([0.0, 3.0, 0.0])
    scene = Scene(gravity=(0, 0, 0), damping=0.0, timestep=1e-4)
    m = scene.add_material(SOIL)
    for k in range(5):
        scene.add_sphere((0.1 + 0.15 * k, 0.5, 0.3), 0.01, m, angular_velocity=tuple(w))
    cube = np.array([[i, j, k] for i in range(3) for j in range(3) for k in range(3)], float) * 0.02
    scene.add_clump(cube + [0.4, 0.5, 0.7], np.full(27, 0.01), m, angular_velocity=tuple(w))
    sim = Simulation(scene)
    start = snapshot.capture(sim, np.array([27 * 4 / 3 * np.pi * 0.01 ** 3]), BOX)
    sim.run(5000)
    now = snapshot.capture(sim, np.array([27 * 4 / 3 * np.pi * 0.01 ** 3]), BOX)
    turned = particle_rotations(start, now)
    assert len(turned) == 6 and turned["is_block"].sum() == 1
    np.testing.assert_allclose(turned["rot_y"], 3.0 * sim.time, rtol=1e-9)
    np.testing.assert_allclose(turned[["rot_x", "rot_z"]], 0.0, atol=1e-12)
    # a block's members carry its rotation in the snapshot
    np.testing.assert_allclose(now["rotation"][5:, 1], 3.0 * sim.time, rtol=1e-9)


def test_the_rotation_zone_of_a_band_of_turning_particles():
    rng = np.random.default_rng(0)
    n = 20000
    z = rng.uniform(0, 1, n)
    turned = pd.DataFrame({"x": rng.uniform(0, 1, n), "y": rng.uniform(0, 1, n), "z": z, "is_block": False,
                           "diameter": 0.02, "rot_x": 0.0, "rot_z": 0.0,
                           "rot_y": np.where(np.abs(z - 0.5) < 0.1, -0.5, 0.02) * rng.choice([1, -1], n)})
    turned["rot"] = np.abs(turned["rot_y"])
    profile = rotation_profile(turned, 0.0, 1.0, 0.02)
    assert rotation_zone(profile)["width"] == pytest.approx(0.2, abs=0.02)
    # the middle cross-section holds the particles within a radius of y = 0.5
    section = middle_section(turned, 0.5)
    assert np.all(np.abs(section["y"] - 0.5) < 0.01) and len(section) == pytest.approx(0.02 * n, rel=0.15)
