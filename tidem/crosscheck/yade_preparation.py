"""YADE's own preparation of a dense specimen in the direct shear box:
`yade -jN -n -x yade_preparation.py SPEC.json OUT_DIR` (SPEC.json written by
tidem/crosscheck/preparation.py).

Not tidem's growth in a closed box: a loose cloud (random sequential addition, from the
spec's seed) falls under gravity into the box [0, L] x [0, W] (YADE's infinite walls,
frictionless), the spheres frictionless, and a top plate comes down on it under a servo
until it holds the preparation stress and the packing is nearly at rest (a frictionless
packing creeps: deposit_unbalanced_max): the densest packing that deposition makes. The
spheres' friction is then raised to settle_friction_deg and the packing settles under the
plate until it is at rest (unbalanced_max). Writes OUT_DIR/sample.txt (x y z r, YADE's sphere format) and
OUT_DIR/preparation.json: the plate's height (m), the void ratio under it, the steps and
seconds.
"""
import json
import math
import os
import sys
import time

import numpy as np
from yade import O, utils
from yade.wrapper import (Bo1_Sphere_Aabb, Bo1_Wall_Aabb, ForceResetter, FrictMat, Ig2_Sphere_Sphere_ScGeom,
                          Ig2_Wall_Sphere_ScGeom, InsertionSortCollider, InteractionLoop,
                          Ip2_FrictMat_FrictMat_FrictPhys, Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator,
                          PyRunner)

spec = json.load(open(sys.argv[1]))
out_dir = sys.argv[2]
L, W, H = spec["length"], spec["width"], spec["height"]


def cloud(rng, count, r_min, r_max, height):
    """count spheres, radii uniform in [r_min, r_max], placed at random without overlap in
    [0, L] x [0, W] x [0, height] (random sequential addition on a cell grid)."""
    radii = np.sort(rng.uniform(r_min, r_max, count))[::-1]
    cell = 2 * r_max
    grid = {}
    centers = []
    for r in radii:
        for _ in range(10_000):
            c = rng.uniform([r, r, r], [L - r, W - r, height - r])
            key = tuple((c // cell).astype(int))
            near = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                    for j in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ())]
            if all(np.linalg.norm(c - centers[j][0]) >= r + centers[j][1] for j in near):
                grid.setdefault(key, []).append(len(centers))
                centers.append((c, r))
                break
        else:
            raise RuntimeError("the cloud has no room: raise the cloud height")
    return centers


rng = np.random.default_rng(spec["seed"])
mean_volume = 4 / 3 * math.pi * (spec["radius_max"] ** 4 - spec["radius_min"] ** 4) / (
    4 * (spec["radius_max"] - spec["radius_min"]))
count = int(round(L * W * H / (1 + spec["void_ratio_guess"]) / mean_volume))
cloud_height = count * mean_volume / (spec["cloud_solid_fraction"] * L * W)

O.reset()
soil = O.materials.append(FrictMat(young=spec["young"], poisson=spec["poisson"], frictionAngle=0.0,
                                   density=spec["density"]))
wall_mat = O.materials.append(FrictMat(young=spec["wall_young"], poisson=spec["wall_poisson"], frictionAngle=0.0,
                                       density=1000.0))
for position, axis, sense in ((0, 0, 1), (L, 0, -1), (0, 1, 1), (W, 1, -1), (0, 2, 1)):
    O.bodies.append(utils.wall(position, axis=axis, sense=sense, material=wall_mat))
plate = O.bodies.append(utils.wall(cloud_height + 2 * spec["radius_max"], axis=2, sense=-1, material=wall_mat))
for c, r in cloud(rng, count, spec["radius_min"], spec["radius_max"], cloud_height):
    O.bodies.append(utils.sphere(tuple(c), r, material=soil))
O.engines = [ForceResetter(),
             InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                             [Law2_ScGeom_FrictPhys_CundallStrack()]),
             NewtonIntegrator(damping=spec["damping"], gravity=(0, 0, -9.81))]
O.dt = spec["timestep_safety"] * utils.PWaveTimeStep()
target = spec["stress"] * L * W
started = time.time()


def servo():
    """The plate's speed each step: down at plate_speed until it touches, then a third of the
    stiffness-scaled step to the target force (YADE's stress controllers do alike)."""
    force = O.forces.f(plate, sync=True)[2]  # the spheres push the plate up (+z)
    stiffness = sum(i.phys.kn for i in O.interactions.withBody(plate) if i.isReal)
    step = spec["plate_speed"] * O.dt if stiffness == 0 else 0.3 * (target - force) / stiffness
    speed = max(-spec["plate_speed"], min(spec["plate_speed"], step / O.dt))
    O.bodies[plate].state.vel = (0, 0, -speed)


O.engines = O.engines[:-1] + [PyRunner(command="servo()", iterPeriod=1), O.engines[-1]]


def settle(max_steps, unbalanced_max):
    """Run until the unbalanced force is below unbalanced_max and the plate within 2 % of the
    target force; the steps taken."""
    steps = 0
    while steps < max_steps:
        O.run(1000, True)
        steps += 1000
        error = O.forces.f(plate, sync=True)[2] / target - 1.0
        ratio = utils.unbalancedForce()
        if steps % 20_000 == 0:
            print(f"step {O.iter}: plate at {O.bodies[plate].state.pos[2]:.5f} m, force error {error:+.3f}, "
                  f"unbalanced force {ratio:.3f}", flush=True)
        if abs(error) < 0.02 and ratio < unbalanced_max:
            return steps
    raise RuntimeError(f"the deposit did not come to rest under the plate in {max_steps} steps "
                       f"(unbalanced force {utils.unbalancedForce():.2e}, plate force error {error:.2e})")


compaction_steps = settle(spec["max_steps"], spec["deposit_unbalanced_max"])
friction = math.tan(math.radians(spec["settle_friction_deg"]))
O.materials[soil].frictionAngle = math.radians(spec["settle_friction_deg"])
for i in O.interactions:
    if i.isReal and min(i.id1, i.id2) > plate:  # sphere-sphere; the walls stay frictionless
        i.phys.tangensOfFrictionAngle = friction
settle_steps = settle(spec["max_steps"], spec["unbalanced_max"])
spheres = [b for b in O.bodies if b.id > plate]
top = O.bodies[plate].state.pos[2]
solid = sum(4 / 3 * math.pi * b.shape.radius ** 3 for b in spheres)
os.makedirs(out_dir, exist_ok=True)
with open(os.path.join(out_dir, "sample.txt"), "w") as fh:
    fh.write(f"# {count} spheres: YADE's deposition under a plate at {spec['stress']:g} Pa, seed {spec['seed']}\n")
    for b in spheres:
        p = b.state.pos
        fh.write(f"{p[0]!r} {p[1]!r} {p[2]!r} {b.shape.radius!r}\n")
with open(os.path.join(out_dir, "preparation.json"), "w") as fh:
    json.dump({"spheres": len(spheres), "plate_height": top, "void_ratio": L * W * top / solid - 1,
               "highest_top": max(b.state.pos[2] + b.shape.radius for b in spheres),
               "compaction_steps": compaction_steps, "settle_steps": settle_steps, "dt": O.dt,
               "seconds": time.time() - started, "threads": O.numThreads}, fh)
