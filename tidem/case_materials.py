"""The engine materials of a case (Tables 1 and 2 by default), SI units."""
from __future__ import annotations

from tidem.case import Case
from tidem.engine import Material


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
