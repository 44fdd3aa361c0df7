"""Conservation laws of the contact forces and the leapfrog integrator (tidem/engine/forces.py, tidem/engine/motion.py)."""
import numpy as np

from geometry.cloud import random_cloud
from tidem.engine import Material, Scene, Simulation


def colliding_cloud(seed=7):
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(Material(young=40e6, poisson=0.3, friction_deg=25.0, moment_law=True,
                                    eta_roll=0.1, eta_twist=0.1))
    cloud = random_cloud((0, 0, 0), (0.1, 0.1, 0.1), (0.004, 0.012), 120, seed=seed)
    rng = np.random.default_rng(seed)
    # converging velocities plus noise and spins: many frictional, rolling collisions
    centre = np.array([0.05, 0.05, 0.05])
    vel = -2.0 * (cloud.centers - centre) + rng.normal(0, 0.2, cloud.centers.shape)
    spin = rng.normal(0, 20.0, cloud.centers.shape)
    scene.add_spheres(cloud.centers, cloud.radii, m, velocities=vel, angular_velocities=spin)
    return Simulation(scene)


def momenta(sim):
    m, inertia = sim.masses(), sim.inertias()
    x, v, w = sim.positions(), sim.velocities(), sim.angular_velocities()
    linear = (m[:, None] * v).sum(0)
    angular = (np.cross(x, m[:, None] * v) + inertia[:, None] * w).sum(0)
    scale_p = np.sum(m * np.linalg.norm(v, axis=1))
    scale_l = np.sum(np.linalg.norm(np.cross(x, m[:, None] * v), axis=1) + inertia * np.linalg.norm(w, axis=1))
    return linear, angular, scale_p, scale_l


def test_free_cloud_conserves_linear_and_angular_momentum():
    sim = colliding_cloud()
    p0, l0, sp, sl = momenta(sim)
    pairs_seen = set()
    for _ in range(200):
        sim.run(10)
        c = sim.contacts()
        pairs_seen.update(zip(c["id1"].tolist(), c["id2"].tolist()))
    p1, l1, _, _ = momenta(sim)
    assert len(pairs_seen) >= 40
    assert np.all(np.abs(p1 - p0) < 1e-12 * sp)
    assert np.all(np.abs(l1 - l0) < 1e-12 * sl)
