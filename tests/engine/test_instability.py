"""A state gone unstable stops the run with InstabilityError, naming where it happened: the
step and the time step of a one-sample scene, and, in an ensemble (tidem/engine/ensemble.py),
the member whose spheres it is in, while the other members' state stays as it was.

The scene: two touching spheres held in place (translation blocked) and free to spin, one
twisting about the line of centres against the elastic twisting spring of the moment law.
The explicit step of an undamped spring of angular frequency w is stable only for w dt < 2:
at the default time step (0.3 of the P-wave step) it is; at 40 P-wave steps the twist grows
by orders of magnitude each step and overflows."""
import numpy as np
import pytest

from tidem.engine import InstabilityError, Material, Scene, Simulation
from tidem.engine.ensemble import MemberView, combine

R = 0.01


def twisting_pair(pwave_steps: float | None) -> Scene:
    """The pair at a time step of `pwave_steps` P-wave steps (None: the default)."""
    scene = Scene(gravity=(0, 0, 0), damping=0.0)
    soil = scene.add_material(Material(young=40e6, poisson=0.3, moment_law=True))
    scene.add_spheres([[0, 0, 0], [1.98 * R, 0, 0]], [R, R], soil, blocked="xyz",
                      angular_velocities=[[2.0, 0, 0], [0, 0, 0]])
    if pwave_steps is not None:
        scene.timestep = pwave_steps * scene.pwave_timestep()
    return scene


def test_an_unstable_run_stops_naming_its_step_and_time_step():
    sim = Simulation(twisting_pair(40.0))
    with pytest.raises(InstabilityError, match=r"at step 500 .* the time step .* is probably too large") as err:
        sim.run(5000, check_every=500)
    assert err.value.members == [0]


def test_an_unstable_ensemble_member_is_named_and_the_other_keeps_its_state():
    stable, unstable = twisting_pair(None), twisting_pair(40.0)
    sim = Simulation(combine([stable, unstable]))
    with pytest.raises(InstabilityError, match=r"^ensemble member 1: .* by its step 500 .* its time step "
                                               rf"{unstable.timestep:.3g} s") as err:
        sim.run(5000, check_every=500)
    assert err.value.members == [1]
    spins = MemberView(sim, 0, stable).angular_velocities()
    # the stable member's spin stays bounded by its energy (the spring only trades spin for
    # stored twist): within 5 % of the starting 2 rad/s (the explicit step's energy error: 0.4 %)
    assert np.isfinite(spins).all() and np.abs(spins).max() <= 2.0 * 1.05
