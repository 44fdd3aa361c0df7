"""Build a settled dense packing for `tidem bench`: python benchmarks/make_packing.py N OUT.

Soil radii of the paper (d 0.6-1.8 cm), gravity deposition with the Table 1 soil in a
square box whose footprint grows with N, so every bed has the height of the 1,000-sphere
bed (about as high as it is wide): the same settled structure, the same contacts per
sphere and the same fall at every size.
"""
import sys

import numpy as np

from geometry.cloud import random_cloud
from geometry.deposition import settle
from tidem.engine.bench import BENCH_SOIL
from tidem.io.packing import write_packing

BASE_SPHERES = 1000  # the bed of this many spheres is as high as it is wide


def main(n: int, out: str, seed: int = 1) -> None:
    r_min, r_max = 0.003, 0.009
    mean_volume = 4 / 3 * np.pi * np.mean(np.random.default_rng(0).uniform(r_min, r_max, 100000) ** 3)
    bed_height = (BASE_SPHERES * mean_volume / 0.6) ** (1 / 3)
    width = (n * mean_volume / 0.6 / bed_height) ** 0.5
    height = 2.5 * bed_height  # room for the loose cloud
    cloud = random_cloud((0, 0, 0), (width, width, height), (r_min, r_max), n, seed=seed)
    if len(cloud) < n:
        raise SystemExit(f"only {len(cloud)} of {n} spheres fit in the cloud box")
    packing, report = settle(cloud, (0, 0, 0), (width, width, height), BENCH_SOIL, energy_ratio=1e-5,
                             progress=lambda s, r: print(f"step {s}: kinetic/weight ratio {r:.2e}", flush=True))
    write_packing(out, packing.in_cell_order())
    print(report)


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2])
