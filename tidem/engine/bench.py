"""`tidem bench`: time the engine on a sphere packing, as docs/reference/command-line.md describes it.

The packing is closed in a box of facet walls at its bounding box (shear box
material of Table 1), with gravity, the Table 1 soil law without cohesion or
rolling moments, damping 0.2 and dt = 0.3 x the P-wave step; N steps are
timed after a warm-up (default 20 steps, which include the kernels' compilation);
the result gives the touching contacts when the timed window starts and ends.
"""
from __future__ import annotations

import time

import numpy as np
import taichi as ti

from tidem.engine import Material, SHEAR_BOX, Scene, Simulation, backend, walls
from tidem.engine.phases import field_bytes, phase_times
from tidem.io.packing import read_packing

BENCH_SOIL = Material(name="soil", young=40e6, poisson=0.05, friction_deg=18.0, density=2350.0)


def bench_scene(packing) -> Scene:
    """The benchmark scene for a packing; spheres sharing a clump id form a rigid clump."""
    scene = Scene(gravity=(0.0, 0.0, -9.81), damping=0.2, timestep_safety=0.3)
    soil = scene.add_material(BENCH_SOIL)
    wall = scene.add_material(SHEAR_BOX)
    lower, upper = packing.bounds()
    scene.add_wall(walls.box("box", lower, upper, wall))
    scene.add_packing(packing, soil)
    return scene


def run_bench(packing_path: str, steps: int = 200, arch: str = "auto", warmup: int = 20,
              phases: bool = False, threads: int | None = None, windows: int = 1) -> dict:
    """Time `windows` consecutive windows of `steps` steps; returns the JSON fields of the
    spec (seconds and particle_steps_per_s of the median window, every window's rate in
    window_particle_steps_per_s) plus the backend, the memory per particle and, with
    `phases`, the seconds per step of each phase (tidem/engine/phases.py, timed over
    another `steps` steps after the fused ones)."""
    if steps < 1:
        raise ValueError(f"--steps {steps} must be >= 1")
    if windows < 1:
        raise ValueError(f"--windows {windows} must be >= 1")
    used = backend.init(arch, threads=threads)
    packing = read_packing(packing_path)
    sim = Simulation(bench_scene(packing))
    sim.run(warmup)
    ti.sync()
    contacts_before = _contact_count(sim)
    rebuilds0 = sim.rebuild_count
    times = []
    for _ in range(windows):
        start = time.perf_counter()
        sim.run(steps)
        ti.sync()
        times.append(time.perf_counter() - start)
    seconds = float(np.median(times))
    n = sim.n
    result = {
        "n_particles": n,
        "steps": steps,
        "seconds": seconds,
        "particle_steps_per_s": n * steps / seconds,
        "window_particle_steps_per_s": [n * steps / t for t in times],
        "contacts": _contact_count(sim),
        "contacts_before": contacts_before,
        "arch": used,
        "threads": threads,
        "stepping": {"serial": "serial, many steps per launch", "lanes": f"{sim.lanes} lanes, many steps per launch",
                     "parallel": "parallel, a launch per step"}[sim.launch],
        "dt": sim.dt,
        "neighbor_rebuilds": sim.rebuild_count - rebuilds0,
        "warmup_steps": warmup,
        "memory_per_particle_bytes": field_bytes(sim) / n,
    }
    if phases:
        phase_times(sim, 3)  # compiles the phase kernels
        result["phase_seconds_per_step"] = phase_times(sim, steps)
    return result


def _contact_count(sim) -> int:
    """Touching sphere-sphere and sphere-wall contacts now."""
    return int(len(sim.contacts()["id1"]) + len(sim.wall_contacts_table()["sphere"]))
