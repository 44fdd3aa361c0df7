"""Where a step's time goes: the step of Simulation._advance split into its phases, each
run as its own kernel and timed (for benchmarks only: the fused step does the same work in
three loops, so the phases' sum is the step plus the extra loops and launches; the loops run
on one thread for a CPU sample of up to SERIAL_MAX_SPHERES spheres), and the memory the simulation's fields take.

Phases: neighbour search (the rebuilds of the contact rows, amortised over the steps),
sphere contacts (the contact law on every row, then each sphere gathers its partners'
shares), wall contacts (sphere-facet law and the wall force sums), integration (spheres,
then clumps and their members), walls (servo and wall motion, the rebuild test), output
(reading positions, velocities and wall forces back to numpy, once per call).
"""

import time

import numpy as np
import taichi as ti

from tidem.engine.checkpoint import fields_of


@ti.kernel
def _sphere_contacts(sim: ti.template()):
    ti.loop_config(serialize=sim.serial_loops)
    for i in range(sim.n):
        sim._sphere_rows(i)
    ti.loop_config(serialize=sim.serial_loops)
    for j in range(sim.n):
        sim._gather_partners(j)


@ti.kernel
def _wall_contacts(sim: ti.template()):
    if ti.static(sim.n_faces > 0):
        ti.loop_config(serialize=sim.serial_loops)
        for i in range(sim.n):
            sim._wall_rows(i)
        sim._sum_wall_forces()


@ti.kernel
def _integration(sim: ti.template()):
    ti.loop_config(serialize=sim.serial_loops)
    for j in range(sim.n):
        ti.atomic_max(sim.max_displacement_sq[None], sim._move_sphere(j))
    sim._move_clumps()


@ti.kernel
def _walls(sim: ti.template()) -> ti.i32:
    sim._servo_walls()
    return sim._move_walls()


PHASES = ("neighbor_search", "sphere_contacts", "wall_contacts", "integration", "walls")


def phase_times(sim, steps: int) -> dict:
    """Seconds per step of each phase over `steps` steps (the simulation advances by them),
    and of one output read-back ("output_per_call")."""
    kernels = {"sphere_contacts": _sphere_contacts, "wall_contacts": _wall_contacts, "integration": _integration}
    spent = dict.fromkeys(PHASES, 0.0)
    for _ in range(int(steps)):
        if sim._need_rebuild:
            ti.sync()
            start = time.perf_counter()
            sim.rebuild_neighbors()
            ti.sync()
            spent["neighbor_search"] += time.perf_counter() - start
        for name, kernel in kernels.items():
            start = time.perf_counter()
            kernel(sim)
            ti.sync()
            spent[name] += time.perf_counter() - start
        start = time.perf_counter()
        sim._need_rebuild = bool(_walls(sim))
        spent["walls"] += time.perf_counter() - start
        sim.time += sim.dt
        sim.step_count += 1
    start = time.perf_counter()
    sim.positions(), sim.velocities(), sim.wall_forces()
    output = time.perf_counter() - start
    return {**{name: value / steps for name, value in spent.items()}, "output_per_call": output}


def field_bytes(sim) -> int:
    """Bytes of every Taichi field the simulation holds (its state, contact tables, walls)."""
    return sum(_bytes(field) for field in fields_of(sim).values()) + sum(_bytes(v) for v in sim.tri_vertex)


def _bytes(field) -> int:
    if isinstance(field, ti.lang.struct.StructField):
        return sum(_bytes(getattr(field, k)) for k in field.keys)
    element = np.dtype(ti.lang.util.to_numpy_type(field.dtype)).itemsize
    if isinstance(field, ti.lang.matrix.MatrixField):
        element *= field.n * field.m
    return int(np.prod(field.shape)) * element
