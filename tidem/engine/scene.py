"""A scene description in plain numpy: what the engine is asked to simulate.

Build a :class:`Scene` (materials, spheres, walls, settings), then hand it to
:class:`tidem.engine.simulation.Simulation`, which allocates the Taichi fields
once at the scene's size. Units SI throughout.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tidem.engine.clumps import ClumpProperties, clump_properties
from tidem.engine.materials import Material, MaterialTable
from tidem.engine.walls import WallBody

# blocked degrees of freedom, as bits (YADE's blockedDOFs 'xyzXYZ')
DOF_X, DOF_Y, DOF_Z, DOF_RX, DOF_RY, DOF_RZ = (1 << k for k in range(6))
DOF_TRANSLATION = DOF_X | DOF_Y | DOF_Z
DOF_ROTATION = DOF_RX | DOF_RY | DOF_RZ
DOF_ALL = DOF_TRANSLATION | DOF_ROTATION


def blocked_dofs(spec: str) -> int:
    """Bit mask from YADE's notation, e.g. 'xyzXYZ' (all), 'XYZ' (no rotation)."""
    bits = {"x": DOF_X, "y": DOF_Y, "z": DOF_Z, "X": DOF_RX, "Y": DOF_RY, "Z": DOF_RZ}
    unknown = set(spec) - set(bits)
    if unknown:
        raise ValueError(f"blocked DOFs '{spec}': unknown letters {sorted(unknown)}; use any of 'xyzXYZ'")
    return sum(bits[c] for c in set(spec))


@dataclass(frozen=True)
class Member:
    """One independent sample of an ensemble scene (tidem/engine/ensemble.py): its spheres
    ``[first, first + count)``, wall bodies ``[wall_first, wall_first + wall_count)`` and
    clumps ``[clump_first, clump_first + clump_count)`` in the scene's order, its own time
    step (s) and Verlet skin (m). Members never touch: the engine searches contacts within
    a member only."""

    first: int
    count: int
    wall_first: int
    wall_count: int
    clump_first: int
    clump_count: int
    timestep: float
    skin: float


@dataclass
class Scene:
    """Spheres, walls and settings.

    gravity (m/s2); damping: local non-viscous damping coefficient (-);
    timestep_safety: dt = safety x the P-wave step, unless timestep (s) is set;
    density_scale: inertial mass multiplier (gravity still acts on the real
    mass); skin: Verlet distance (m, default half the smallest radius);
    max_neighbors / max_wall_contacts: capacity of the packed sphere-sphere /
    sphere-wall contact tables, in entries per sphere on average (a row holds
    the spheres j > i, or the wall faces, within the radii plus the skin: about
    3.7 spheres per sphere in the quick soil sample, 15 at most; one row may
    hold more than the average); cohesion_on_new_contacts: bond every new cohesive contact;
    facet_radius_factor: the wall side's radius in Ip2 is this times the sphere
    radius (1: the spec and YADE's Wall; 2: YADE 2023 facets); sphere_order: how the
    engine orders the spheres in memory, "cells" (sorted by grid cell, the same state for
    any order the spheres are added in) or "given" (the order they are added in); the
    read-back is in the given order either way; members: the independent samples of an
    ensemble (:class:`Member`, made by tidem.engine.ensemble.combine; empty: the scene is
    one sample).
    """

    materials: MaterialTable = field(default_factory=MaterialTable)
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    damping: float = 0.2
    timestep_safety: float = 0.3
    timestep: float | None = None
    density_scale: float = 1.0
    skin: float | None = None
    max_neighbors: int = 16
    max_wall_contacts: int = 8
    cohesion_on_new_contacts: bool = False
    facet_radius_factor: float = 1.0
    sphere_order: str = "cells"
    walls: list[WallBody] = field(default_factory=list)
    clumps: list[ClumpProperties] = field(default_factory=list)
    clump_velocities: list[tuple] = field(default_factory=list)
    members: list[Member] = field(default_factory=list)
    _spheres: list[tuple] = field(default_factory=list, repr=False)

    def add_material(self, material: Material) -> int:
        """Register a material, returning its index."""
        return self.materials.add(material)

    def add_sphere(self, position, radius: float, material: int = 0, *, velocity=(0, 0, 0),
                   angular_velocity=(0, 0, 0), blocked: str = "", clump: int = -1) -> int:
        """Add one sphere; returns its id."""
        return self.add_spheres([position], [radius], material, velocities=[velocity],
                                angular_velocities=[angular_velocity], blocked=blocked,
                                clumps=[clump])[0]

    def add_spheres(self, positions, radii, material=0, *, velocities=None, angular_velocities=None,
                    blocked: str = "", clumps=None) -> np.ndarray:
        """Add spheres from arrays (N, 3) and (N,); material an index or an (N,) array. Returns ids."""
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        rad = np.asarray(radii, dtype=np.float64).reshape(-1)
        n = len(pos)
        if len(rad) != n:
            raise ValueError(f"radii has {len(rad)} entries for {n} positions")
        if not np.all(np.isfinite(pos)):
            raise ValueError("sphere positions must be finite numbers")
        if n and not (np.all(np.isfinite(rad)) and rad.min() > 0):
            raise ValueError(f"sphere radius must be > 0 m (got min {rad.min()!r})")
        mat = np.broadcast_to(np.asarray(material, dtype=np.int64), (n,))
        if n and (mat.min() < 0 or mat.max() >= len(self.materials.materials)):
            raise ValueError(f"sphere material index must be in [0, {len(self.materials.materials) - 1}]")
        vel = np.zeros((n, 3)) if velocities is None else np.asarray(velocities, float).reshape(n, 3)
        ang = np.zeros((n, 3)) if angular_velocities is None else np.asarray(angular_velocities, float).reshape(n, 3)
        clump = np.full(n, -1) if clumps is None else np.asarray(clumps, np.int64).reshape(n)
        mask = blocked_dofs(blocked)
        first = self.n_spheres
        for k in range(n):
            self._spheres.append((pos[k], rad[k], int(mat[k]), vel[k], ang[k], mask, int(clump[k])))
        return np.arange(first, first + n)

    def add_clump(self, centers, radii, material=0, *, density: float | None = None,
                  volume: float | None = None, overlapping: bool = False, velocity=(0, 0, 0),
                  angular_velocity=(0, 0, 0)) -> int:
        """Add a rigid clump of member spheres; returns the clump id.

        Each member keeps its radius and material. Mass and inertia come from the
        members (overlapping=True: a voxel integration of their union); give the
        block's own volume (m3, e.g. the polyhedron's) to set its mass to
        density x volume, density defaulting to the members' material density.
        """
        centers = np.asarray(centers, float).reshape(-1, 3)
        radii = np.asarray(radii, float).reshape(-1)
        if len(radii) == 0:
            raise ValueError("a clump needs at least one member sphere")
        clump_id = len(self.clumps)
        ids = self.add_spheres(centers, radii, material, clumps=np.full(len(radii), clump_id))
        mats = self.materials.materials
        densities = np.array([mats[self._spheres[i][2]].density for i in ids])
        mass = None
        if volume is not None:
            if not volume > 0:
                raise ValueError(f"clump volume must be > 0 m3 (got {volume})")
            mass = (density if density is not None else float(densities.mean())) * volume
        elif density is not None:
            densities = np.full(len(radii), float(density))
        self.clumps.append(clump_properties(centers, radii, densities, overlapping=overlapping, mass=mass))
        self.clump_velocities.append((tuple(map(float, velocity)), tuple(map(float, angular_velocity))))
        return clump_id

    def add_packing(self, packing, material: int = 0) -> None:
        """Add the spheres of a packing; members sharing a clump id become one clump."""
        free = packing.clumps < 0
        if free.any():
            self.add_spheres(packing.centers[free], packing.radii[free], material)
        for cid in np.unique(packing.clumps[~free]):
            members = packing.clumps == cid
            self.add_clump(packing.centers[members], packing.radii[members], material)

    def add_wall(self, wall: WallBody) -> int:
        """Add a rigid wall body; returns its index."""
        if not 0 <= wall.material < len(self.materials.materials):
            raise ValueError(f"wall '{wall.name}': material index {wall.material} is not defined")
        if any(w.name == wall.name for w in self.walls):
            raise ValueError(f"a wall named '{wall.name}' already exists")
        self.walls.append(wall)
        return len(self.walls) - 1

    @property
    def n_spheres(self) -> int:
        return len(self._spheres)

    def sphere_arrays(self) -> dict[str, np.ndarray]:
        """Per-sphere arrays: position, radius, material, velocity, angular_velocity, blocked, clump."""
        if not self._spheres:
            raise ValueError("the scene has no spheres")
        cols = list(zip(*self._spheres))
        return {
            "position": np.array(cols[0]), "radius": np.array(cols[1]),
            "material": np.array(cols[2], dtype=np.int32), "velocity": np.array(cols[3]),
            "angular_velocity": np.array(cols[4]), "blocked": np.array(cols[5], dtype=np.int32),
            "clump": np.array(cols[6], dtype=np.int32),
        }

    def pwave_timestep(self) -> float:
        """min over bodies of R sqrt(rho_scaled / E) (s), YADE's PWaveTimeStep, except
        that a clump member counts with its clump's mass-equivalent radius: a
        member's contact stiffness (about E r_member) acts on the whole clump's
        mass, so the members' own radii would understate the stable step."""
        s = self.sphere_arrays()
        mats = self.materials.arrays()
        rho = mats["density"][s["material"]]
        radius = s["radius"].copy()
        member = s["clump"] >= 0
        if member.any():
            clump_mass = np.array([c.mass for c in self.clumps])[s["clump"][member]]
            radius[member] = (3 * clump_mass / (4 * math.pi * rho[member])) ** (1 / 3)
        return float(np.min(radius * np.sqrt(rho * self.density_scale / mats["young"][s["material"]])))

    def resolved_members(self) -> list[Member]:
        """The scene's members; a scene of one sample is one member of every sphere and wall."""
        if self.members:
            return list(self.members)
        radius = self.sphere_arrays()["radius"]
        return [Member(0, self.n_spheres, 0, len(self.walls), 0, len(self.clumps), self.resolved_timestep(),
                       float(self.skin if self.skin is not None else 0.5 * radius.min()))]

    def resolved_timestep(self) -> float:
        """The time step (s) the engine will use."""
        if self.timestep is not None:
            if not (self.timestep > 0 and math.isfinite(self.timestep)):
                raise ValueError(f"timestep must be > 0 s (got {self.timestep!r})")
            return float(self.timestep)
        if not 0 < self.timestep_safety <= 1:
            raise ValueError(f"timestep_safety = {self.timestep_safety} must be in (0, 1]")
        return self.timestep_safety * self.pwave_timestep()

    def validate(self) -> None:
        """Check the settings' ranges; raises ValueError naming the field."""
        if not 0 <= self.damping < 1:
            raise ValueError(f"damping = {self.damping} must be in [0, 1)")
        if not self.density_scale > 0:
            raise ValueError(f"density_scale = {self.density_scale} must be > 0")
        if self.skin is not None and not self.skin > 0:
            raise ValueError(f"skin = {self.skin} m must be > 0")
        if self.max_neighbors < 1 or self.max_wall_contacts < 1:
            raise ValueError("max_neighbors and max_wall_contacts must be >= 1")
        if self.sphere_order not in ("cells", "given"):
            raise ValueError(f"sphere_order = {self.sphere_order!r} must be 'cells' or 'given'")
        if self.facet_radius_factor <= 0:
            raise ValueError(f"facet_radius_factor = {self.facet_radius_factor} must be > 0")
        self.resolved_timestep()
