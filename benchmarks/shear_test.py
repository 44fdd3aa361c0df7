"""Time the whole direct shear test of a case in tidem and in YADE on the same sample (the
scene of `python -m tidem crosscheck yade`): consolidation to one normal stress, then the
shear to the case's end strain, both engines with the same threads.

    python benchmarks/shear_test.py [CASE.toml] [--set box.length=0.28 ...] [--sigma KPA]
                                    [--strain 0.25] [--threads 2] [--yade yade] [--out DIR]
                                    [--kernels DIR] [--skip-yade]

The sample comes from the cache (built if absent, not timed: YADE is given it). tidem's
seconds include its kernels' compilation, as a user's run does: into an empty kernel cache on
a first run (--kernels: a new folder), from the cache a run of the same sample left there on
a second (the same folder again, with --skip-yade). YADE runs
tidem/crosscheck/yade_direct_shear.py, its servo a Python runner every step (as tidem's
servo acts every step). Per engine: the test's seconds, the shear phase's seconds and its
particle-steps/s (free spheres and clump members, the spheres both engines step); the
peaks, so that a reader sees the two ran the same test. Prints one JSON line.
"""
import argparse
import json
import os
import tempfile
import time
from pathlib import Path


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("case", nargs="?")
    parser.add_argument("--set", nargs="*", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--sigma", type=float, help="normal stress, kPa (default: the case's first)")
    parser.add_argument("--strain", type=float, help="shear strain at the end (default: the case's)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--yade", default="yade")
    parser.add_argument("--out", help="folder kept for the curves (default: a temporary one)")
    parser.add_argument("--kernels", help="Taichi kernel cache folder (TIDEM_KERNEL_CACHE; default: the user's)")
    parser.add_argument("--skip-yade", action="store_true", help="time tidem only")
    args = parser.parse_args()
    if args.kernels:
        os.environ["TIDEM_KERNEL_CACHE"] = args.kernels
    from tidem.engine import backend
    backend.init("cpu", threads=args.threads)
    import pandas as pd
    import taichi as ti

    from geometry.sample import cached_sample
    from tidem.case import case_data
    from tidem.crosscheck.direct_shear import run_yade
    from tidem.protocol.direct_shear import DirectShearTest, curve_summary
    from tidem.sweep.spec import RunSpec, parse_settings
    overrides = parse_settings(args.set)
    if args.strain is not None:
        overrides["test.shear_strain_end"] = args.strain
    case = RunSpec(case_data(args.case), overrides).case()
    sigma = args.sigma if args.sigma is not None else case.test.normal_stresses_kpa[0]
    sample, _, _ = cached_sample(case)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        (out / "tidem").mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        test = DirectShearTest(case, sample, sigma * 1e3)
        consolidation = test.consolidate()
        ti.sync()
        shear_started = time.perf_counter()
        steps0 = test.sim.step_count
        test.shear(out / "tidem" / "shear.csv")
        ti.sync()
        done = time.perf_counter()
        shear_steps = test.sim.step_count - steps0
        tidem = {"seconds": done - started, "shear_seconds": done - shear_started, "shear_steps": shear_steps,
                 "consolidation_steps": consolidation["steps"],
                 "particle_steps_per_s": test.sim.n * shear_steps / (done - shear_started),
                 "peak_shear_stress": curve_summary(pd.read_csv(out / "tidem" / "shear.csv"),
                                                    sigma * 1e3)["peak_shear_stress"]}
        if args.skip_yade:
            print(json.dumps({"n_particles": test.sim.n, "tidem": tidem}))
            return
        timing, _ = run_yade(case, sample, [test], out, args.yade, args.threads)
        yade_run = json.loads((out / "yade" / "timing.json").read_text())[0]
        yade_curve = pd.read_csv(out / "yade" / f"sigma_{sigma:g}" / "shear.csv")
        yade_curve["inertial_number"] = float("nan")
        yade = {"seconds": timing[sigma], "shear_seconds": yade_run["shear_seconds"],
                "shear_steps": yade_run["shear_steps"], "consolidation_steps": yade_run["consolidation_steps"],
                "particle_steps_per_s": test.sim.n * yade_run["shear_steps"] / yade_run["shear_seconds"],
                "peak_shear_stress": curve_summary(yade_curve, sigma * 1e3)["peak_shear_stress"]}
    print(json.dumps({"case": case.name, "n_particles": test.sim.n, "clumps": test.sim.n_clumps, "sigma_kpa": sigma,
                      "shear_strain_end": case.test.shear_strain_end, "settings": args.set, "threads": args.threads,
                      "tidem": tidem, "yade": yade, "test_ratio": yade["seconds"] / tidem["seconds"],
                      "shear_ratio": tidem["particle_steps_per_s"] / yade["particle_steps_per_s"]}))


if __name__ == "__main__":
    main()
