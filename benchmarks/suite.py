"""The benchmark suite: the whole direct shear test in tidem and YADE on the same sample, tidem
and YADE on the same settled packings, the direct shear step of the quick cases, the Voronoi and
render steps; a table, a JSON file and the scaling figure.

    python benchmarks/suite.py [--shear-boxes 0.2 0.28 0.516] [--shear-strain 0.25]
                               [--scenes compact shuffled beds] [--sizes 1000 10000 100000] [--steps 200]
                               [--warmup 3000] [--windows 5] [--threads 2] [--yade yade] [--arch cpu]
                               [--out benchmarks/results]

The direct shear test (the headline, what a user runs): the embedded soil-quick case (r 8-16 mm)
in cubic boxes of --shear-boxes metres (about 600, 1,600 and 10,000 spheres), at its first normal
stress, consolidated and sheared to --shear-strain in both engines on the same sample
(benchmarks/shear_test.py, the scene of `tidem crosscheck yade`); the whole test's seconds and
the shear phase's particle-steps/s.

Scenes: "compact" (the headline, a user's kind of sample): a block of spheres, r 3.9-7.2 mm,
placed by random sequential addition in a cube (geometry.cloud.random_cloud: largest first,
so the file lists them in no spatial order), settled under a strong gravity and relaxed at
1 g, in the order the generator wrote them; "shuffled": the same packing, its lines shuffled; "beds" (a
secondary row, flattering to tidem): flat deposited beds listed in cell order.

Packings (benchmarks/data/, built once): beds deposited under gravity (make_packing.py,
d 0.6-1.8 cm, Table 1 soil) of up to DEPOSIT_MAX spheres, all of the same height, so the
same settled structure at every size; a larger N is tiles of the DEPOSIT_MAX bed laid edge
to edge (spheres that touched a side wall now touch the next tile's at most at a point),
then settled in the bench scene for TILE_SETTLE_STEPS steps, as the tiles lean into their
seams (this spares depositing 100,000 spheres: about an hour here). Every file lists its
spheres in cell order (Packing.in_cell_order), for both engines.

A reloaded packing has lost its contacts' tangential forces, so the bed first rearranges
(the 1,000-sphere bed's contacts per sphere fall from 2.1 to 1.1 in 200 steps and are back
at 2.0 after 3,000): both engines time their steps after `--warmup` steps, and each reports
its contacts before and after the timed windows. Each engine times `--windows`
consecutive windows and the median counts (single 200-step windows on this shared VM
varied by 20 % for tidem and 60 % for YADE at 1,000 spheres). Each scene runs in its own
process: `python -m tidem bench --phases` and `yade -jT -n -x benchmarks/yade_bench.py`,
same packing, same warm-up, same windows, same threads.
"""
import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from tidem.io.stamp import measured

HERE = Path(__file__).parent
DEPOSIT_MAX = 10_000
TILE_SETTLE_STEPS = 20_000
COMPACT_RADII = (0.0039, 0.0072)  # m
COMPACT_CLOUD_FRACTION = 0.28  # solid fraction of the cube the cloud is placed in (random addition jams near 0.3)
COMPACT_GRAVITY = 20.0  # x g while the cloud settles, so that it settles in COMPACT_SETTLE_STEPS
COMPACT_SETTLE_STEPS = 15_000
COMPACT_RELAX_STEPS = 10_000  # then at 1 g, so that the block springs back from its 20 g overlaps


def compact_file(n: int, data: Path, shuffled: bool) -> Path:
    """benchmarks/data/compact_<n>[_shuffled].txt: the compact block of n spheres in the order
    the generator wrote them, or the same lines shuffled (seed 0)."""
    from geometry.cloud import random_cloud
    from tidem.io.packing import Packing, read_packing, write_packing
    path = data / f"compact_{n}{'_shuffled' if shuffled else ''}.txt"
    if path.exists():
        return path
    data.mkdir(parents=True, exist_ok=True)
    if shuffled:
        packing = read_packing(compact_file(n, data, False))
        keep = np.random.default_rng(0).permutation(len(packing))
        write_packing(path, Packing(packing.centers[keep], packing.radii[keep], packing.clumps[keep]))
        return path
    r_min, r_max = COMPACT_RADII
    mean_volume = math.pi * (r_max ** 4 - r_min ** 4) / (3 * (r_max - r_min))  # of r uniform in [r_min, r_max]
    side = (n * mean_volume / COMPACT_CLOUD_FRACTION) ** (1 / 3)
    cloud = random_cloud((0, 0, 0), (side, side, side), COMPACT_RADII, n, seed=1)
    settled = settled_in_bench_scene(cloud, COMPACT_SETTLE_STEPS, gravity_factor=COMPACT_GRAVITY)
    write_packing(path, settled_in_bench_scene(settled, COMPACT_RELAX_STEPS))
    return path


def packing_file(n: int, data: Path) -> Path:
    """benchmarks/data/bed_<n>.txt: a deposited bed (n <= DEPOSIT_MAX) or tiles of the
    DEPOSIT_MAX bed in a grid of nx x ny = n / DEPOSIT_MAX tiles, nx the largest divisor up
    to its square root (no empty places)."""
    from tidem.io.packing import Packing, read_packing, write_packing
    path = data / f"bed_{n}.txt"
    if path.exists():
        return path
    data.mkdir(parents=True, exist_ok=True)
    if n <= DEPOSIT_MAX:
        subprocess.run([sys.executable, str(HERE / "make_packing.py"), str(n), str(path)], check=True)
        return path
    if n % DEPOSIT_MAX:
        raise SystemExit(f"--sizes {n}: larger packings are whole tiles of {DEPOSIT_MAX} spheres")
    base = read_packing(packing_file(DEPOSIT_MAX, data))
    tiles = n // DEPOSIT_MAX
    nx = max(d for d in range(1, math.isqrt(tiles) + 1) if tiles % d == 0)
    lower, upper = base.bounds()
    size = upper - lower
    centers = np.concatenate([base.centers + np.array([ix * size[0], iy * size[1], 0.0])
                              for ix in range(nx) for iy in range(tiles // nx)])
    tiled = Packing(centers, np.tile(base.radii, tiles), np.full(len(centers), -1)).in_cell_order()
    write_packing(path, settled_in_bench_scene(tiled, TILE_SETTLE_STEPS).in_cell_order())
    return path


def settled_in_bench_scene(packing, steps: int, gravity_factor: float = 1.0):
    """The packing (in its own order) after `steps` steps of the `tidem bench` scene, gravity
    times gravity_factor."""
    from tidem.engine.bench import bench_scene
    from tidem.engine import Simulation
    scene = bench_scene(packing)
    scene.gravity = tuple(gravity_factor * g for g in scene.gravity)
    sim = Simulation(scene)
    sim.run(steps)
    print(f"settled {sim.n} spheres for {steps} steps: {len(sim.contacts()['id1']) / sim.n:.2f} contacts per sphere",
          flush=True)
    return sim.packing()


def last_json(text: str) -> dict:
    return json.loads([line for line in text.splitlines() if line.startswith("{")][-1])


def tidem_bench(path: Path, steps: int, warmup: int, windows: int, threads: int, arch: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "tidem", "bench", "--packing", str(path), "--steps", str(steps),
                          "--warmup", str(warmup), "--windows", str(windows), "--arch", arch, "--threads",
                          str(threads), "--phases", "--json"],
                         capture_output=True, text=True, check=True)
    return last_json(out.stdout)


def yade_bench(path: Path, steps: int, warmup: int, windows: int, threads: int, yade: str) -> dict | None:
    try:
        out = subprocess.run([yade, f"-j{threads}", "-n", "-x", str(HERE / "yade_bench.py"), str(path), str(steps),
                              str(warmup), str(windows)], capture_output=True, text=True, check=True)
    except (FileNotFoundError, subprocess.CalledProcessError) as err:
        print(f"YADE not run: {err}", file=sys.stderr)
        return None
    return last_json(out.stdout)


def shear_step(case: str | None, threads: int, arch: str) -> dict:
    command = [sys.executable, str(HERE / "shear_step.py"), "--arch", arch, "--threads", str(threads)]
    out = subprocess.run(command + ([case] if case else []), capture_output=True, text=True, check=True)
    return last_json(out.stdout)


def shear_test(box: float, strain: float, threads: int, yade: str) -> dict:
    """The direct shear test of the soil-quick case in a cube of `box` metres (shear_test.py):
    tidem into an empty kernel cache and YADE, then tidem again from the kernels the first run
    cached (a user's second run of the sample), in a fresh process."""
    command = [sys.executable, str(HERE / "shear_test.py"), "--set", f"box.length={box}", f"box.width={box}",
               f"box.height={box}", "--strain", str(strain), "--threads", str(threads), "--yade", yade]
    with tempfile.TemporaryDirectory() as kernels:
        run = command + ["--kernels", kernels]
        row = last_json(subprocess.run(run, capture_output=True, text=True, check=True).stdout)
        warm = last_json(subprocess.run(run + ["--skip-yade"], capture_output=True, text=True, check=True).stdout)
    row["tidem_cached_kernels"] = warm["tidem"]
    row["test_ratio_cached_kernels"] = row["yade"]["seconds"] / warm["tidem"]["seconds"]
    return row


def scaling_figure(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4))
    n = [r["n_particles"] for r in rows]
    ax.loglog(n, [1e9 / r["tidem"]["particle_steps_per_s"] for r in rows], "o-", label="tidem")
    if all(r["yade"] for r in rows):
        ax.loglog(n, [1e9 / r["yade"]["particle_steps_per_s"] for r in rows], "s--", label="YADE 2023.02a")
    ax.set_xlabel("spheres")
    ax.set_ylabel("ns per particle-step")
    ax.set_title("settled compact packings in generator order, same threads")
    ax.legend()
    fig.savefig(path, dpi=120, bbox_inches="tight")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--shear-boxes", type=float, nargs="*", default=[0.2, 0.28, 0.516],
                        help="cube sides (m) of the soil-quick direct shear tests timed in both engines")
    parser.add_argument("--shear-strain", type=float, default=0.25, help="their end shear strain")
    parser.add_argument("--scenes", nargs="*", choices=["compact", "shuffled", "beds"],
                        default=["compact", "shuffled", "beds"])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=3000, help="untimed steps after loading (both engines)")
    parser.add_argument("--windows", type=int, default=5, help="timed windows per engine; the median counts")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--arch", default="cpu")
    parser.add_argument("--yade", default="yade")
    parser.add_argument("--cases", nargs="*", default=[None, str(HERE.parent / "cases" / "srm-quick.toml")],
                        help="cases whose shear step is timed (default: the embedded soil-quick and srm-quick)")
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    previous = json.loads((out / "suite.json").read_text()) if (out / "suite.json").exists() else {}
    report = dict(previous)
    if args.shear_boxes:
        report["shear_tests"] = shear_tests(args)
    if args.scenes:
        report.update(packings_part(args, out))
    (out / "suite.json").write_text(json.dumps(report, indent=2))
    print("tables: python docs/tables.py")


def shear_tests(args) -> dict:
    """The suite's direct shear tests, with their own date."""
    rows = []
    for box in args.shear_boxes:
        rows.append(shear_test(box, args.shear_strain, args.threads, args.yade))
        t = rows[-1]
        print(f"direct shear test, {t['n_particles']:,} spheres: tidem {t['tidem']['seconds']:.0f} s, YADE "
              f"{t['yade']['seconds']:.0f} s ({t['test_ratio']:.2f}x; from cached kernels "
              f"{t['tidem_cached_kernels']['seconds']:.0f} s, {t['test_ratio_cached_kernels']:.2f}x); "
              f"shear phase {t['shear_ratio']:.2f}x", flush=True)
    return {"measured": measured(), "threads": args.threads, "rows": rows}


def packings_part(args, out: Path) -> dict:
    """The packings' rows, the quick cases' shear steps and the scaling figure."""
    rows = []
    for scene in args.scenes:
        for n in args.sizes:
            if scene == "beds":
                path = packing_file(n, HERE / "data")
                name = "flat deposited bed, cell order" if n <= DEPOSIT_MAX else "tiled flat beds, cell order"
            else:
                path = compact_file(n, HERE / "data", shuffled=scene == "shuffled")
                name = "compact block, generator order" if scene == "compact" else "compact block, shuffled"
            t = tidem_bench(path, args.steps, args.warmup, args.windows, args.threads, args.arch)
            y = yade_bench(path, args.steps, args.warmup, args.windows, args.threads, args.yade)
            rows.append({"scene": name, "n_particles": t["n_particles"], "tidem": t, "yade": y,
                         "ratio": t["particle_steps_per_s"] / y["particle_steps_per_s"] if y else None})
            print(f"{name}, {t['n_particles']:>8} spheres: tidem {t['particle_steps_per_s']:.3g} particle-steps/s"
                  + (f", YADE {y['particle_steps_per_s']:.3g}, ratio {rows[-1]['ratio']:.2f}" if y else ""),
                  flush=True)
    shear = [shear_step(case, args.threads, args.arch) for case in args.cases]
    headline = [r for r in rows if r["scene"].startswith("compact block, generator")] or rows
    cost = [1.0 / r["tidem"]["particle_steps_per_s"] for r in headline]
    scaling_figure(headline, out / "scaling.png")
    print(f"cost per particle-step of the compact blocks in generator order, largest over smallest: "
          f"{max(cost) / min(cost):.2f}")
    return {"measured": measured(), "packings": rows, "shear_steps": shear, "threads": args.threads, "arch": args.arch,
            "warmup_steps": args.warmup, "windows": args.windows,
            "cost_per_particle_step_max_over_min": max(cost) / min(cost)}

if __name__ == "__main__":
    main()
