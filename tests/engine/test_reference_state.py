"""The engine's state after a fixed run equals, bitwise, a saved reference: a rewrite of the
engine's code (its modules, the order its loops are written in) must leave the arithmetic as
it was. Scenes: the mixed scene of test_stepping (cohesive bonds, rolling moments, three
clumps, walls with friction, a servo lid; 9,507 steps, serial launch), stepped in the order
its spheres are given ("mixed": the reference of the engine as it was before it was split
into modules, 2026-12-15) and sorted by cell, the default ("mixed_cells"); and the benchmark
scene of a 1,400-sphere bed in cell order (600 steps, the launch chosen by the sample: lanes
on two threads, serial in a test worker's one thread, the same state bitwise as test_stepping.py
asserts). Taichi compiles for the host's processor, and processors of other
instruction sets round some sums differently (a fused multiply-add where the other has two
roundings), so one reference is kept per kind of processor this project's machines have
(`data/engine_reference*.npz`, each written with Taichi 1.7.4 by `python -m
tests.engine.test_reference_state data/engine_reference_<kind>.npz`: engine_reference.npz
on the x86-64 test machine where it was first written, engine_reference_amd-epyc-avx2.npz on
an AMD EPYC with AVX2 and FMA and no AVX-512); the state must equal one of them bitwise. A
change to the engine's arithmetic matches none."""
import sys
from pathlib import Path

import numpy as np

from tests.engine.test_stepping import bed, settle_bond_and_press
from tidem.engine.bench import bench_scene
from tidem.engine import Simulation

REFERENCES = sorted((Path(__file__).parent / "data").glob("engine_reference*.npz"))
READS = ("positions", "velocities", "angular_velocities", "orientations", "rotations", "forces", "torques",
         "wall_forces", "wall_torques", "wall_velocities", "wall_displacements")


def state_arrays(sim: Simulation, prefix: str) -> dict:
    """Every part of the state a caller can read, as arrays named prefix/part."""
    out = {f"{prefix}/{read}": getattr(sim, read)() for read in READS}
    out.update({f"{prefix}/clump_{k}": v for k, v in sim.clump_state().items()})
    out.update({f"{prefix}/contact_{k}": v for k, v in sim.contacts().items()})
    out.update({f"{prefix}/wall_contact_{k}": v for k, v in sim.wall_contacts_table().items()})
    out[f"{prefix}/clock"] = np.array([sim.time, sim.step_count, sim.rebuild_count])
    return out


def reference_run_states() -> dict:
    given = settle_bond_and_press("serial", sphere_order="given")
    cells = settle_bond_and_press("serial")
    bed_sim = Simulation(bench_scene(bed("cells")))
    bed_sim.run(600)
    return {**state_arrays(given, "mixed"), **state_arrays(cells, "mixed_cells"), **state_arrays(bed_sim, "bed")}


def differences(states: dict, path: Path) -> list[str]:
    """The parts of `states` that differ from the reference in `path` (every part when the
    reference holds other parts)."""
    with np.load(path) as reference:
        if sorted(reference.files) != sorted(states):
            return sorted(set(reference.files) ^ set(states)) or list(states)
        return [name for name, value in states.items() if not np.array_equal(value, reference[name])]


def test_the_engine_gives_the_reference_state_bitwise():
    states = reference_run_states()
    assert REFERENCES
    differ = {path.name: differences(states, path) for path in REFERENCES}
    assert any(not parts for parts in differ.values()), {name: parts[:5] for name, parts in differ.items()}


if __name__ == "__main__":
    from tidem.engine import backend
    backend.init("cpu")
    np.savez_compressed(sys.argv[1], **reference_run_states())
