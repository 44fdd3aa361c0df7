"""Ensembles (tidem/engine/ensemble.py): two different samples stepped as the members of one
Simulation reach, each, bitwise the state their own Simulation reaches with the same
protocol: cohesive bonds, rolling moments, clumps (one released), friction walls, a servo
lid, each member with its own time step, skin, rebuilds and schedule; serially and in lanes,
both among the slow tests (each compiles three simulations: 1.5 and 2.5 min). The default
suite runs the direct shear protocol's ensemble (tests/protocol/test_direct_shear.py)."""
import numpy as np
import pytest

from tests.engine.test_stepping import mixed_scene
from tidem.engine import Simulation
from tidem.engine.ensemble import MemberView, combine, run_alone, run_together

READS = ("positions", "velocities", "angular_velocities", "orientations", "rotations", "forces", "torques",
         "wall_forces", "wall_torques", "wall_velocities", "wall_displacements", "clump_ids", "kinetic_energy")


def scenes():
    """Member 0: the mixed scene of test_stepping; member 1: the same column with a shorter
    time step and a thinner skin."""
    first, second = mixed_scene(), mixed_scene()
    second.timestep_safety, second.skin = 0.35, 0.002
    return [first, second]


def state(sim) -> dict:
    """Everything a caller can read of a simulation (or a member), by name."""
    out = {read: getattr(sim, read)() for read in READS}
    for table in ("contacts", "wall_contacts_table", "clump_state"):
        out.update({f"{table}: {key}": value for key, value in getattr(sim, table)().items()})
    out["time"], out["unbalanced_force"] = sim.time, sim.unbalanced_force()
    return out


def protocol(sim, settle: int, lid_force: float, press: int, release: bool):
    """Settle, bond, servo the lid to lid_force (N), press; release clump 1 half way (release).
    Returns the state at the end."""
    yield settle
    sim.set_cohesion_now()
    sim.set_wall_servo("lid", (0, 0, 1), lid_force, max_speed=2.0)
    yield press // 2
    if release:
        sim.release_clumps([1])
    yield press - press // 2
    return state(sim)


SCHEDULES = [(5000, 20.0, 3000, False), (3600, 35.0, 3900, True)]


def check(stepping: str) -> None:
    members = scenes()
    sim = Simulation(combine(members), stepping=stepping)
    views = [MemberView(sim, k, scene) for k, scene in enumerate(members)]
    together = run_together(sim, views, [protocol(view, *SCHEDULES[k]) for k, view in enumerate(views)])
    assert views[0].dt != views[1].dt
    for k, scene in enumerate(scenes()):
        sim = Simulation(scene, stepping=stepping)
        alone = run_alone(sim, protocol(sim, *SCHEDULES[k]))
        assert sorted(together[k]) == sorted(alone)
        for name, value in alone.items():
            np.testing.assert_array_equal(together[k][name], value, err_msg=f"member {k}: {name}")


@pytest.mark.slow  # 80 s, most of it compiling three simulations; the default suite runs the protocol's ensemble
def test_each_member_of_an_ensemble_reaches_its_own_state_bitwise_serially():
    check("serial")


@pytest.mark.slow  # 2.5 min: three simulations compiled for two threads in a fresh process
@pytest.mark.two_threads
def test_each_member_of_an_ensemble_reaches_its_own_state_bitwise_in_lanes():
    check("lanes")


def test_members_with_different_shared_settings_are_refused_naming_the_setting():
    first, second = scenes()
    second.damping = 0.1
    with pytest.raises(ValueError, match="ensemble member 1: damping = 0.1 differs"):
        combine([first, second])


def test_a_member_view_does_not_step_on_its_own():
    members = scenes()
    view = MemberView(Simulation(combine(members)), 0, members[0])
    with pytest.raises(AttributeError, match="step the ensemble"):
        view.run(10)
