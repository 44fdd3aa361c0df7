"""The three ways a step is launched (tidem/engine/stepping.py): many steps in one serial
launch, many steps in one launch of lanes (one per CPU thread) and one parallel launch per
step give the same state, bitwise, for every part of the step: sphere and wall contacts
with moments and bonds, clumps, a servo platen and the neighbour rebuilds; the automatic
choice takes lanes only where the sphere order keeps contacts within a lane. And the
kernels compiled fast (as in the tests) give the state of the fully optimised ones, bitwise."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from geometry.cloud import random_cloud
from tests.engine.test_clumps import asymmetric_clump
from tidem.engine import Material, Scene, Simulation, backend, walls
from tidem.engine.bench import bench_scene
from tidem.engine.stepping import LANES_MAX_CROSSING
from tidem.io.packing import Packing

L = 0.12


def mixed_scene(shuffle=None, sphere_order="cells"):
    """A walled column of cohesive spheres with rolling resistance, three clumps on top and a lid;
    shuffle: a permutation of the 250 column spheres, the order they are added in."""
    scene = Scene(gravity=(0, 0, -9.81), damping=0.3, timestep_safety=0.5, sphere_order=sphere_order)
    soil = scene.add_material(Material(young=40e6, poisson=0.05, friction_deg=18.0, moment_law=True,
                                       eta_roll=0.3, is_cohesive=True, normal_cohesion=2e4,
                                       shear_cohesion=2e4))
    side = scene.add_material(Material(young=6e9, poisson=0.1, friction_deg=8.0))
    scene.add_wall(walls.rectangle("floor", (0, 0, 0), (L, 0, 0), (0, L, 0), side))
    for name, origin, edge in (("x0", (0, 0, 0), (0, L, 0)), ("x1", (L, 0, 0), (0, L, 0)),
                               ("y0", (0, 0, 0), (L, 0, 0)), ("y1", (0, L, 0), (L, 0, 0))):
        scene.add_wall(walls.rectangle(name, origin, edge, (0, 0, 0.3), side))
    scene.add_wall(walls.rectangle("lid", (0, 0, 0.2), (L, 0, 0), (0, L, 0), side))
    for center in ((0.03, 0.03, 0.17), (0.08, 0.07, 0.17), (0.05, 0.09, 0.13)):
        asymmetric_clump(scene, soil, center=center)
    cloud = random_cloud((0, 0, 0), (L, L, 0.11), (0.006, 0.009), 250, seed=3)
    keep = np.arange(250) if shuffle is None else shuffle
    scene.add_spheres(cloud.centers[keep], cloud.radii[keep], soil)
    return scene


def settle_bond_and_press(stepping: str, shuffle=None, sphere_order="cells") -> Simulation:
    sim = Simulation(mixed_scene(shuffle, sphere_order), stepping=stepping)
    sim.run(6000)
    sim.set_cohesion_now()
    sim.set_wall_servo("lid", (0, 0, 1), 20.0, max_speed=2.0)
    sim.run(3500, check_every=700)
    for _ in range(7):
        sim.step()
    return sim


def assert_same_state(a: Simulation, b: Simulation) -> None:
    assert a.step_count == b.step_count and a.time == b.time and a.rebuild_count == b.rebuild_count
    for read in ("positions", "velocities", "angular_velocities", "orientations", "wall_forces",
                 "wall_torques", "wall_velocities"):
        np.testing.assert_array_equal(getattr(a, read)(), getattr(b, read)(), err_msg=read)
    for key in ("position", "angular_momentum"):
        np.testing.assert_array_equal(a.clump_state()[key], b.clump_state()[key])
    for key, values in a.contacts().items():
        np.testing.assert_array_equal(values, b.contacts()[key], err_msg=key)


@pytest.mark.two_threads
def test_serial_lanes_and_parallel_launches_give_the_same_state_bitwise():
    serial = settle_bond_and_press("serial")
    assert serial.step_count == 9507 and serial.rebuild_count > 10
    assert serial.wall_forces()[5, 2] > 1.0  # the servo brought the lid onto the sample
    assert serial.contacts()["bonded"].any()
    for stepping in ("lanes", "parallel"):
        other = settle_bond_and_press(stepping)
        assert other.launch == stepping
        assert_same_state(serial, other)


ONE_THREAD_LANES = """
from tidem.engine import Simulation, backend
backend.init("cpu")
from tests.engine.test_stepping import mixed_scene
try:
    Simulation(mixed_scene(), stepping="lanes")
except ValueError as e:
    print(e)
"""


def test_lanes_on_one_thread_are_refused_with_the_reason():
    env = {**os.environ, "TI_CPU_MAX_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", ONE_THREAD_LANES], env=env, capture_output=True, text=True,
                          cwd=Path(__file__).parents[2], check=True)
    assert "stepping 'lanes'" in done.stdout and "two or more threads (here: cpu, 1 thread(s))" in done.stdout


def bed(order: str) -> Packing:
    """1,400 spheres in a box, in cell order or shuffled, grown by a tenth so that they overlap
    and push apart (contacts and rebuilds at once): six SUM_CHUNK chunks, so two lanes both
    get spheres (and contacts that cross between them)."""
    cloud = random_cloud((0, 0, 0), (0.16, 0.16, 0.08), (0.004, 0.006), 1400, seed=5)
    cloud = Packing(cloud.centers, 1.1 * cloud.radii, cloud.clumps).in_cell_order()
    if order == "shuffled":
        keep = np.random.default_rng(0).permutation(len(cloud.radii))
        cloud = Packing(cloud.centers[keep], cloud.radii[keep], cloud.clumps[keep])
    return cloud


def test_the_lane_crossing_counts_the_entries_whose_spheres_lie_in_different_shares():
    """The count that chooses the launch (Simulation._count_crossing, made in place at every
    rebuild) equals the count over the rows read back; a shuffled bed crosses about half."""
    scene = bench_scene(bed("shuffled"))
    scene.sphere_order = "given"
    sim = Simulation(scene, stepping="serial")
    sim.run(50)
    counts = sim.sphere_count.to_numpy()
    rows = np.repeat(np.arange(sim.n), counts)
    partner = sim.sphere_contacts.frictional.partner.to_numpy()[:len(rows)]
    crossing, entries = (int(v) for v in sim._count_crossing(700))
    assert entries == len(rows) > 1000 and crossing == np.sum(rows // 700 != partner // 700)
    assert 0.3 < crossing / entries < 0.7


@pytest.mark.slow  # the lanes' bitwise state on a bed is also asserted by test_reference_state.py
@pytest.mark.two_threads
def test_lanes_share_a_bed_bitwise_and_are_chosen_only_for_an_ordered_one():
    if backend.cpu_threads() != 2:
        pytest.skip("the bed is sized for two lanes (six chunks); the lanes' bitwise state is tested above")
    states = []
    for order, stepping in (("cells", "serial"), ("cells", None), ("shuffled", None)):
        scene = bench_scene(bed(order))
        scene.sphere_order = "given"  # the engine keeps the file's order (by default it sorts by cell)
        sim = Simulation(scene, stepping=stepping)
        sim.run(600)
        states.append(sim)
    assert states[1].launch == "lanes" and states[1].lane_crossing <= LANES_MAX_CROSSING
    assert states[2].launch == "serial" and states[2].lane_crossing > 0.3  # about half the contacts cross
    assert states[0].rebuild_count > 10 and len(states[0].contacts()["id1"]) > 20
    assert_same_state(states[0], states[1])


RUN_IN_A_FRESH_PROCESS = """
import sys
import numpy as np
from tidem.engine import backend
backend.init("cpu")
if sys.argv[2] == "cfg":  # Taichi's control-flow-graph pass back on, as Taichi's default has it
    from taichi.lang import impl
    impl.current_cfg().cfg_optimization = True
from tests.engine.test_stepping import mixed_scene
from tidem.engine import Simulation
sim = Simulation(mixed_scene())
sim.run(3000)
np.save(sys.argv[1], np.concatenate([sim.positions(), sim.velocities(), sim.wall_forces()]))
"""


@pytest.mark.slow  # compiles the optimised kernels twice in fresh processes: 1-2 min
def test_fast_compiled_kernels_and_taichis_control_flow_pass_leave_the_optimised_kernels_state_bitwise(tmp_path):
    """The kernels as a user's run compiles them (optimised, Taichi's control-flow-graph pass
    off on the CPU), as the tests compile them (TIDEM_FAST_COMPILE) and with that pass on:
    the same state to the bit after 3,000 steps of the mixed scene."""
    states = []
    for fast, pass_ in (("0", "default"), ("1", "default"), ("0", "cfg")):
        out = tmp_path / f"state_{fast}_{pass_}.npy"
        env = {**os.environ, backend.FAST_COMPILE_VARIABLE: fast}
        subprocess.run([sys.executable, "-c", RUN_IN_A_FRESH_PROCESS, str(out), pass_], env=env, check=True,
                       cwd=Path(__file__).parents[2])
        states.append(np.load(out))
    np.testing.assert_array_equal(states[0], states[1])
    np.testing.assert_array_equal(states[0], states[2])
