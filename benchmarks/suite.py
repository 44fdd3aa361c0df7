"""The benchmark suite of issue 11: tidem and YADE on the same settled dense packings, the
direct shear step of the quick cases, the Voronoi and render steps; a table, a JSON file
and the scaling figure.

    python benchmarks/suite.py [--sizes 1000 10000 100000] [--steps 200] [--threads 2]
                               [--yade yade] [--arch cpu] [--out benchmarks/results]

Packings (benchmarks/data/, built once): a settled bed of 1,000 spheres (make_packing.py,
d 0.6-1.8 cm, gravity deposition) and, for larger N, tiles of that bed side by side (a 1 mm
gap between tiles, so nothing overlaps): the same dense, settled structure at every size,
which is what a per-particle cost comparison needs, without settling 100,000 spheres; every file lists its
spheres in cell order (Packing.in_cell_order), for both engines. Each scene runs in its own process:
`python -m tidem bench --phases` and `yade -jT -n -x benchmarks/yade_bench.py`, same
packing, same steps, same threads.
"""
import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
TILE_BASE = 1_000


def packing_file(n: int, data: Path) -> Path:
    """benchmarks/data/packing_<n>.txt: the settled TILE_BASE bed, or tiles of it (n > TILE_BASE)."""
    from tidem.packing import Packing, read_packing, write_packing
    path = data / f"packing_{n}.txt"
    if path.exists():
        return path
    data.mkdir(parents=True, exist_ok=True)
    if n <= TILE_BASE:
        subprocess.run([sys.executable, str(HERE / "make_packing.py"), str(n), str(path)], check=True)
        write_packing(path, read_packing(path).in_cell_order())
        return path
    if n % TILE_BASE:
        raise SystemExit(f"--sizes {n}: larger packings are whole tiles of {TILE_BASE} spheres")
    base = read_packing(packing_file(TILE_BASE, data))
    tiles = math.ceil(n / len(base))
    nx = math.ceil(math.sqrt(tiles))
    ny = math.ceil(tiles / nx)
    lower, upper = base.bounds()
    size = upper - lower + 1e-3
    centers = [base.centers + np.array([ix * size[0], iy * size[1], 0.0]) for ix in range(nx) for iy in range(ny)]
    centers = np.concatenate(centers[:tiles])
    write_packing(path, Packing(centers, np.tile(base.radii, tiles), np.full(len(centers), -1)).in_cell_order())
    return path


def last_json(text: str) -> dict:
    return json.loads([line for line in text.splitlines() if line.startswith("{")][-1])


def tidem_bench(path: Path, steps: int, threads: int, arch: str) -> dict:
    out = subprocess.run([sys.executable, "-m", "tidem", "bench", "--packing", str(path), "--steps", str(steps),
                          "--arch", arch, "--threads", str(threads), "--phases", "--json"],
                         capture_output=True, text=True, check=True)
    return last_json(out.stdout)


def yade_bench(path: Path, steps: int, threads: int, yade: str) -> dict | None:
    try:
        out = subprocess.run([yade, f"-j{threads}", "-n", "-x", str(HERE / "yade_bench.py"), str(path), str(steps)],
                             capture_output=True, text=True, check=True)
    except (FileNotFoundError, subprocess.CalledProcessError) as err:
        print(f"YADE not run: {err}", file=sys.stderr)
        return None
    return last_json(out.stdout)


def shear_step(case: str | None, threads: int, arch: str) -> dict:
    command = [sys.executable, str(HERE / "shear_step.py"), "--arch", arch, "--threads", str(threads)]
    out = subprocess.run(command + ([case] if case else []), capture_output=True, text=True, check=True)
    return last_json(out.stdout)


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
    ax.set_title("settled dense packings, same threads")
    ax.legend()
    fig.savefig(path, dpi=120, bbox_inches="tight")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--arch", default="cpu")
    parser.add_argument("--yade", default="yade")
    parser.add_argument("--cases", nargs="*", default=[None, str(HERE.parent / "cases" / "srm-quick.toml")],
                        help="cases whose shear step is timed (default: the embedded soil-quick and srm-quick)")
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in args.sizes:
        path = packing_file(n, HERE / "data")
        t = tidem_bench(path, args.steps, args.threads, args.arch)
        y = yade_bench(path, args.steps, args.threads, args.yade)
        rows.append({"scene": f"settled packing {n}", "n_particles": t["n_particles"], "tidem": t, "yade": y,
                     "ratio": t["particle_steps_per_s"] / y["particle_steps_per_s"] if y else None})
        print(f"{t['n_particles']:>8} spheres: tidem {t['particle_steps_per_s']:.3g} particle-steps/s"
              + (f", YADE {y['particle_steps_per_s']:.3g}, ratio {rows[-1]['ratio']:.2f}" if y else ""), flush=True)
    shear = [shear_step(case, args.threads, args.arch) for case in args.cases]
    cost = [1.0 / r["tidem"]["particle_steps_per_s"] for r in rows]
    report = {"packings": rows, "shear_steps": shear, "threads": args.threads, "arch": args.arch,
              "cost_per_particle_step_max_over_min": max(cost) / min(cost)}
    (out / "suite.json").write_text(json.dumps(report, indent=2))
    scaling_figure(rows, out / "scaling.png")
    lines = ["| scene | N | tidem particle-steps/s | YADE particle-steps/s | ratio |", "|---|---|---|---|---|"]
    for r in rows:
        y = r["yade"]["particle_steps_per_s"] if r["yade"] else None
        lines.append(f"| {r['scene']} | {r['n_particles']:,} | {r['tidem']['particle_steps_per_s']:.3g} | "
                     + (f"{y:.3g} | {r['ratio']:.2f} |" if y else "- | - |"))
    for s in shear:
        lines.append(f"| direct shear step, {s['case']} ({s['clumps']} clumps) | {s['n_particles']:,} | "
                     f"{s['particle_steps_per_s']:.3g} | - | - |")
    (out / "suite.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"cost per particle-step, largest over smallest: {report['cost_per_particle_step_max_over_min']:.2f}")


if __name__ == "__main__":
    main()
