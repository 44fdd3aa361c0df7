"""Direct shear cases: TOML parsed and checked once into typed objects (SI inside).

Keys carry their unit where a person types a non-SI one (``_kpa``, ``_mpa``,
``_gpa``, ``_deg``); lengths are metres. Every key is checked against its
allowed range before any computation; unknown keys are errors naming the
allowed ones.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib


class CaseError(ValueError):
    """A case file key is unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Box:
    """Shear box interior: length (x, shear direction), width (y), height (z), m."""

    length: float = 0.2
    width: float = 0.2
    height: float = 0.2


@dataclass(frozen=True)
class Soil:
    """Soil spheres and their CohFrictMat law (Table 1 by default)."""

    radius_min: float = 0.008
    radius_max: float = 0.016
    void_ratio: float = 0.4
    density: float = 2350.0
    young_mpa: float = 40.0
    poisson: float = 0.05
    friction_deg: float = 18.0
    cohesion_kpa: float = 5.0
    rolling: bool = True
    alpha_kr: float = 2.0
    eta_roll: float = 0.1
    preparation_friction_deg: float = 5.0


@dataclass(frozen=True)
class Wall:
    """Shear box walls (Table 1): contact modulus, Poisson ratio, friction."""

    young_gpa: float = 6.0
    poisson: float = 0.1
    friction_deg: float = 8.0


@dataclass(frozen=True)
class Test:
    """Protocol settings (shared/spec/direct-shear.md)."""

    normal_stresses_kpa: tuple = (13.9, 25.2, 32.0)
    shear_strain_end: float = 0.25
    inertial_number: float = 5e-4
    damping: float = 0.2
    timestep_safety: float = 0.3
    servo_gain: float = 0.6
    consolidation_tolerance: float = 0.01
    unbalanced_force_max: float = 0.05
    cohesion_stage: str = "consolidated"
    log_every_strain: float = 0.0025
    seed: int = 1


@dataclass(frozen=True)
class Case:
    name: str
    box: Box
    soil: Soil
    wall: Wall
    test: Test


# allowed ranges: key -> (low, high); strings: tuple of choices
RANGES = {
    "box": {"length": (0.01, 10.0), "width": (0.01, 10.0), "height": (0.01, 10.0)},
    "soil": {"radius_min": (1e-5, 1.0), "radius_max": (1e-5, 1.0), "void_ratio": (0.2, 3.0),
             "density": (1.0, 1e5), "young_mpa": (1e-3, 1e6), "poisson": (0.0, 1.0),
             "friction_deg": (0.0, 89.0), "cohesion_kpa": (0.0, 1e5), "rolling": None,
             "alpha_kr": (0.0, 100.0), "eta_roll": (-1.0, 10.0), "preparation_friction_deg": (0.0, 89.0)},
    "wall": {"young_gpa": (1e-6, 1e4), "poisson": (0.0, 1.0), "friction_deg": (0.0, 89.0)},
    "test": {"normal_stresses_kpa": (0.1, 1e5), "shear_strain_end": (0.001, 0.5),
             "inertial_number": (1e-7, 1e-2), "damping": (0.0, 0.9), "timestep_safety": (0.01, 1.0),
             "servo_gain": (0.001, 1.0), "consolidation_tolerance": (1e-6, 0.5),
             "unbalanced_force_max": (1e-5, 1.0), "cohesion_stage": ("consolidated", "prepared", "none"),
             "log_every_strain": (1e-5, 0.1), "seed": (0, 2 ** 31 - 1)},
}
SECTIONS = {"box": Box, "soil": Soil, "wall": Wall, "test": Test}


def _checked(section: str, key: str, value, default):
    where = f"[{section}] {key}"
    allowed = RANGES[section][key]
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise CaseError(f"{where} must be true or false (got {value!r})")
        return value
    if isinstance(default, str):
        if value not in allowed:
            raise CaseError(f"{where} = {value!r} must be one of {', '.join(allowed)}")
        return value
    if isinstance(default, tuple):
        values = value if isinstance(value, list) else [value]
        if not values:
            raise CaseError(f"{where} needs at least one value")
        return tuple(_checked_number(where, v, allowed, float) for v in values)
    return _checked_number(where, value, allowed, type(default))


def _checked_number(where, value, allowed, kind):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{where} must be a number (got {value!r})")
    if kind is int and not float(value).is_integer():
        raise CaseError(f"{where} must be an integer (got {value!r})")
    low, high = allowed
    if not (math.isfinite(value) and low <= value <= high):
        raise CaseError(f"{where} = {value!r} is outside the allowed range [{low}, {high}]")
    return kind(value)


def parse_case(data: dict, name: str = "case") -> Case:
    """Case from a TOML dict; raises CaseError naming the key for anything wrong."""
    unknown = set(data) - set(SECTIONS) - {"name"}
    if unknown:
        raise CaseError(f"unknown section(s) {sorted(unknown)}; allowed: name, {', '.join(SECTIONS)}")
    parts = {}
    for section, cls in SECTIONS.items():
        given = data.get(section, {})
        if not isinstance(given, dict):
            raise CaseError(f"[{section}] must be a table")
        defaults = {f.name: f.default for f in fields(cls)}
        bad = set(given) - set(defaults)
        if bad:
            raise CaseError(f"unknown key(s) {sorted(bad)} in [{section}]; allowed: {', '.join(defaults)}")
        parts[section] = cls(**{k: _checked(section, k, given[k], defaults[k]) if k in given else defaults[k]
                                for k in defaults})
    case = Case(name=str(data.get("name", name)), **parts)
    _check_consistency(case)
    return case


def _check_consistency(case: Case) -> None:
    soil, box = case.soil, case.box
    if soil.radius_max < soil.radius_min:
        raise CaseError(f"[soil] radius_max = {soil.radius_max} must be >= radius_min = {soil.radius_min}")
    smallest = min(box.length, box.width, box.height / 2)
    if smallest < 4 * soil.radius_max:
        raise CaseError(f"[box] is too small for the particles: the smallest box dimension (half height "
                        f"included) {smallest} m must be at least 4 x radius_max = {4 * soil.radius_max} m")


def load_case(path: str | Path | None = None) -> Case:
    """Read a case TOML file; None gives the embedded default quick soil case."""
    if path is None:
        text = resources.files("tidem").joinpath("default_case.toml").read_text()
        return parse_case(tomllib.loads(text), "soil-quick")
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{path}: not valid TOML: {err}") from None
    return parse_case(data, path.stem)
