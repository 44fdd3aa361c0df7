"""Where a step's time goes: each phase of the step (Simulation.step_phases, the list every
launch runs, tidem/engine/stepping.py) run as its own kernel and timed, and the memory the
simulation's fields take. For benchmarks only: the fused step does the same work in fewer
launches, so the phases' sum is the step plus the extra launches; the loops run on one
thread for a CPU sample of up to SERIAL_MAX_SPHERES spheres.

Phases: neighbor_search (the rebuilds of the contact rows, amortised over the steps), then
the step's own (contacts: the contact law on every sphere's rows; wall_sums; motion: each
sphere gathers its shares and moves; clumps and members where the scene has clumps; walls:
their sums, servo and motion, the rebuild test), and output (reading positions, velocities
and wall forces back to numpy, once per call).
"""

import time

import numpy as np
import taichi as ti

from tidem.engine.fields import all_fields


@ti.kernel
def _timed_phase(sim: ti.template(), p: ti.template()) -> ti.i32:
    return sim._run_phase(p, sim.serial_loops)


def phase_names(sim) -> tuple:
    """The phases :func:`phase_times` reports for this simulation's scene."""
    return ("neighbor_search",) + tuple(phase.name for phase in sim.step_phases)


def phase_times(sim, steps: int) -> dict:
    """Seconds per step of each phase over `steps` steps (the simulation advances by them),
    and of one output read-back ("output_per_call")."""
    spent = dict.fromkeys(phase_names(sim), 0.0)
    for _ in range(int(steps)):
        if sim._need_rebuild.any():
            ti.sync()
            start = time.perf_counter()
            sim._rebuild_flagged()
            ti.sync()
            spent["neighbor_search"] += time.perf_counter() - start
        for p, phase in enumerate(sim.step_phases):
            start = time.perf_counter()
            rebuild = _timed_phase(sim, p)
            ti.sync()
            spent[phase.name] += time.perf_counter() - start
        if rebuild:
            sim._need_rebuild = sim.rebuild_request.to_numpy().astype(bool)
        sim.member_time = [t + dt for t, dt in zip(sim.member_time, sim.member_dt)]
        sim.step_count += 1
    start = time.perf_counter()
    sim.positions(), sim.velocities(), sim.wall_forces()
    output = time.perf_counter() - start
    return {**{name: value / steps for name, value in spent.items()}, "output_per_call": output}


def field_bytes(sim) -> int:
    """Bytes of every Taichi field the simulation holds (its state, contact tables, walls)."""
    return sum(_bytes(field) for field in all_fields(sim).values())


def _bytes(field) -> int:
    if isinstance(field, ti.lang.struct.StructField):
        return sum(_bytes(getattr(field, k)) for k in field.keys)
    element = np.dtype(ti.lang.util.to_numpy_type(field.dtype)).itemsize
    if isinstance(field, ti.lang.matrix.MatrixField):
        element *= field.n * field.m
    return int(np.prod(field.shape)) * element
