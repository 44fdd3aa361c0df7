"""From a case to the engine: the one place where a case's typed values (kPa, MPa, GPa,
degrees) become the engine's materials and scenes, in SI units.

* the materials of the test (Tables 1 and 2 by default) and of the sample's preparation
  (the preparation friction, no bonds, no rolling moments, frictionless walls);
* the direct shear scene of a case and a sample: the split box's walls and platen, the
  soil spheres and the rock blocks as clumps, the soil-rock interface;
* the force that crushes each rock block.
"""
from __future__ import annotations

import math

import numpy as np

from tidem.case import Case
from tidem.engine import Material, Scene
from tidem.protocol.shear_box import ShearBox


def soil_material(case: Case, friction_deg: float | None = None, cohesion: bool = True,
                  rolling: bool | None = None) -> Material:
    """The soil's CohFrictMat; friction_deg, cohesion and rolling override the case
    (sample preparation uses a lower friction and no bonds)."""
    s = case.soil
    c = s.cohesion_kpa * 1e3 if cohesion else 0.0
    return Material(name="soil", young=s.young_mpa * 1e6, poisson=s.poisson,
                    friction_deg=s.friction_deg if friction_deg is None else friction_deg, density=s.density,
                    normal_cohesion=c, shear_cohesion=c, is_cohesive=c > 0,
                    moment_law=s.rolling if rolling is None else rolling, alpha_kr=s.alpha_kr, eta_roll=s.eta_roll)


def rock_material(case: Case, friction_deg: float | None = None) -> Material:
    """The rock blocks' member spheres (Table 2): no cohesion, no moment law."""
    r = case.rock
    return Material(name="rock", young=r.young_mpa * 1e6, poisson=r.poisson,
                    friction_deg=r.friction_deg if friction_deg is None else friction_deg, density=r.density)


def wall_material(case: Case, friction_deg: float | None = None) -> Material:
    """The shear box walls (Table 1)."""
    w = case.wall
    return Material(name="shear_box", young=w.young_gpa * 1e9, poisson=w.poisson,
                    friction_deg=w.friction_deg if friction_deg is None else friction_deg, density=7800.0)


def preparation_materials(case: Case) -> tuple[Material, Material, Material]:
    """Soil, rock and wall materials of the sample's compaction: the preparation friction
    (rock no rougher than it), no cohesion, no rolling moments, frictionless walls."""
    prep = case.soil.preparation_friction_deg
    return (soil_material(case, prep, cohesion=False, rolling=False),
            rock_material(case, min(case.rock.friction_deg, prep)), wall_material(case, friction_deg=0.0))


def preparation_stress(case: Case) -> float:
    """The platen's stress during the sample's compaction (Pa)."""
    return case.soil.preparation_stress_kpa * 1e3


def crushing_forces(case: Case, block_volumes) -> np.ndarray:
    """Per block, the largest normal contact force it takes whole (N): crushing strength x
    d^2, d its volume-equivalent diameter (0: no crushing strength, blocks never crush)."""
    volumes = np.asarray(block_volumes, dtype=float)
    return case.rock.crushing_strength_kpa * 1e3 * np.cbrt(6.0 * volumes / math.pi) ** 2


def shear_scene(case: Case, packing, block_volumes, box: ShearBox, platen_height: float) -> Scene:
    """The direct shear scene: the case's test settings, its soil, rock and wall materials
    (the soil-rock pair with the interface friction, no bonds, no moments), the split box's
    walls with the platen at platen_height (m), the packing's free spheres as soil and its
    clumps (ids 0..K-1, volumes block_volumes, m^3) as rigid rock blocks."""
    t = case.test
    scene = Scene(gravity=(0, 0, -9.81), damping=t.damping, timestep_safety=t.timestep_safety,
                  density_scale=t.density_scale)
    soil = scene.add_material(soil_material(case))
    rock = scene.add_material(rock_material(case))
    wall = scene.add_material(wall_material(case))
    scene.materials.set_pair(soil, rock, friction_deg=case.rock.interface_friction_deg, is_cohesive=False,
                             moment_law=False)
    for body in box.wall_bodies(wall, platen_height=platen_height):
        scene.add_wall(body)
    free = packing.clumps < 0
    scene.add_spheres(packing.centers[free], packing.radii[free], soil)
    for k, volume in enumerate(block_volumes):
        members = packing.clumps == k
        scene.add_clump(packing.centers[members], packing.radii[members], rock, volume=volume)
    return scene
