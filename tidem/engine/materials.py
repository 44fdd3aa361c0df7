"""Materials of the cohesive-frictional law and the material-pair table.

A :class:`Material` holds YADE ``CohFrictMat`` parameters (SI units). A
:class:`MaterialTable` turns a list of materials plus optional pair rules into
the dense arrays the Taichi kernels read: per-material Young's modulus and
Poisson ratio, and per-pair friction, cohesion and moment-law parameters.
Mixing rules follow ``docs/reference/contact-law.md``:

* friction: tan(phi) = tan(min(phi1, phi2)) unless a pair rule sets it;
* cohesion: the smaller of the two materials' Cn, Cs; bonds only if both are
  cohesive;
* alphaKr, alphaKtw: harmonic mean, 0 if either is 0;
* plastic moment limits: min(eta1 R1, eta2 R2), only if both materials have the
  moment law and both eta are >= 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _check_range(name: str, value: float, low: float, high: float, *, low_open=False) -> None:
    ok = (value > low if low_open else value >= low) and value <= high
    if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
        bracket = "(" if low_open else "["
        raise ValueError(f"material field '{name}' = {value!r} is outside the allowed range "
                         f"{bracket}{low}, {high}]")


@dataclass(frozen=True)
class Material:
    """One CohFrictMat-like material.

    young: contact modulus E (Pa); poisson: ks/kn ratio nu (-);
    friction_deg: inter-particle friction angle (degrees); density (kg/m3);
    normal_cohesion, shear_cohesion: Cn, Cs (Pa); is_cohesive: may form bonds;
    fragile: a bond that fails is lost for good; moment_law: rolling and
    twisting resistance on; alpha_kr, alpha_ktw: moment stiffness factors (-);
    eta_roll, eta_twist: plastic moment limit factors (-), negative = elastic.
    """

    name: str = "material"
    young: float = 40e6
    poisson: float = 0.05
    friction_deg: float = 18.0
    density: float = 2350.0
    normal_cohesion: float = 0.0
    shear_cohesion: float = 0.0
    is_cohesive: bool = False
    fragile: bool = True
    moment_law: bool = False
    alpha_kr: float = 2.0
    alpha_ktw: float = 2.0
    eta_roll: float = -1.0
    eta_twist: float = -1.0

    def __post_init__(self):
        _check_range("young", self.young, 0.0, 1e15, low_open=True)
        _check_range("poisson", self.poisson, 0.0, 10.0)
        _check_range("friction_deg", self.friction_deg, 0.0, 89.9)
        _check_range("density", self.density, 0.0, 1e6, low_open=True)
        _check_range("normal_cohesion", self.normal_cohesion, 0.0, 1e12)
        _check_range("shear_cohesion", self.shear_cohesion, 0.0, 1e12)
        _check_range("alpha_kr", self.alpha_kr, 0.0, 1e6)
        _check_range("alpha_ktw", self.alpha_ktw, 0.0, 1e6)
        _check_range("eta_roll", self.eta_roll, -1.0, 1e6)
        _check_range("eta_twist", self.eta_twist, -1.0, 1e6)


@dataclass(frozen=True)
class PairRule:
    """Overrides for one material pair; None keeps the mixing rule."""

    friction_deg: float | None = None
    normal_cohesion: float | None = None
    shear_cohesion: float | None = None
    is_cohesive: bool | None = None
    moment_law: bool | None = None
    eta_roll: float | None = None
    eta_twist: float | None = None


def _harmonic(a: float, b: float) -> float:
    return 0.0 if a == 0.0 or b == 0.0 else 2.0 * a * b / (a + b)


@dataclass
class MaterialTable:
    """Materials by index plus pair rules, compiled to arrays for the kernels."""

    materials: list[Material] = field(default_factory=list)
    pair_rules: dict[tuple[int, int], PairRule] = field(default_factory=dict)

    def add(self, material: Material) -> int:
        """Register a material and return its index."""
        self.materials.append(material)
        return len(self.materials) - 1

    def set_pair(self, a: int, b: int, **overrides) -> None:
        """Override friction, cohesion or moment parameters for the pair (a, b)."""
        for idx in (a, b):
            if not 0 <= idx < len(self.materials):
                raise ValueError(f"material index {idx} is outside [0, {len(self.materials) - 1}]")
        rule = PairRule(**overrides)
        if rule.friction_deg is not None:
            _check_range("friction_deg", rule.friction_deg, 0.0, 89.9)
        self.pair_rules[(min(a, b), max(a, b))] = rule

    def arrays(self) -> dict[str, np.ndarray]:
        """Dense per-material (M) and per-pair (M, M) arrays, SI units.

        Per-pair arrays indexed [a, b] give the value of the side with
        material a when it touches material b (only eta_* are asymmetric).
        """
        m = len(self.materials)
        if m == 0:
            raise ValueError("the material table is empty: add at least one Material")
        out = {
            "young": np.array([mat.young for mat in self.materials], dtype=np.float64),
            "poisson": np.array([mat.poisson for mat in self.materials], dtype=np.float64),
            "density": np.array([mat.density for mat in self.materials], dtype=np.float64),
        }
        pair = {k: np.zeros((m, m)) for k in
                ("tan_friction", "normal_cohesion", "shear_cohesion", "alpha_kr", "alpha_ktw",
                 "eta_roll", "eta_twist")}
        flags = {k: np.zeros((m, m), dtype=np.int32) for k in ("cohesive", "fragile", "moment_law")}
        for a, ma in enumerate(self.materials):
            for b, mb in enumerate(self.materials):
                rule = self.pair_rules.get((min(a, b), max(a, b)), PairRule())
                phi = rule.friction_deg if rule.friction_deg is not None else min(ma.friction_deg, mb.friction_deg)
                pair["tan_friction"][a, b] = math.tan(math.radians(phi))
                cn = rule.normal_cohesion if rule.normal_cohesion is not None else min(ma.normal_cohesion, mb.normal_cohesion)
                cs = rule.shear_cohesion if rule.shear_cohesion is not None else min(ma.shear_cohesion, mb.shear_cohesion)
                pair["normal_cohesion"][a, b] = cn
                pair["shear_cohesion"][a, b] = cs
                cohesive = rule.is_cohesive if rule.is_cohesive is not None else (ma.is_cohesive and mb.is_cohesive)
                flags["cohesive"][a, b] = int(cohesive)
                flags["fragile"][a, b] = int(ma.fragile or mb.fragile)  # YADE: either fragile
                moment = rule.moment_law if rule.moment_law is not None else (ma.moment_law and mb.moment_law)
                flags["moment_law"][a, b] = int(moment)
                pair["alpha_kr"][a, b] = _harmonic(ma.alpha_kr, mb.alpha_kr)
                pair["alpha_ktw"][a, b] = _harmonic(ma.alpha_ktw, mb.alpha_ktw)
                pair["eta_roll"][a, b] = rule.eta_roll if rule.eta_roll is not None else ma.eta_roll
                pair["eta_twist"][a, b] = rule.eta_twist if rule.eta_twist is not None else ma.eta_twist
        out.update(pair)
        out.update(flags)
        return out


SOIL = Material(name="soil", young=40e6, poisson=0.05, friction_deg=18.0, density=2350.0,
                normal_cohesion=5e3, shear_cohesion=5e3, is_cohesive=True, moment_law=True)
"""Table 1 soil (cohesion 5 kPa; rolling on, elastic unless eta_roll is set)."""

ROCK = Material(name="rock", young=600e6, poisson=0.1, friction_deg=18.0, density=2650.0)
"""Table 2 rock (rigid clumps; friction with soil set by the pair rule)."""

SHEAR_BOX = Material(name="shear_box", young=6e9, poisson=0.1, friction_deg=8.0, density=7800.0)
"""Table 1 shear box walls."""
