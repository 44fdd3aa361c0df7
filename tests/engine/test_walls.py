"""Sphere-facet contacts and wall bodies (tidem/engine/walls.py and the wall kernels)."""
import math

import numpy as np
import pytest

from geometry.cloud import random_cloud
from tidem.engine import Material, Scene, Simulation, walls

G = 9.81


def incline_scene(angle_deg, friction_deg, blocked="", damping=0.0):
    """A 0.4 m square facet plate tilted by angle about y, a sphere resting on its centre
    (the plate's diagonal runs under it) at the static overlap."""
    scene = Scene(gravity=(0, 0, -G), damping=damping, timestep_safety=0.2)
    mat = Material(young=40e6, poisson=0.3, friction_deg=friction_deg, density=2350.0)
    m = scene.add_material(mat)
    a = math.radians(angle_deg)
    down_slope = np.array([math.cos(a), 0.0, -math.sin(a)])
    normal = np.array([math.sin(a), 0.0, math.cos(a)])
    edge_v = np.array([0.0, 0.4, 0.0])
    scene.add_wall(walls.rectangle("plate", -0.2 * down_slope - 0.5 * edge_v, 0.4 * down_slope, edge_v, m))
    r = 0.01
    mass = 2350.0 * 4 / 3 * math.pi * r ** 3
    overlap = mass * G * math.cos(a) / (40e6 * r)
    scene.add_sphere(normal * (r - overlap), r, m, blocked=blocked)
    return scene, down_slope


def slope_travel(sim, down_slope, steps):
    x0 = sim.positions()[0].copy()
    sim.run(steps)
    return float((sim.positions()[0] - x0) @ down_slope), sim.time


@pytest.mark.parametrize("angle", [5.0, 12.0])
def test_sliding_block_sticks_below_friction_angle(angle):
    scene, down = incline_scene(angle, 15.0, blocked="XYZ", damping=0.3)
    sim = Simulation(scene)
    travel, _ = slope_travel(sim, down, 3000)
    mass = sim.masses()[0]
    # at most a micro-slip in the first elastic overshoot (well under a radius), then at rest
    assert abs(travel) < 1e-4 * 0.01
    later, _ = slope_travel(sim, down, 3000)
    assert abs(later) < 1e-3 * abs(travel)
    c = sim.wall_contacts_table()
    a = math.radians(angle)
    assert np.linalg.norm(c["shear_force"][0]) == pytest.approx(mass * G * math.sin(a), rel=1e-3)
    assert np.linalg.norm(c["shear_force"][0]) < math.tan(math.radians(15.0)) * c["normal_force"][0]


@pytest.mark.parametrize("angle", [25.0, 40.0])
def test_sliding_block_slides_above_friction_angle_with_coulomb_acceleration(angle):
    scene, down = incline_scene(angle, 15.0, blocked="XYZ")
    sim = Simulation(scene)
    sim.run(200)
    v0 = sim.velocities()[0] @ down
    travel, _ = slope_travel(sim, down, 4000)
    t = 4000 * sim.dt
    a = math.radians(angle)
    expected = G * (math.sin(a) - math.cos(a) * math.tan(math.radians(15.0)))
    assert (travel - v0 * t) / (0.5 * t * t) == pytest.approx(expected, rel=1e-2)


def test_a_pair_friction_set_during_a_run_takes_over_from_the_next_step():
    scene, down = incline_scene(25.0, 35.0, blocked="XYZ")
    sim = Simulation(scene)
    travel, _ = slope_travel(sim, down, 2000)
    assert abs(travel) < 1e-4 * 0.01  # 35 deg holds it on a 25 deg slope
    sim.set_pair_friction(0, 0, 15.0)
    v0 = sim.velocities()[0] @ down
    travel, _ = slope_travel(sim, down, 4000)
    t = 4000 * sim.dt
    a = math.radians(25.0)
    expected = G * (math.sin(a) - math.cos(a) * math.tan(math.radians(15.0)))
    assert (travel - v0 * t) / (0.5 * t * t) == pytest.approx(expected, rel=1e-2)
    with pytest.raises(ValueError, match="friction_deg"):
        sim.set_pair_friction(0, 0, 95.0)


def test_free_sphere_rolls_without_slip_at_five_sevenths_g_sin():
    angle = 20.0
    scene, down = incline_scene(angle, 30.0)
    sim = Simulation(scene)
    sim.run(200)
    v0 = sim.velocities()[0] @ down
    travel, _ = slope_travel(sim, down, 4000)
    t = 4000 * sim.dt
    assert (travel - v0 * t) / (0.5 * t * t) == pytest.approx(5 / 7 * G * math.sin(math.radians(angle)), rel=1e-2)
    # rolling: the contact point does not slip, v = w R
    w = sim.angular_velocities()[0]
    assert np.linalg.norm(w) * 0.01 == pytest.approx(sim.velocities()[0] @ down, rel=1e-2)


def test_rolling_resistance_stops_a_rolling_sphere_where_the_moment_limit_predicts():
    """M = eta R Fn decelerates a rolling sphere at a = 5/7 eta g: stop after v0^2 / 2a."""
    eta, r, v0 = 0.3, 0.01, 0.05
    scene = Scene(gravity=(0, 0, -G), damping=0.0, timestep_safety=0.2)
    mat = Material(young=40e6, poisson=0.3, friction_deg=30.0, moment_law=True, eta_roll=eta)
    m = scene.add_material(mat)
    scene.add_wall(walls.rectangle("floor", (-0.1, -0.1, 0), (1.0, 0, 0), (0, 0.2, 0), m))
    mass = 2350.0 * 4 / 3 * math.pi * r ** 3
    kn = 40e6 * r
    scene.add_sphere((0, 0, r - mass * G / kn), r, m, velocity=(v0, 0, 0), angular_velocity=(0, v0 / r, 0))
    sim = Simulation(scene)
    x0 = sim.positions()[0, 0]
    while sim.velocities()[0, 0] > 0:
        sim.step()
    stop = sim.positions()[0, 0] - x0
    assert stop == pytest.approx(v0 ** 2 / (2 * 5 / 7 * eta * G), rel=2e-2)


def test_wall_force_equals_the_reaction_on_the_sphere_and_moving_wall_pushes():
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(Material(young=40e6, poisson=0.3))
    scene.add_wall(walls.rectangle("pusher", (-0.01, -0.1, -0.1), (0, 0.2, 0), (0, 0, 0.2), m,
                                   velocity=(0.05, 0, 0)))
    scene.add_sphere((0.0001, 0, 0), 0.01, m)
    sim = Simulation(scene)
    sim.run(500)
    assert sim.velocities()[0, 0] > 0.05  # launched ahead of the wall
    sim.set_wall_velocity("pusher", (0, 0, 0))
    sim.set_velocity(0, velocity=(0, 0, 0))
    sim.step()
    assert np.allclose(sim.wall_forces()[0], -sim.forces()[0], rtol=1e-12, atol=1e-12)
    assert sim.wall_displacements()[0, 0] == pytest.approx(0.05 * 500 * sim.dt, rel=1e-12)


def test_sliding_across_the_facet_diagonal_keeps_one_contact_and_its_history():
    """A sphere dragged over both triangles of a rectangle: exactly one contact, and
    the shear force stays at its sliding value with no reset where it crosses the diagonal."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(Material(young=40e6, poisson=0.5, friction_deg=20.0))
    scene.add_wall(walls.rectangle("floor", (-0.1, -0.1, 0), (0.2, 0, 0), (0, 0.2, 0), m))
    scene.add_sphere((-0.03, -0.03, 0.01 - 1e-4), 0.01, m, velocity=(0.1, 0.1, 0), blocked="xyzXYZ")
    sim = Simulation(scene)
    shear = []
    for _ in range(int(0.06 / (0.1 * sim.dt)) // 10):
        sim.run(10)
        c = sim.wall_contacts_table()
        assert len(c["sphere"]) == 1
        shear.append(np.linalg.norm(c["shear_force"][0]))
    limit = math.tan(math.radians(20.0)) * 40e6 * 0.01 * 1e-4
    assert np.allclose(shear[len(shear) // 4:], limit, rtol=1e-9)


def test_sphere_on_a_convex_box_edge_counts_one_contact():
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(Material(young=40e6, poisson=0.3))
    scene.add_wall(walls.box("block", (-0.1, -0.1, -0.1), (0.0, 0.1, 0.0), m))
    d = (0.01 - 1e-5) / math.sqrt(2)
    scene.add_sphere((d, 0, d), 0.01, m, blocked="xyzXYZ")
    sim = Simulation(scene)
    sim.step()
    c = sim.wall_contacts_table()
    assert len(c["sphere"]) == 1
    assert c["normal_force"][0] == pytest.approx(40e6 * 0.01 * 1e-5, rel=1e-6)


def settled_box(side_friction_deg):
    scene = Scene(gravity=(0, 0, -G), damping=0.4, timestep_safety=0.5)
    soil = scene.add_material(Material(young=40e6, poisson=0.05, friction_deg=18.0))
    side = scene.add_material(Material(young=6e9, poisson=0.1, friction_deg=side_friction_deg))
    L, H = 0.12, 0.3
    scene.add_wall(walls.rectangle("floor", (0, 0, 0), (L, 0, 0), (0, L, 0), side))
    scene.add_wall(walls.rectangle("x0", (0, 0, 0), (0, L, 0), (0, 0, H), side))
    scene.add_wall(walls.rectangle("x1", (L, 0, 0), (0, L, 0), (0, 0, H), side))
    scene.add_wall(walls.rectangle("y0", (0, 0, 0), (L, 0, 0), (0, 0, H), side))
    scene.add_wall(walls.rectangle("y1", (0, L, 0), (L, 0, 0), (0, 0, H), side))
    cloud = random_cloud((0, 0, 0), (L, L, H / 2), (0.006, 0.009), 150, seed=3)
    scene.add_spheres(cloud.centers, cloud.radii, soil)
    return Simulation(scene)


@pytest.mark.parametrize("side_friction", [0.0, pytest.param(8.0, marks=pytest.mark.slow)])
def test_settled_column_loads_the_walls_with_its_weight(side_friction):
    sim = settled_box(side_friction)
    weight = sim.masses().sum() * G
    def translational_energy():  # a sphere may spin freely about a vertical axis: no twisting law here
        return 0.5 * np.sum(sim.masses() * np.sum(sim.velocities() ** 2, axis=1))

    settled = 1e-6 * weight * 0.0075  # well below weight x a radius
    for _ in range(40):
        sim.run(2500)
        if translational_energy() < settled:
            break
    assert translational_energy() < settled
    # a settled column still rings on its stiff contacts (small speeds, large accelerations):
    # the walls carry the weight on average, over many periods of that ringing
    samples = []
    for _ in range(100):
        sim.run(20)
        samples.append(-sim.wall_forces()[:, 2])
    z_forces = np.mean(samples, axis=0)
    if side_friction == 0.0:
        assert z_forces[0] == pytest.approx(weight, rel=5e-3)
    assert z_forces.sum() == pytest.approx(weight, rel=5e-3)
    assert np.all(sim.positions()[:, 2] > 0) and np.all(sim.positions()[:, :2] > 0)


def test_density_scaling_lengthens_the_step_and_keeps_the_real_weight():
    """Inertia x s: dt grows by sqrt(s), a free fall accelerates at g / s, and a sphere at rest
    on the floor loads it with its real weight."""
    s, r = 100.0, 0.01
    scenes = []
    for scale in (1.0, s):
        scene = Scene(gravity=(0, 0, -G), damping=0.0, density_scale=scale)
        m = scene.add_material(Material(young=40e6, poisson=0.3))
        scene.add_wall(walls.rectangle("floor", (-0.1, -0.1, 0), (0.2, 0, 0), (0, 0.2, 0), m))
        mass = 2350.0 * 4 / 3 * math.pi * r ** 3
        scene.add_sphere((0, 0, r - mass * G / (40e6 * r)), r, m)
        scene.add_sphere((0.05, 0, 0.05), r, m)  # falling freely
        scenes.append(Simulation(scene))
    plain, scaled = scenes
    assert scaled.dt == pytest.approx(plain.dt * math.sqrt(s), rel=1e-12)
    scaled.run(200)
    assert scaled.velocities()[1, 2] == pytest.approx(-G / s * 200 * scaled.dt, rel=1e-9)
    assert -scaled.wall_forces()[0, 2] == pytest.approx(scaled.masses()[0] * G, rel=1e-6)


@pytest.mark.parametrize("factor, yade_force", [(2.0, 53.33333333333301596), (1.0, 40.0)])
def test_facet_stiffness_matches_yade_2023_facets_or_the_spec(factor, yade_force):
    """YADE 2023.02a, Ig2_Facet_Sphere_ScGeom6D + CohFrictMat (E 40 MPa, R 1 cm, overlap 0.1 mm)
    printed normalForce 53.333333333333016 N: its facet side takes 2R. The spec's rule (R on both
    sides, factor 1) gives E R x overlap = 40 N."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0, facet_radius_factor=factor)
    m = scene.add_material(Material(young=40e6, poisson=0.05, friction_deg=0.3 * 180 / math.pi))
    scene.add_wall(walls.from_trimesh("facet", __import__("trimesh").Trimesh(
        [(-1, -1, 0), (1, -1, 0), (0, 1, 0)], [(0, 1, 2)], process=False), m))
    scene.add_sphere((0, 0, 0.0099), 0.01, m, blocked="xyzXYZ")
    sim = Simulation(scene)
    sim.step()
    assert sim.wall_contacts_table()["normal_force"][0] == pytest.approx(yade_force, rel=1e-9)
