"""The servo-controlled wall (Simulation.set_wall_servo, the _servo_walls kernel) against
its analytic behaviour on one linear contact."""
import pytest

from tidem.engine import Material, Scene, Simulation, walls

SOIL = Material(young=40e6, poisson=0.05, friction_deg=18.0, density=2350.0)
R, TARGET, DT = 0.01, 50.0, 1e-5


def pressed_sphere(speed, gain, integral_gain):
    """A sphere (all DOFs blocked) rising at `speed` (m/s) under a platen servo-held at TARGET N."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0, timestep=DT)
    m = scene.add_material(SOIL)
    scene.add_sphere((0, 0, 0), R, m, velocity=(0, 0, speed), blocked="xyzXYZ")
    scene.add_wall(walls.rectangle("platen", (-0.05, -0.05, R), (0.1, 0, 0), (0, 0.1, 0), m))
    sim = Simulation(scene)
    sim.set_wall_servo("platen", (0, 0, 1), TARGET, max_speed=1.0, gain=gain, integral_gain=integral_gain)
    return sim


def platen_force(sim):
    return float(sim.wall_forces()[0, 2])


def test_the_servo_holds_the_target_on_a_still_contact():
    sim = pressed_sphere(0.0, 0.6, 0.0)
    sim.run(2000)
    assert platen_force(sim) == pytest.approx(TARGET, rel=1e-12)


def test_a_proportional_servo_lags_a_steady_motion_by_k_v_dt_over_g():
    """Each step the wall corrects the fraction g of the error while the contact closes by
    v dt: the steady error is k_n v dt / g (k_n: the contact's stiffness)."""
    speed, gain = 0.01, 0.6
    sim = pressed_sphere(speed, gain, 0.0)
    sim.run(3000)
    stiffness = float(sim.wall_stiffness.to_numpy()[0])
    assert platen_force(sim) - TARGET == pytest.approx(stiffness * speed * DT / gain, rel=1e-6)


def test_the_integral_term_removes_the_lag():
    speed, gain = 0.01, 0.6
    sim = pressed_sphere(speed, gain, gain ** 2 / 4)
    sim.run(3000)
    lag = float(sim.wall_stiffness.to_numpy()[0]) * speed * DT / gain
    assert abs(platen_force(sim) - TARGET) < 1e-6 * lag
    assert float(sim.wall_velocities()[0, 2]) == pytest.approx(speed, rel=1e-9)
