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
    """The shear box's interior and the opening between its halves (m)."""

    length: float = 0.2
    """interior length along x, the shear direction (m); the shear strain is the shear displacement over it"""
    width: float = 0.2
    """interior width along y (m)"""
    height: float = 0.2
    """interior height along z (m); the shear plane lies at half of it"""
    gap: float = 0.0
    """opening between the two half boxes at the shear plane (m); below the smallest sphere diameter"""


@dataclass(frozen=True)
class Soil:
    """Soil spheres and their CohFrictMat law (Table 1 by default)."""

    radius_min: float = 0.008
    """smallest soil sphere radius (m); radii are drawn uniformly between radius_min and radius_max"""
    radius_max: float = 0.016
    """largest soil sphere radius (m); the box's smallest dimension (half height included) must be at least 4 x
    radius_max"""
    void_ratio: float = 0.4
    """target void ratio (voids / solids) of the prepared sample; the reached value is reported beside it"""
    density: float = 2350.0
    """grain density (kg/m3)"""
    young_mpa: float = 40.0
    """contact modulus E (MPa): kn = 2 E R1 R2 / (R1 + R2)"""
    poisson: float = 0.05
    """ks / kn, the ratio of shear to normal contact stiffness"""
    friction_deg: float = 18.0
    """contact friction angle (deg)"""
    cohesion_kpa: float = 5.0
    """normal and shear bond strength Cn = Cs (kPa); a bond's adhesion is C min(R1, R2)^2"""
    rolling: bool = True
    """rolling and twisting moments on every soil contact (the paper's moment law)"""
    alpha_kr: float = 2.0
    """rolling stiffness factor: kr = alpha_kr ks R1 R2"""
    eta_roll: float = 0.1
    """plastic rolling limit factor: |Mb| <= eta_roll min(R1, R2) Fn (-1: elastic, no limit)"""
    preparation_friction_deg: float = 5.0
    """contact friction during the sample's preparation (deg): lower gives a denser sample"""
    preparation_stress_kpa: float = 2.0
    """vertical stress under which a deposited sample settles (kPa)"""
    preparation: str = "deposition"
    """how the sample is made: deposition (spheres settle under a platen) or growth (radii grow inside the box)"""


@dataclass(frozen=True)
class Rock:
    """Rock blocks of an S-RM sample (content 0: a soil sample). content is the
    blocks' volume / the sample's volume; the gradation is a sieve curve
    (distribution "sieve": sieve_sizes, m, and passing_percent by volume) or a
    named curve over [size_min, size_max] (m); sizes by size_measure. Each block
    is a rigid clump of spheres with radii in [radius_min, radius_max] (m),
    its mass from its polyhedron's volume and the rock density (Table 2).
    friction_deg: rock-rock (an assumption: Table 2 gives none);
    interface_friction_deg: soil-rock (Table 2: 5 deg, no cohesion);
    crushing_strength_kpa: 0 keeps every block whole (the paper); > 0 crushes a block
    into its member spheres once the largest normal force F on it reaches
    crushing_strength x d^2 (McDowell and Bolton's characteristic stress F / d^2, d the
    block's volume-equivalent diameter; one strength for all sizes, no Weibull scatter),
    checked at every log row of the shear and every chunk of the consolidation;
    clearance: the least gap between blocks and to the walls when placed (m)."""

    content: float = 0.0
    """rock blocks' volume over the sample's volume (0: a soil sample, no blocks)"""
    distribution: str = "sieve"
    """the blocks' gradation: sieve (a sieve curve), uniform or fuller over [size_min, size_max]"""
    sieve_sizes: tuple = (0.04, 0.06, 0.08, 0.10, 0.12)
    """sieve sizes of the gradation curve, increasing (m)"""
    passing_percent: tuple = (0.0, 20.0, 50.0, 80.0, 100.0)
    """percent by volume passing each sieve size, rising from 0 to 100"""
    size_min: float = 0.04
    """smallest block size of a named distribution (m)"""
    size_max: float = 0.12
    """largest block size of a named distribution (m); at most half the smallest box dimension"""
    size_measure: str = "equivalent"
    """what a block's size is: equivalent (its volume-equivalent diameter) or sieve (the intermediate dimension of
    its oriented bounding box)"""
    vertices_min: int = 10
    """fewest vertices of a block's random convex polyhedron"""
    vertices_max: int = 20
    """most vertices of a block's random convex polyhedron"""
    elongation: float = 0.8
    """intermediate over longest axis of a block"""
    flatness: float = 0.8
    """shortest over intermediate axis of a block"""
    angularity: float = 0.2
    """how far each vertex is pushed in or out from the block's ellipsoid, a fraction of its radius (0: on it)"""
    radius_min: float = 0.006
    """smallest radius of the spheres that fill a block (m)"""
    radius_max: float = 0.0095
    """largest radius of the spheres that fill a block (m)"""
    density: float = 2650.0
    """rock density (kg/m3); a block's mass comes from its polyhedron's volume"""
    young_mpa: float = 600.0
    """contact modulus of the block spheres (MPa)"""
    poisson: float = 0.1
    """ks / kn of the block spheres"""
    friction_deg: float = 18.0
    """rock-rock contact friction angle (deg)"""
    interface_friction_deg: float = 5.0
    """soil-rock contact friction angle (deg); no cohesion at the interface"""
    crushing_strength_kpa: float = 0.0
    """a block breaks into its spheres once its largest contact force reaches this x d^2 (kPa, d its volume-
    equivalent diameter); 0: blocks never break"""
    clearance: float = 0.002
    """least gap between placed blocks and to the walls (m)"""


@dataclass(frozen=True)
class Wall:
    """Shear box walls (Table 1): contact modulus, Poisson ratio, friction."""

    young_gpa: float = 6.0
    """contact modulus of the box walls and platen (GPa)"""
    poisson: float = 0.1
    """ks / kn of wall contacts"""
    friction_deg: float = 8.0
    """wall contact friction angle (deg)"""


@dataclass(frozen=True)
class Test:
    """The protocol: normal stresses, shear, servo, consolidation, logs (docs/reference/protocol.md)."""

    normal_stresses_kpa: tuple = (13.9, 25.2, 32.0)
    """normal stresses, one test each (kPa)"""
    shear_strain_end: float = 0.25
    """shear strain (shear displacement / box length) at which the shear stops"""
    inertial_number: float = 5e-4
    """sets the shear speed v from I = (v / H) d sqrt(rho / sigma_n); keep it well below 1e-3 for a quasi-static test"""
    damping: float = 0.2
    """local non-viscous damping of the spheres' accelerations"""
    timestep_safety: float = 0.3
    """time step as a fraction of the P-wave estimate min R sqrt(rho / E)"""
    servo_gain: float = 0.6
    """proportional gain of the platen's stress servo"""
    servo_integral_gain: float = 0.09
    """integral gain of the platen's stress servo (0: proportional only)"""
    consolidation_tolerance: float = 0.01
    """consolidation ends once the normal stress is within this fraction of its target"""
    unbalanced_force_max: float = 0.05
    """and YADE's unbalanced force (mean net force on a sphere over the mean contact force) is below this"""
    cohesion_stage: str = "consolidated"
    """when bonds are made: consolidated (after consolidation), prepared (before it) or none"""
    log_every_strain: float = 0.0025
    """shear strain between rows of shear.csv"""
    snapshot_every_strain: float = 0.025
    """shear strain between particle snapshots for the analyses and renders (0: none)"""
    seed: int = 1
    """the packing's random seed: another seed, another packing of the same case"""
    density_scale: float = 1.0
    """mass scaling of every body (1: none); a larger step for the same inertial number, reported"""


@dataclass(frozen=True)
class SampleSource:
    """Where the sample comes from: file = "" builds it from the case (geometry.sample);
    file = a packing text file (x y z r [clump], m; tidem.io.packing) shears that packing, in
    the box's frame (x in [0, length], y in [0, width], z from 0 at the floor) unless
    translate = true, which moves the packing's lower corner to the box's (0, 0, 0).
    A relative path is relative to the case file."""

    file: str = ""
    """a packing text file (x y z r [clump], m) to shear instead of building one; relative to the case file"""
    translate: bool = False
    """move the packing's lower corner to the box's (0, 0, 0) before checking it against the box"""


@dataclass(frozen=True)
class Case:
    name: str
    box: Box
    soil: Soil
    wall: Wall
    test: Test
    rock: Rock = Rock()
    sample: SampleSource = SampleSource()


# allowed ranges: key -> (low, high); strings: tuple of choices
RANGES = {
    "box": {"length": (0.01, 10.0), "width": (0.01, 10.0), "height": (0.01, 10.0), "gap": (0.0, 1.0)},
    "soil": {"radius_min": (1e-5, 1.0), "radius_max": (1e-5, 1.0), "void_ratio": (0.2, 3.0),
             "density": (1.0, 1e5), "young_mpa": (1e-3, 1e6), "poisson": (0.0, 1.0),
             "friction_deg": (0.0, 89.0), "cohesion_kpa": (0.0, 1e5), "rolling": None,
             "alpha_kr": (0.0, 100.0), "eta_roll": (-1.0, 10.0), "preparation_friction_deg": (0.0, 89.0),
             "preparation_stress_kpa": (0.01, 1e4), "preparation": ("deposition", "growth")},
    "rock": {"content": (0.0, 0.6), "distribution": ("sieve", "uniform", "fuller"), "sieve_sizes": (1e-4, 10.0),
             "passing_percent": (0.0, 100.0), "size_min": (1e-4, 10.0), "size_max": (1e-4, 10.0),
             "size_measure": ("equivalent", "sieve"), "vertices_min": (4, 200), "vertices_max": (4, 200),
             "elongation": (0.1, 1.0), "flatness": (0.1, 1.0), "angularity": (0.0, 0.49),
             "radius_min": (1e-5, 1.0), "radius_max": (1e-5, 1.0), "density": (1.0, 1e5),
             "young_mpa": (1e-3, 1e6), "poisson": (0.0, 1.0), "friction_deg": (0.0, 89.0),
             "interface_friction_deg": (0.0, 89.0), "crushing_strength_kpa": (0.0, 1e7), "clearance": (0.0, 1.0)},
    "wall": {"young_gpa": (1e-6, 1e4), "poisson": (0.0, 1.0), "friction_deg": (0.0, 89.0)},
    "test": {"normal_stresses_kpa": (0.1, 1e5), "shear_strain_end": (0.001, 0.5),
             "inertial_number": (1e-7, 1e-2), "damping": (0.0, 0.9), "timestep_safety": (0.01, 1.0),
             "servo_gain": (0.001, 1.0), "servo_integral_gain": (0.0, 1.0), "consolidation_tolerance": (1e-6, 0.5),
             "unbalanced_force_max": (1e-5, 1.0), "cohesion_stage": ("consolidated", "prepared", "none"),
             "log_every_strain": (1e-5, 0.1), "snapshot_every_strain": (0.0, 0.5), "seed": (0, 2 ** 31 - 1), "density_scale": (1.0, 1e8)},
    "sample": {"file": None, "translate": None},  # None: any string (a path)
}
SECTIONS = {"box": Box, "soil": Soil, "wall": Wall, "test": Test, "rock": Rock, "sample": SampleSource}


def _checked(section: str, key: str, value, default):
    where = f"[{section}] {key}"
    allowed = RANGES[section][key]
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise CaseError(f"{where} must be true or false (got {value!r})")
        return value
    if isinstance(default, str):
        if allowed is None:
            if not isinstance(value, str):
                raise CaseError(f"{where} must be a string (got {value!r})")
            return value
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
    soil, box, rock = case.soil, case.box, case.rock
    if soil.radius_max < soil.radius_min:
        raise CaseError(f"[soil] radius_max = {soil.radius_max} must be >= radius_min = {soil.radius_min}")
    if box.gap >= 2 * soil.radius_min:
        raise CaseError(f"[box] gap = {box.gap} m must be below the smallest sphere diameter "
                        f"2 x radius_min = {2 * soil.radius_min} m, or spheres leak out between the boxes")
    if rock.content > 0 and not case.sample.file:
        _check_rock(rock, box)
    smallest = min(box.length, box.width, box.height / 2)
    if smallest < 4 * soil.radius_max:
        raise CaseError(f"[box] is too small for the particles: the smallest box dimension (half height "
                        f"included) {smallest} m must be at least 4 x radius_max = {4 * soil.radius_max} m")


def _check_rock(rock: Rock, box: Box) -> None:
    if rock.radius_max < rock.radius_min:
        raise CaseError(f"[rock] radius_max = {rock.radius_max} must be >= radius_min = {rock.radius_min}")
    if rock.vertices_max < rock.vertices_min:
        raise CaseError(f"[rock] vertices_max = {rock.vertices_max} must be >= vertices_min = {rock.vertices_min}")
    if rock.distribution == "sieve":
        sizes, passing = rock.sieve_sizes, rock.passing_percent
        if len(sizes) < 2 or len(sizes) != len(passing):
            raise CaseError(f"[rock] sieve_sizes ({len(sizes)} values) and passing_percent ({len(passing)}) "
                            f"need the same length, at least 2")
        if any(b <= a for a, b in zip(sizes, sizes[1:])):
            raise CaseError(f"[rock] sieve_sizes {list(sizes)} must increase")
        if any(b < a for a, b in zip(passing, passing[1:])) or passing[0] != 0 or passing[-1] != 100:
            raise CaseError(f"[rock] passing_percent {list(passing)} must rise from 0 to 100")
        smallest, largest = sizes[0], sizes[-1]
    else:
        if rock.size_max <= rock.size_min:
            raise CaseError(f"[rock] size_max = {rock.size_max} must be > size_min = {rock.size_min}")
        smallest, largest = rock.size_min, rock.size_max
    if smallest < 3 * rock.radius_min:
        raise CaseError(f"[rock] the smallest block size {smallest} m must be at least 3 x radius_min = "
                        f"{3 * rock.radius_min} m so that a member sphere fits in every block")
    if largest > 0.5 * min(box.length, box.width, box.height):
        raise CaseError(f"[rock] the largest block size {largest} m must be at most half the smallest box "
                        f"dimension ({0.5 * min(box.length, box.width, box.height)} m)")


def check_normal_stresses(values_kpa, where: str = "--sigma") -> tuple:
    """Normal stresses (kPa) given outside a case file, checked against [test] normal_stresses_kpa's range."""
    low, high = RANGES["test"]["normal_stresses_kpa"]
    for value in values_kpa:
        if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
            raise CaseError(f"{where} {value!r} kPa is outside the allowed range [{low:g}, {high:g}] kPa")
    return tuple(float(v) for v in values_kpa)


def case_data(path: str | Path | None = None) -> dict:
    """A case file's TOML data, its "name" defaulting to the file's stem (None: the embedded
    default quick soil case, "soil-quick"); CaseError for a file that is not TOML."""
    if path is None:
        text, name = resources.files("tidem").joinpath("default_case.toml").read_text(), "soil-quick"
    else:
        path = Path(path)
        text, name = path.read_text(), path.stem
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{path}: not valid TOML: {err}") from None
    data.setdefault("name", name)
    given = data.get("sample", {})
    if path is not None and isinstance(given, dict) and isinstance(given.get("file"), str) and given["file"]:
        given["file"] = str((path.parent / Path(given["file"]).expanduser()).resolve())  # relative to the case file
    return data


def load_case(path: str | Path | None = None) -> Case:
    """Read and check a case TOML file (None: the embedded default quick soil case); every
    command reads its case through here or through :func:`case_data`."""
    data = case_data(path)
    return parse_case(data, data["name"])
