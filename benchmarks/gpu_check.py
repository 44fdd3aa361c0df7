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
4. Ensembles (tidem/engine/ensemble.py): the embedded quick case's sample at --members
   normal stresses from 10 to 40 kPa, its platens on their servos, as the members of one
   simulation, against one of them alone, --steps steps each: particle-steps/s of both.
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
    parser.add_argument("--members", type=int, default=16, help="ensemble members (part 4)")
    args = parser.parse_args()
    from tidem.engine import backend
    used = backend.init(args.arch)

    from suite import packing_file
    from geometry.cloud import random_cloud
    from geometry.sample import Sample
    from tidem.engine.bench import run_bench
    from tidem.case import load_case
    from tidem.protocol.direct_shear import DirectShearTest
    dense = run_bench(str(packing_file(100_000, HERE / "data")), steps=args.steps, warmup=3000, arch=used)
    case = load_case(HERE.parent / "cases" / "soil-paper.toml")
    box, soil = case.box, case.soil
    cloud = random_cloud((0, 0, 0), (box.length, box.width, box.height), (soil.radius_min, soil.radius_max),
                         seed=case.test.seed, solid_volume=0.35 * box.length * box.width * box.height)
    test = DirectShearTest(case, Sample(cloud, [], {}), 13.9e3)
    sim = test.sim
    per_step = seconds_per_step(sim, args.steps)
    shear_steps = 0.25 * box.length / (test.shear_speed * sim.dt)
    print(json.dumps({
        "arch": used, "dense_100k": dense,
        "paper_soil_apparatus": {"n_particles": sim.n, "seconds_per_step": per_step,
                                 "particle_steps_per_s": sim.n / per_step, "dt": sim.dt,
                                 "shear_speed": test.shear_speed},
        "paper_test_shear_steps": shear_steps,
        "paper_test_shear_hours_at_apparatus_rate": shear_steps * per_step / 3600,
        "paper_test_shear_hours_at_dense_rate": shear_steps * sim.n / dense["particle_steps_per_s"] / 3600,
        "ensemble": ensemble_rates(args.members, args.steps),
    }))


def seconds_per_step(sim, steps: int) -> float:
    """Wall seconds a step of `sim` takes over `steps` steps, after 20 steps of warm-up."""
    import taichi as ti
    sim.run(20)
    ti.sync()
    start = time.perf_counter()
    sim.run(steps)
    ti.sync()
    return (time.perf_counter() - start) / steps


def ensemble_rates(members: int, steps: int) -> dict:
    """Particle-steps/s of the quick case's sample, alone and as `members` members of one
    ensemble at normal stresses from 10 to 40 kPa, each platen on its servo."""
    import numpy as np

    from geometry.sample import cached_sample
    from tidem.case import load_case
    from tidem.protocol.direct_shear import DirectShearTest
    case = load_case(None)
    sample, _, _ = cached_sample(case)
    stresses = np.linspace(10e3, 40e3, members)
    alone = DirectShearTest(case, sample, stresses[0])
    sim, tests = DirectShearTest.ensemble(case, sample, stresses)
    rates = {}
    for name, simulation, servoed in (("alone", alone.sim, [alone]), ("ensemble", sim, tests)):
        for test in servoed:
            next(test.consolidation())  # the platen's servo on; the first chunk is not run
        rates[name] = simulation.n / seconds_per_step(simulation, steps)
    return {"members": members, "spheres_per_member": alone.sim.n, "alone_particle_steps_per_s": rates["alone"],
            "ensemble_particle_steps_per_s": rates["ensemble"], "ensemble_over_alone": rates["ensemble"] / rates["alone"]}


if __name__ == "__main__":
    main()
