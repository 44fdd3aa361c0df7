"""Rigid clumps (tidem/engine/clumps.py and the clump kernels of tidem/engine/motion.py)."""
import math

import numpy as np
import pytest

from tidem.engine import Material, Scene, Simulation, walls
from tidem.engine.clumps import clump_properties
from tidem.io.packing import Packing, read_packing, write_packing

G = 9.81
ROCK = Material(young=600e6, poisson=0.1, friction_deg=20.0, density=2650.0)


def test_two_sphere_clump_inertia_matches_the_parallel_axis_formula():
    r, rho = 0.01, 2650.0
    props = clump_properties([[0, 0, 0], [2 * r, 0, 0]], [r, r], rho)
    m = rho * 4 / 3 * math.pi * r ** 3
    assert props.mass == pytest.approx(2 * m, rel=1e-12)
    axial, perpendicular = 2 * 0.4 * m * r * r, 2 * (0.4 * m * r * r + m * r * r)
    np.testing.assert_allclose(np.sort(props.principal_inertia), [axial, perpendicular, perpendicular], rtol=1e-12)
    np.testing.assert_allclose(props.center, [r, 0, 0], atol=1e-15)


def test_cubic_clump_inertia_and_the_voxel_integration():
    """27 touching spheres on a cubic lattice: isotropic tensor 27 (2/5 m r^2) + m sum(d^2 - d_k^2);
    the voxel integration of the same (non-overlapping) union agrees within 1 %."""
    r, rho = 0.01, 2650.0
    grid = np.array([[i, j, k] for i in range(3) for j in range(3) for k in range(3)], float) * 2 * r
    m = rho * 4 / 3 * math.pi * r ** 3
    d = grid - grid.mean(0)
    expected = 27 * 0.4 * m * r * r + m * np.sum(d[:, 1] ** 2 + d[:, 2] ** 2)
    props = clump_properties(grid, np.full(27, r), rho)
    np.testing.assert_allclose(props.principal_inertia, expected, rtol=1e-12)
    voxel = clump_properties(grid, np.full(27, r), rho, overlapping=True, cells_per_radius=16)
    assert voxel.mass == pytest.approx(27 * m, rel=1e-2)
    np.testing.assert_allclose(voxel.principal_inertia, expected, rtol=1e-2)


def test_overlapping_members_count_shared_volume_once():
    r, d, rho = 0.01, 0.01, 2650.0
    lens = math.pi * (4 * r + d) * (2 * r - d) ** 2 / 12
    props = clump_properties([[0, 0, 0], [d, 0, 0]], [r, r], rho, overlapping=True, cells_per_radius=16)
    assert props.mass == pytest.approx(rho * (2 * 4 / 3 * math.pi * r ** 3 - lens), rel=1e-2)


def test_block_density_sets_the_mass_from_the_given_volume():
    scene = Scene(gravity=(0, 0, 0))
    m = scene.add_material(ROCK)
    scene.add_clump([[0, 0, 0], [0.02, 0, 0]], [0.01, 0.01], m, volume=1e-5)
    sim = Simulation(scene)
    assert sim.clump_state()["mass"][0] == pytest.approx(2650.0 * 1e-5, rel=1e-12)


def asymmetric_clump(scene, material, center=(0, 0, 0), **kw):
    c = np.asarray(center, float)
    members = c + np.array([[0, 0, 0], [0.021, 0, 0], [0, 0.016, 0], [0, 0, 0.012], [0.042, 0.0, 0.0]])
    return scene.add_clump(members, [0.01, 0.01, 0.008, 0.006, 0.01], material, **kw)


def rotational_energy(sim):
    c = sim.clump_state()
    return 0.5 * float(np.sum(c["angular_momentum"] * c["angular_velocity"]))


def test_torque_free_rotation_conserves_angular_momentum_and_energy():
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(ROCK)
    asymmetric_clump(scene, m, angular_velocity=(3.0, -7.0, 11.0))
    sim = Simulation(scene)
    l0, e0 = sim.clump_state()["angular_momentum"][0].copy(), rotational_energy(sim)
    sim.run(20000)
    np.testing.assert_array_equal(sim.clump_state()["angular_momentum"][0], l0)
    assert rotational_energy(sim) == pytest.approx(e0, rel=1e-4)


def test_spin_about_the_intermediate_axis_flips_while_momentum_and_energy_hold():
    """Tennis-racket theorem: a spin about the intermediate principal axis is unstable;
    the body axis reverses, the angular momentum stays exactly, the energy to 1e-4."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0, timestep=2e-5)  # no contacts: dt from the spin rate
    m = scene.add_material(ROCK)
    props = clump_properties(np.array([[0, 0, 0], [0.021, 0, 0], [0, 0.016, 0], [0, 0, 0.012], [0.042, 0.0, 0.0]]),
                             [0.01, 0.01, 0.008, 0.006, 0.01], 2650.0)
    from scipy.spatial.transform import Rotation
    axes = Rotation.from_quat(np.roll(props.orientation, -1)).as_matrix()
    middle = axes[:, 1]
    spin = 100.0 * middle + 0.1 * axes[:, 0]
    asymmetric_clump(scene, m, angular_velocity=spin)
    sim = Simulation(scene)
    l0, e0 = sim.clump_state()["angular_momentum"][0].copy(), rotational_energy(sim)
    alignment = []
    for _ in range(300):
        sim.run(100)
        q = sim.clump_state()["orientation"][0]
        body_middle = Rotation.from_quat(np.roll(q, -1)).as_matrix()[:, 1]
        alignment.append(body_middle @ middle)
    assert max(alignment) > 0.99 and min(alignment) < -0.95  # it flipped over
    np.testing.assert_array_equal(sim.clump_state()["angular_momentum"][0], l0)
    assert rotational_energy(sim) == pytest.approx(e0, rel=1e-4)


def clump_on_floor(damping=0.3, height=0.03):
    scene = Scene(gravity=(0, 0, -G), damping=damping)
    m = scene.add_material(Material(young=40e6, poisson=0.1, friction_deg=20.0, density=2650.0))
    scene.add_wall(walls.rectangle("floor", (-0.2, -0.2, 0), (0.4, 0, 0), (0, 0.4, 0), m))
    asymmetric_clump(scene, m, center=(0, 0, height))
    return Simulation(scene)


def test_dropped_clump_comes_to_rest_without_drift_and_loads_the_floor_with_its_weight():
    sim = clump_on_floor()
    weight = sim.clump_state()["mass"][0] * G
    sim.run(30000)
    before = sim.clump_state()["position"][0].copy()
    sim.run(10000)
    c = sim.clump_state()
    assert np.linalg.norm(c["velocity"][0]) < 1e-6
    assert np.linalg.norm(c["position"][0] - before) < 1e-7
    assert -sim.wall_forces()[0, 2] == pytest.approx(weight, rel=5e-3)
    # members are all above the floor and moved rigidly
    assert np.all(sim.positions()[:, 2] > 0)


def test_members_keep_their_distances():
    sim = clump_on_floor(damping=0.0, height=0.05)
    x0 = sim.positions()
    sim.run(5000)
    x1 = sim.positions()
    d0 = np.linalg.norm(x0[:, None] - x0[None], axis=2)
    d1 = np.linalg.norm(x1[:, None] - x1[None], axis=2)
    np.testing.assert_allclose(d1, d0, atol=1e-12)


def head_on(as_clump):
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(ROCK)
    scene.add_sphere((0, 0, 0), 0.01, m, velocity=(0.1, 0, 0))
    if as_clump:
        scene.add_clump([[0.0201, 0.002, 0]], [0.01], m, velocity=(-0.1, 0, 0))
    else:
        scene.add_sphere((0.0201, 0.002, 0), 0.01, m, velocity=(-0.1, 0, 0))
    sim = Simulation(scene)
    sim.run(600)
    return sim.velocities(), sim.angular_velocities()


def test_a_one_sphere_clump_collides_like_the_equal_sphere():
    v_sphere, w_sphere = head_on(False)
    v_clump, w_clump = head_on(True)
    assert np.linalg.norm(v_sphere[0] - [0.1, 0, 0]) > 1e-3  # they did collide (off-centre)
    np.testing.assert_allclose(v_clump, v_sphere, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(w_clump, w_sphere, rtol=1e-9, atol=1e-9)


def test_packing_file_clump_column_loads_clumps_and_round_trips(tmp_path):
    p = Packing([[0, 0, 0], [0.02, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.22, 0, 0]],
                [0.01, 0.01, 0.01, 0.01, 0.01], [0, 0, -1, 1, 1])
    write_packing(tmp_path / "p.txt", p)
    scene = Scene(gravity=(0, 0, 0))
    m = scene.add_material(ROCK)
    scene.add_packing(read_packing(tmp_path / "p.txt"), m)
    sim = Simulation(scene)
    assert sim.n_clumps == 2
    write_packing(tmp_path / "q.txt", sim.packing())
    q = read_packing(tmp_path / "q.txt")
    assert sorted(map(tuple, np.c_[q.centers, q.radii, q.clumps].tolist())) == \
        sorted(map(tuple, np.c_[p.centers[[0, 1, 3, 4, 2]], p.radii, [0, 0, 1, 1, -1]].tolist()))


def test_no_contacts_between_members_of_one_clump():
    scene = Scene(gravity=(0, 0, 0))
    m = scene.add_material(ROCK)
    scene.add_clump([[0, 0, 0], [0.019, 0, 0]], [0.01, 0.01], m, overlapping=True)
    sim = Simulation(scene)
    sim.run(10)
    assert len(sim.contacts()["id1"]) == 0


def test_clump_members_use_their_material_and_the_pair_rule():
    """A three-member rock clump sliding on a soil floor decelerates at tan(phi_pair) g, with the
    soil-rock rule (5 deg) in force instead of the mixing rule's min(18, 30) = 18 deg."""
    r = 0.01
    scene = Scene(gravity=(0, 0, -G), damping=0.0)
    soil = scene.add_material(Material(young=40e6, poisson=0.3, friction_deg=18.0))
    rock = scene.add_material(Material(young=40e6, poisson=0.3, friction_deg=30.0, density=2650.0))
    scene.materials.set_pair(soil, rock, friction_deg=5.0)
    scene.add_wall(walls.rectangle("floor", (-0.2, -0.2, 0), (0.6, 0, 0), (0, 0.4, 0), soil))
    mass = 3 * 2650.0 * 4 / 3 * math.pi * r ** 3
    z = r - mass * G / 3 / (40e6 * r)
    scene.add_clump([[0, 0, z], [2 * r, 0, z], [r, 1.8 * r, z]], [r, r, r], rock, velocity=(0.2, 0, 0))
    sim = Simulation(scene)
    sim.run(50)
    v0, t0 = sim.clump_state()["velocity"][0, 0], sim.time
    sim.run(2000)
    deceleration = (v0 - sim.clump_state()["velocity"][0, 0]) / (sim.time - t0)
    assert deceleration == pytest.approx(math.tan(math.radians(5.0)) * G, rel=2e-2)


def test_a_released_clump_flies_apart_its_members_keeping_their_velocity_and_spin():
    """A two-sphere clump spinning at w about its centre, released: each member goes on
    in a straight line at w x arm with spin w (no gravity, no damping, no contacts), and
    the momentum (zero) and kinetic energy (the clump's rotational energy) are conserved."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    m = scene.add_material(ROCK)
    r, w = 0.01, np.array([0.0, 0.0, 4.0])
    scene.add_clump([[-0.03, 0, 0], [0.03, 0, 0]], [r, r], m, angular_velocity=w)
    sim = Simulation(scene)
    sim.run(37)
    energy = sim.kinetic_energy()
    x0 = sim.positions()
    v0 = np.cross(w, x0 - x0.mean(axis=0))  # the members' velocity in the rigid rotation
    np.testing.assert_allclose(sim.velocities(), v0, rtol=0, atol=1e-12)
    state = sim.clump_state()
    sim.release_clumps([0])
    assert sim.packing().clumps.tolist() == [-1, -1]
    steps = 250
    sim.run(steps)
    np.testing.assert_allclose(sim.positions(), x0 + v0 * steps * sim.dt, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.angular_velocities(), [w, w], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.masses() @ sim.velocities(), 0.0, atol=1e-15)
    assert sim.kinetic_energy() == pytest.approx(energy, rel=1e-12)
    np.testing.assert_array_equal(sim.clump_state()["position"], state["position"])  # stays where it was
    with pytest.raises(ValueError, match=r"clump ids \[1\] must lie in \[0, 1\)"):
        sim.release_clumps([1])
