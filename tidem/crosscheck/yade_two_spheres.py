"""YADE side of the elementary cross-check: run with `yade -n -x yade_two_spheres.py SCENE.json`.

Body 0 (a fixed sphere, or a fixed facet when the scene has "facet" vertices) and
sphere 1 moved kinematically (blocked DOFs with a prescribed velocity and angular
velocity); CohFrictMat with the incremental moment law on every contact. Prints one
JSON line per step with the contact's normal force, shear force, bending and
twisting moments (YADE's sign conventions).
"""
import json
import math
import sys

from yade import O, utils
from yade.wrapper import (Bo1_Facet_Aabb, Bo1_Sphere_Aabb, CohFrictMat, ForceResetter, InsertionSortCollider,
                          InteractionLoop, Ig2_Facet_Sphere_ScGeom6D, Ig2_Sphere_Sphere_ScGeom6D,
                          Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
                          NewtonIntegrator)

scene = json.load(open(sys.argv[1]))
m = scene["material"]
mat = O.materials.append(CohFrictMat(
    young=m["young"], poisson=m["poisson"], frictionAngle=math.radians(m["friction_deg"]), density=m["density"],
    isCohesive=m["is_cohesive"], normalCohesion=m["normal_cohesion"], shearCohesion=m["shear_cohesion"],
    momentRotationLaw=m["moment_law"], alphaKr=m["alpha_kr"], alphaKtw=m["alpha_ktw"],
    etaRoll=m["eta_roll"], etaTwist=m["eta_twist"], fragile=m["fragile"]))
r = scene["radius"]
if scene.get("facet"):
    a = O.bodies.append(utils.facet([tuple(v) for v in scene["facet"]], material=mat))
else:
    a = O.bodies.append(utils.sphere((0, 0, 0), r, material=mat))
b = O.bodies.append(utils.sphere(tuple(scene["position"]), r, material=mat))
for body in (O.bodies[a], O.bodies[b]):
    body.state.blockedDOFs = "xyzXYZ"
O.bodies[b].state.vel = tuple(scene["velocity"])
O.bodies[b].state.angVel = tuple(scene["angular_velocity"])
ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=scene["bond_now"])
law = Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True, always_use_moment_law=True)
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Facet_Sphere_ScGeom6D()], [ip2], [law]),
             NewtonIntegrator(damping=0.0)]
O.dt = scene["dt"]
for step in range(scene["steps"]):
    O.step()
    i = O.interactions[a, b] if O.interactions.has(a, b) else None
    if i is None or not i.isReal:
        print(json.dumps({"step": step, "contact": False}))
        continue
    n = i.geom.normal
    print(json.dumps({"step": step, "contact": True, "normal_force": float(i.phys.normalForce.dot(n)),
                      "shear_force": list(i.phys.shearForce), "bending_moment": list(i.phys.moment_bending),
                      "twisting_moment": float(i.phys.moment_twist.dot(n)),
                      "bonded": not i.phys.cohesionBroken}))
