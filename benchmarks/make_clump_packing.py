"""Packings for the clump cost comparison: python benchmarks/make_clump_packing.py OUT_CLUMPS OUT_FREE.

50 clumps of 100 touching members (5 x 5 x 4 lattices, r = 5 mm) on a 5 x 5 x 2 grid
with 2 mm gaps; the second file holds the same spheres as free spheres.
"""
import sys

import numpy as np

from tidem.io.packing import Packing, write_packing


def main(out_clumps: str, out_free: str) -> None:
    r = 0.005
    member = np.array([[i, j, k] for i in range(5) for j in range(5) for k in range(4)], float) * 2 * r
    pitch = member.max(0) + 2 * r + 0.002
    centers, clumps = [], []
    cid = 0
    for i in range(5):
        for j in range(5):
            for k in range(2):
                centers.append(member + pitch * [i, j, k] + r)
                clumps.append(np.full(len(member), cid))
                cid += 1
    centers = np.concatenate(centers)
    clumps = np.concatenate(clumps)
    write_packing(out_clumps, Packing(centers, np.full(len(centers), r), clumps))
    write_packing(out_free, Packing(centers, np.full(len(centers), r), None))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
