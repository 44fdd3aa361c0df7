"""Two-sphere checks of the cohesive-frictional law (tidem/engine/contact_law.py)
against the closed-form values of docs/reference/contact-law.md."""
import math

import numpy as np
import pytest

from tidem.engine import Material, Scene, Simulation

SOIL = Material(young=40e6, poisson=0.05, friction_deg=18.0, density=2350.0)


def series(a, b):
    return 2 * a * b / (a + b)


def pair_scene(mat1, mat2=None, r1=0.01, r2=0.01, gap=-1e-4, damping=0.0, **scene_kw):
    """Sphere 0 at the origin, sphere 1 on +x at distance r1 + r2 + gap; both blocked."""
    scene = Scene(gravity=(0, 0, 0), damping=damping, **scene_kw)
    a = scene.add_material(mat1)
    b = scene.add_material(mat2) if mat2 is not None else a
    scene.add_sphere((0, 0, 0), r1, a, blocked="xyzXYZ")
    scene.add_sphere((r1 + r2 + gap, 0, 0), r2, b, blocked="xyzXYZ")
    return scene


def test_normal_force_is_kn_times_overlap_with_mixed_materials():
    rock = Material(young=600e6, poisson=0.1, density=2650.0)
    r1, r2, overlap = 0.01, 0.015, 2e-5
    sim = Simulation(pair_scene(SOIL, rock, r1, r2, gap=-overlap))
    sim.run(3)
    c = sim.contacts()
    kn = series(SOIL.young * r1, rock.young * r2)
    assert len(c["id1"]) == 1
    assert c["normal_force"][0] == pytest.approx(kn * overlap, rel=1e-10)
    # the force pushes the spheres apart: -x on sphere 0, +x on sphere 1
    f = sim.forces()
    assert f[0, 0] == pytest.approx(-kn * overlap, rel=1e-10) and f[1, 0] == pytest.approx(kn * overlap, rel=1e-10)


def test_head_on_collision_duration_overlap_and_energy():
    """Linear spring: contact time pi sqrt(m*/kn), peak overlap v sqrt(m*/kn), elastic rebound."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0, timestep_safety=0.05)
    m = scene.add_material(SOIL)
    r, v = 0.01, 0.2
    scene.add_sphere((0, 0, 0), r, m, velocity=(v / 2, 0, 0))
    scene.add_sphere((2 * r + 1e-5, 0, 0), r, m, velocity=(-v / 2, 0, 0))
    sim = Simulation(scene)
    mass = sim.masses()[0]
    m_eff = mass / 2
    kn = SOIL.young * r
    touching_steps, max_overlap = 0, 0.0
    energy0 = sim.kinetic_energy()
    while touching_steps == 0 or len(sim.contacts()["id1"]):
        sim.step()
        c = sim.contacts()
        if len(c["id1"]):
            touching_steps += 1
            max_overlap = max(max_overlap, c["normal_force"][0] / kn)
    duration = math.pi * math.sqrt(m_eff / kn)
    assert touching_steps * sim.dt == pytest.approx(duration, abs=2 * sim.dt)
    assert max_overlap == pytest.approx(v * math.sqrt(m_eff / kn), rel=5e-3)
    assert sim.kinetic_energy() == pytest.approx(energy0, rel=1e-3)
    assert np.allclose(sim.angular_velocities(), 0.0)


def shear_pair(mat1, mat2=None, overlap=1e-4, speed=1e-3):
    sim = Simulation(pair_scene(mat1, mat2, gap=-overlap))
    sim.set_velocity(1, velocity=(0, speed, 0))
    return sim


def test_shear_force_elastic_then_coulomb_limit():
    """Fs = ks * tangential displacement until |Fs| = tan(phi) Fn."""
    mat = Material(young=40e6, poisson=0.5, friction_deg=18.0)
    sim = shear_pair(mat)
    r, ks = 0.01, 0.5 * 40e6 * 0.01
    alpha = 2 * r / (2 * r - 1e-4)  # YADE's scaling of the relative translation (constant branch R n)
    fn = 40e6 * 0.01 * 1e-4
    slip_disp = math.tan(math.radians(18.0)) * fn / ks
    steps_half = int(0.5 * slip_disp / (1e-3 * sim.dt))
    sim.run(steps_half)
    c = sim.contacts()
    disp = 1e-3 * sim.dt * steps_half
    assert np.linalg.norm(c["shear_force"][0]) == pytest.approx(ks * alpha * disp, rel=2e-4)
    # sphere 0 is dragged along +y, the direction sphere 1 moves
    assert sim.forces()[0, 1] > 0
    sim.run(3 * steps_half)
    c = sim.contacts()
    assert np.linalg.norm(c["shear_force"][0]) == pytest.approx(
        math.tan(math.radians(18.0)) * c["normal_force"][0], rel=1e-9)
    assert abs(c["shear_force"][0] @ c["normal"][0]) < 1e-12


def test_pair_rule_sets_the_soil_rock_interface_friction():
    soil = Material(young=40e6, poisson=0.5, friction_deg=18.0)
    rock = Material(young=40e6, poisson=0.5, friction_deg=30.0)
    scene = pair_scene(soil, rock, gap=-1e-4)
    scene.materials.set_pair(0, 1, friction_deg=5.0)
    sim = Simulation(scene)
    sim.set_velocity(1, velocity=(0, 1e-3, 0))
    sim.run(2000)
    c = sim.contacts()
    assert np.linalg.norm(c["shear_force"][0]) == pytest.approx(
        math.tan(math.radians(5.0)) * c["normal_force"][0], rel=1e-9)


def test_twisting_and_bending_moments_elastic_then_plastic():
    eta = 0.02
    mat = Material(young=40e6, poisson=0.5, friction_deg=18.0, moment_law=True, alpha_kr=2.0,
                   alpha_ktw=1.5, eta_roll=eta, eta_twist=eta)
    r, omega, steps = 0.01, 0.01, 50
    ks = 0.5 * 40e6 * r
    # twisting about the contact normal (x)
    sim = Simulation(pair_scene(mat))
    sim.set_velocity(1, angular_velocity=(omega, 0, 0))
    sim.run(steps)
    c = sim.contacts()
    angle = omega * sim.dt * steps
    assert c["twisting_moment"][0] == pytest.approx(-1.5 * ks * r * r * angle, rel=1e-9)
    # the moment resists the spin of sphere 1 and drives sphere 0 along
    assert sim.torques()[1, 0] < 0 < sim.torques()[0, 0]
    # bending about y
    sim = Simulation(pair_scene(mat))
    sim.set_velocity(1, angular_velocity=(0, omega, 0))
    sim.run(steps)
    c = sim.contacts()
    assert c["bending_moment"][0][1] == pytest.approx(-2.0 * ks * r * r * omega * sim.dt * steps, rel=1e-6)
    # keep bending past the plastic limit eta R Fn
    sim.run(20000)
    c = sim.contacts()
    assert np.linalg.norm(c["bending_moment"][0]) == pytest.approx(eta * r * c["normal_force"][0], rel=1e-9)


def test_moment_law_off_gives_no_moments():
    mat = Material(young=40e6, poisson=0.5, moment_law=False)
    sim = Simulation(pair_scene(mat))
    sim.set_velocity(1, angular_velocity=(0.01, 0.01, 0))
    sim.run(20)
    c = sim.contacts()
    assert np.all(c["bending_moment"] == 0) and np.all(c["twisting_moment"] == 0)


def bonded_pair(fragile=True):
    mat = Material(young=40e6, poisson=0.05, friction_deg=18.0, normal_cohesion=5e3, shear_cohesion=5e3,
                   is_cohesive=True, fragile=fragile)
    sim = Simulation(pair_scene(mat, gap=-1e-7))
    sim.set_cohesion_now()
    return sim


def test_bond_breaks_at_normal_adhesion_then_carries_no_tension():
    sim = bonded_pair()
    r, speed = 0.01, 1e-4
    a_n = 5e3 * r * r
    kn = 40e6 * r
    assert sim.contacts()["bonded"].tolist() == [True]
    sim.set_velocity(1, velocity=(speed, 0, 0))
    tensions = []
    for _ in range(2000):
        sim.step()
        c = sim.contacts()
        if not len(c["id1"]):
            break
        tensions.append(-c["normal_force"][0])
    assert max(tensions) <= a_n
    assert max(tensions) == pytest.approx(a_n, abs=kn * speed * sim.dt)
    assert len(sim.contacts()["id1"]) == 0
    # push back into contact and pull again: the lost bond gives no tension
    sim.set_velocity(1, velocity=(-speed, 0, 0))
    sim.run(1200)
    assert len(sim.contacts()["id1"]) == 1 and not sim.contacts()["bonded"][0]
    sim.set_velocity(1, velocity=(speed, 0, 0))
    for _ in range(400):
        sim.step()
        c = sim.contacts()
        assert np.all(c["normal_force"] >= 0.0)


def test_bond_breaks_in_shear_at_shear_adhesion_plus_friction():
    sim = bonded_pair()
    r = 0.01
    sim.set_velocity(1, velocity=(0, 1e-3, 0))
    peak = 0.0
    for _ in range(3000):
        sim.step()
        c = sim.contacts()
        if not c["bonded"][0]:
            break
        peak = max(peak, np.linalg.norm(c["shear_force"][0]))
    fn = c["normal_force"][0]
    assert not c["bonded"][0]
    assert peak == pytest.approx(5e3 * r * r + fn * math.tan(math.radians(18)), rel=1e-3)
    # now purely frictional
    assert np.linalg.norm(c["shear_force"][0]) <= max(fn, 0) * math.tan(math.radians(18)) * (1 + 1e-12)


def test_non_fragile_bond_yields_plastically_and_holds():
    sim = bonded_pair(fragile=False)
    r = 0.01
    sim.set_velocity(1, velocity=(1e-4, 0, 0))
    sim.run(1500)
    c = sim.contacts()
    assert c["bonded"][0]
    assert -c["normal_force"][0] == pytest.approx(5e3 * r * r, rel=1e-12)


def test_cohesion_on_new_contacts_bonds_only_new_cohesive_contacts():
    mat = Material(young=40e6, normal_cohesion=5e3, shear_cohesion=5e3, is_cohesive=True)
    scene = Scene(gravity=(0, 0, 0), damping=0.0, cohesion_on_new_contacts=True)
    m = scene.add_material(mat)
    scene.add_sphere((0, 0, 0), 0.01, m, blocked="xyzXYZ")
    scene.add_sphere((0.02001, 0, 0), 0.01, m, velocity=(-0.01, 0, 0), blocked="xyzXYZ")
    sim = Simulation(scene)
    sim.run(300)
    c = sim.contacts()
    assert len(c["id1"]) == 1 and c["bonded"][0]


def test_stiffness_mixing_of_poisson_zero_gives_no_shear_stiffness():
    mat = Material(young=40e6, poisson=0.0)
    sim = shear_pair(mat)
    sim.run(50)
    assert np.all(sim.contacts()["shear_force"] == 0.0)
