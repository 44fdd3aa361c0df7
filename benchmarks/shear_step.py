"""Time the direct shear step of a case (spheres, clumps, walls, servo), its phases, and the
analysis steps that follow a run: the Voronoi cells of a snapshot and one rendered frame.

    python benchmarks/shear_step.py [CASE.toml] [--strain 0.01] [--arch cpu] [--threads N]

The case's sample comes from the cache (built if absent, not timed); the first normal
stress is consolidated (not timed); then the shear runs to --strain of shear strain with
the protocol's logging (timed: particle-steps/s), the phases are timed over as many steps
again (tidem/engine/phases.py), the snapshot of the end state is taken, its radical
Voronoi cells computed (pyvoro2) and a 640-pixel 3D frame rendered (each timed). Prints
one JSON line.
"""
import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("case", nargs="?")
    parser.add_argument("--strain", type=float, default=0.01, help="shear strain timed (default 0.01)")
    parser.add_argument("--arch", default="cpu")
    parser.add_argument("--threads", type=int)
    args = parser.parse_args()
    from tidem.engine import backend
    backend.init(args.arch, threads=args.threads)
    import taichi as ti

    from geometry.sample import cached_sample
    from tidem.analysis import snapshot as snapshot_io
    from tidem.analysis.voronoi import StepDomain, cell_volumes
    from tidem.case import load_case
    from tidem.engine.phases import field_bytes, phase_times
    from tidem.protocol.direct_shear import DirectShearTest
    import matplotlib.pyplot as plt

    from tidem.render.views import colouring, render
    case = load_case(args.case)
    case = dataclasses.replace(case, test=dataclasses.replace(case.test, shear_strain_end=args.strain))
    sample, _, _ = cached_sample(case)
    test = DirectShearTest(case, sample, case.test.normal_stresses_kpa[0] * 1e3)
    test.consolidate()
    sim = test.sim
    steps0 = sim.step_count
    with tempfile.TemporaryDirectory() as tmp:
        ti.sync()
        start = time.perf_counter()
        test.shear(Path(tmp) / "shear.csv")
        ti.sync()
        seconds = time.perf_counter() - start
        steps = sim.step_count - steps0
        phases = phase_times(sim, steps)
        snap = snapshot_io.capture(sim, test.block_volumes, {**test.box_state(), "shear_strain": np.array(args.strain)})
        start = time.perf_counter()
        cells = cell_volumes(snap["position"], snap["radius"], StepDomain.of(snap))
        voronoi_seconds = time.perf_counter() - start
        plt.close(render(snap, colouring("material", snap), "3d", 640))  # compiles the raster kernels
        start = time.perf_counter()
        plt.close(render(snap, colouring("material", snap), "3d", 640))
        render_seconds = time.perf_counter() - start
    print(json.dumps({"case": case.name, "n_particles": sim.n, "clumps": sim.n_clumps, "steps": steps,
                      "seconds": seconds, "particle_steps_per_s": sim.n * steps / seconds,
                      "phase_seconds_per_step": phases, "memory_per_particle_bytes": field_bytes(sim) / sim.n,
                      "voronoi_seconds": voronoi_seconds, "voronoi_volume_sum_over_box": float(cells.sum())
                      / StepDomain.of(snap).volume, "render_3d_640px_seconds": render_seconds,
                      "arch": args.arch, "threads": args.threads}))


if __name__ == "__main__":
    main()
