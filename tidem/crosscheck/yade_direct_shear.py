"""YADE side of the direct shear cross-check: `yade -jN -n -x yade_direct_shear.py SCENE.json OUT_DIR`.

SCENE.json (written by tidem/crosscheck/direct_shear.py) holds the sample file, the
materials of the case, the split box as named facet walls, gravity, damping, the
time step and the protocol: the platen servo (the PI law of tidem's _servo_walls,
run every step by a PyRunner between the contact forces and the integration),
consolidation to the stress tolerance and the unbalanced-force threshold, bonds
set at the end of consolidation, the shear at constant speed to the end strain; rock
blocks as clumps of their member spheres with tidem's block masses (the inertia scaled
by the same factor) and the soil-rock friction through a MatchMaker.
Writes OUT_DIR/sigma_<kPa>/shear.csv (tidem's columns), OUT_DIR/timing.json and
OUT_DIR/clumps.json (each clump's mass, kg, and principal inertia, kg m2).
"""
import json
import math
import os
import sys
import time

from yade import O, pack, utils
from yade.wrapper import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, CohFrictMat, ForceResetter, InsertionSortCollider,
                          InteractionLoop, Ig2_Facet_Sphere_ScGeom6D, Ig2_Sphere_Sphere_ScGeom6D,
                          Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
                          MatchMaker, NewtonIntegrator, PyRunner)

scene = json.load(open(sys.argv[1]))
out_dir = sys.argv[2]


def material(m):
    return CohFrictMat(young=m["young"], poisson=m["poisson"], frictionAngle=math.radians(m["friction_deg"]),
                       density=m["density"], isCohesive=m["is_cohesive"], normalCohesion=m["normal_cohesion"],
                       shearCohesion=m["shear_cohesion"], momentRotationLaw=m["moment_law"], alphaKr=m["alpha_kr"],
                       alphaKtw=m["alpha_ktw"], etaRoll=m["eta_roll"], etaTwist=m["eta_twist"], fragile=m["fragile"])


def build():
    """The scene in O: spheres of the sample, the rock clumps, the walls as fixed (kinematic)
    facets; returns the facet ids by wall name and the clumps' body ids."""
    O.reset()
    soil = O.materials.append(material(scene["soil"]))
    wall = O.materials.append(material(scene["wall"]))
    rock = O.materials.append(material(scene["rock"]))
    sp = pack.SpherePack()
    sp.load(scene["sample"])
    sp.toSimulation(material=soil)
    clumps = []
    for block in scene["clumps"]:
        members = [utils.sphere(tuple(m[:3]), m[3], material=rock) for m in block["members"]]
        clump, _ = O.bodies.appendClumped(members, discretization=0)  # mass and inertia summed over members
        state = O.bodies[clump].state
        scale = block["mass"] / state.mass
        state.mass = block["mass"]
        state.inertia = state.inertia * scale
        clumps.append(clump)
    walls = {}
    for name, triangles in scene["walls"].items():
        walls[name] = [O.bodies.append(utils.facet([tuple(v) for v in tri], material=wall, fixed=True))
                       for tri in triangles]
    return walls, clumps, (soil, rock)


class Servo:
    """tidem's PI platen servo: speed = g e / (k dt) + integral of h e / (k dt), capped."""

    def __init__(self, ids, target, cap, gain, integral_gain):
        self.ids, self.target, self.cap, self.gain, self.h = ids, target, cap, gain, integral_gain
        self.integral, self.horizontal = 0.0, 0.0

    def force(self):
        return sum(O.forces.f(i, True)[2] for i in self.ids)

    def __call__(self):
        stiffness = sum(i.phys.kn for b in self.ids for i in O.bodies[b].intrs() if i.isReal)
        error = self.force() - self.target
        speed = -self.cap
        if stiffness > 0:
            relative = error / (stiffness * O.dt)
            self.integral = min(max(self.integral + self.h * relative, -self.cap), self.cap)
            speed = min(max(self.gain * relative + self.integral, -self.cap), self.cap)
        else:
            self.integral = 0.0
        for b in self.ids:
            O.bodies[b].state.vel = (self.horizontal, 0.0, speed)


def total_force(walls, names, axis):
    return sum(O.forces.f(b, True)[axis] for n in names for b in walls[n])


def position(walls, name, axis):
    return O.bodies[walls[name][0]].state.pos[axis]


def run_one(test):
    walls, clumps, (soil, rock) = build()
    t = {**scene["test"], **test}
    sigma_kpa = t["sigma_kpa"]
    area = scene["box"]["length"] * scene["box"]["width"]
    servo = Servo(walls["platen"], sigma_kpa * 1e3 * area, t["servo_max_speed"], t["servo_gain"],
                  t["servo_integral_gain"])
    ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=False, setCohesionOnNewContacts=False)
    if clumps:  # the soil-rock pair's own friction; every other pair the smaller of the two (YADE's default)
        ip2.frictAngle = MatchMaker(matches=((soil, rock, math.radians(scene["interface_friction_deg"])),), algo="min")
    law = Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True, always_use_moment_law=True)
    O.engines = [ForceResetter(),
                 InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Facet_Sphere_ScGeom6D()], [ip2], [law]),
                 PyRunner(command="servo()", iterPeriod=1),
                 NewtonIntegrator(damping=t["damping"], gravity=tuple(scene["gravity"]))]
    globals()["servo"] = servo
    O.dt = t["dt"]
    start = time.time()
    steps = 0
    while steps < t["consolidation_max_steps"]:
        O.run(1000, True)
        steps += 1000
        error = abs(servo.force() / servo.target - 1.0)
        if error < t["consolidation_tolerance"] and utils.unbalancedForce() < t["unbalanced_force_max"]:
            break
    consolidation_steps = steps
    if t["cohesion_stage"] == "consolidated":
        ip2.setCohesionNow = True
        O.run(1, True)  # YADE bonds the existing contacts during the next step
    half = 0.5 * t["shear_speed"]
    servo.horizontal = half
    for name in scene["upper"]:
        if name != "platen":
            for b in walls[name]:
                O.bodies[b].state.vel = (half, 0.0, 0.0)
    for name in scene["lower"]:
        for b in walls[name]:
            O.bodies[b].state.vel = (-half, 0.0, 0.0)
    x0 = position(walls, "platen", 0) - position(walls, "floor", 0)
    z0 = position(walls, "platen", 2)
    rows, done = [], 0

    def row():
        shear_disp = position(walls, "platen", 0) - position(walls, "floor", 0) - x0
        rows.append([done, done * O.dt, shear_disp, shear_disp / scene["box"]["length"],
                     -total_force(walls, scene["upper"], 0) / area, servo.force() / area,
                     position(walls, "platen", 2) - z0, total_force(walls, scene["lower"], 0) / area])

    row()
    shear_start = time.time()
    while done < t["shear_steps"]:
        n = min(t["log_steps"], t["shear_steps"] - done)
        O.run(n, True)
        done += n
        row()
    folder = os.path.join(out_dir, "sigma_%g" % sigma_kpa)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "shear.csv"), "w") as fh:
        fh.write("step,time,shear_disp,shear_strain,shear_stress,normal_stress,normal_disp,shear_stress_lower\n")
        for r in rows:
            fh.write(",".join(repr(float(x)) for x in r) + "\n")
    if sigma_kpa == scene["tests"][0]["sigma_kpa"]:
        with open(os.path.join(out_dir, "clumps.json"), "w") as fh:
            json.dump([{"mass": O.bodies[c].state.mass, "inertia": list(O.bodies[c].state.inertia)} for c in clumps], fh)
    return {"sigma_kpa": sigma_kpa, "seconds": time.time() - start, "shear_seconds": time.time() - shear_start,
            "consolidation_steps": consolidation_steps,
            "shear_steps": t["shear_steps"], "threads": O.numThreads}


os.makedirs(out_dir, exist_ok=True)
timing = [run_one(test) for test in scene["tests"]]
with open(os.path.join(out_dir, "timing.json"), "w") as fh:
    json.dump(timing, fh)
