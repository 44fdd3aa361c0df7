"""The GPU check, one bounded script: the CUDA backend on the dense
100,000-sphere packing and on the paper-scale soil direct shear apparatus, with an
estimate of the paper's test time.

    python benchmarks/gpu_check.py [--arch cuda] [--steps 2000]

1. `tidem bench` on the 100,000-sphere packing of benchmarks/suite.py (built here if
   absent: tiles of a deposited 10,000-sphere bed), --steps steps after 3,000 warm-up
   steps: particle-steps/s.
2. cases/soil-paper.toml's apparatus (the 60 x 60 x 80 cm split box, platen servo at
   13.9 kPa) on a loose random cloud of the case's soil at the case's box size (the sample
   proper takes a long compaction; the cloud has the same sphere count scale, fewer
   contacts), --steps steps: seconds per step.
3. The paper test's shear steps at 13.9 kPa: 25 % of the box length at the case's shear
   speed and time step, and the wall time they take at each measured rate (consolidation
   not included: on the quick cases it took 20-40 % of the shear's steps).
Prints one JSON line.
"""
import argparse
import json
import time
from pathlib import Path

HERE = Path(__file__).parent


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--arch", default="cuda")
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    from tidem.engine import backend
    used = backend.init(args.arch)
    import taichi as ti

    from suite import packing_file
    from geometry.cloud import random_cloud
    from geometry.sample import Sample
    from tidem.bench import run_bench
    from tidem.case import load_case
    from tidem.protocol.direct_shear import DirectShearTest
    dense = run_bench(str(packing_file(100_000, HERE / "data")), steps=args.steps, warmup=3000, arch=used)
    case = load_case(HERE.parent / "cases" / "soil-paper.toml")
    box, soil = case.box, case.soil
    cloud = random_cloud((0, 0, 0), (box.length, box.width, box.height), (soil.radius_min, soil.radius_max),
                         seed=case.test.seed, solid_volume=0.35 * box.length * box.width * box.height)
    test = DirectShearTest(case, Sample(cloud, [], {}), 13.9e3)
    sim = test.sim
    sim.run(20)
    ti.sync()
    start = time.perf_counter()
    sim.run(args.steps)
    ti.sync()
    per_step = (time.perf_counter() - start) / args.steps
    shear_steps = 0.25 * box.length / (test.shear_speed * sim.dt)
    print(json.dumps({
        "arch": used, "dense_100k": dense,
        "paper_soil_apparatus": {"n_particles": sim.n, "seconds_per_step": per_step,
                                 "particle_steps_per_s": sim.n * args.steps / (per_step * args.steps),
                                 "dt": sim.dt, "shear_speed": test.shear_speed},
        "paper_test_shear_steps": shear_steps,
        "paper_test_shear_hours_at_apparatus_rate": shear_steps * per_step / 3600,
        "paper_test_shear_hours_at_dense_rate": shear_steps * sim.n / dense["particle_steps_per_s"] / 3600,
    }))


if __name__ == "__main__":
    main()
