"""The `tidem bench` scene in YADE, for a same-packing ratio.

Run: yade -jTHREADS -n -x benchmarks/yade_bench.py PACKING STEPS [WARMUP] [WINDOWS]
Prints one JSON line with the same keys as `python -m tidem bench --json` (WINDOWS
consecutive windows of STEPS steps, default 1; the median window counts).
The scene: facet box at the packing's bounds (shear box material of Table 1),
CohFrictMat with Table 1's soil values, no cohesion, no moments, gravity,
damping 0.2, dt = 0.3 x PWaveTimeStep, WARMUP warm-up steps (default 20), then STEPS timed.
"""
import json
import math
import statistics
import sys
import time

from yade import O, geom, pack, utils
from yade.wrapper import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, CohFrictMat, ForceResetter, InsertionSortCollider,
                          InteractionLoop, Ig2_Facet_Sphere_ScGeom6D, Ig2_Sphere_Sphere_ScGeom6D,
                          Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
                          NewtonIntegrator)

packing_file, steps = sys.argv[1], int(sys.argv[2])
warmup = int(sys.argv[3]) if len(sys.argv) > 3 else 20
windows = int(sys.argv[4]) if len(sys.argv) > 4 else 1
soil = O.materials.append(CohFrictMat(young=40e6, poisson=0.05, frictionAngle=math.radians(18), density=2350,
                                      isCohesive=False, momentRotationLaw=False))
wall = O.materials.append(CohFrictMat(young=6e9, poisson=0.1, frictionAngle=math.radians(8), density=7800,
                                      isCohesive=False, momentRotationLaw=False))
sp = pack.SpherePack()
sp.load(packing_file)
lower, upper = sp.aabb()
sp.toSimulation(material=soil)
center = [(a + b) / 2 for a, b in zip(lower, upper)]
half = [(b - a) / 2 for a, b in zip(lower, upper)]
O.bodies.append(geom.facetBox(center, half, wallMask=63, material=wall))
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Facet_Sphere_ScGeom6D()],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=0.2, gravity=(0, 0, -9.81)),
]
O.dt = 0.3 * utils.PWaveTimeStep()
O.run(warmup, True)
contacts_before = O.interactions.countReal()
times = []
for _ in range(windows):
    start = time.perf_counter()
    O.run(steps, True)
    times.append(time.perf_counter() - start)
seconds = statistics.median(times)
n = len(sp)
print(json.dumps({"engine": "yade", "n_particles": n, "steps": steps, "seconds": seconds,
                  "particle_steps_per_s": n * steps / seconds,
                  "window_particle_steps_per_s": [n * steps / t for t in times], "contacts": O.interactions.countReal(),
                  "contacts_before": contacts_before, "warmup_steps": warmup,
                  "dt": O.dt, "threads": O.numThreads}))
