"""The Taichi DEM engine: spheres, rigid clumps, facet walls, persistent contacts.

A :class:`Simulation` runs a :class:`Scene`; it is assembled from parts with one job each:

* :mod:`tidem.engine.fields`: the Taichi fields, declared once from the scene, and the
  list of those that hold the state (what a checkpoint saves);
* :mod:`tidem.engine.neighbors`: the packed contact rows, rebuilt from a cell grid
  when some sphere or wall moved more than the skin allows, keeping every history;
* :mod:`tidem.engine.forces`: the contact law (:mod:`tidem.engine.contact_law`) on every
  row entry, and the sums of the shares in a fixed order (bitwise reproducible on any
  thread count);
* :mod:`tidem.engine.motion`: spheres, clumps and walls (servo included) advance;
* :mod:`tidem.engine.stepping`: the step's phases, written once, and the three launches
  (serial, lanes, parallel) that run them;
* :mod:`tidem.engine.readback`: numpy copies of the state for callers.

Units are SI throughout: m, s, kg, N, Pa, rad.
"""
import math

import numpy as np
import taichi as ti

from tidem.engine import backend
from tidem.engine.errors import CapacityError, InstabilityError
from tidem.engine.fields import FieldAllocation
from tidem.engine.forces import ContactForces
from tidem.engine.motion import Motion
from tidem.engine.neighbors import NeighborSearch
from tidem.engine.readback import StateReadback
from tidem.engine.scene import Scene
from tidem.engine.stepping import Stepping
from tidem.engine.types import vec3

__all__ = ["CapacityError", "InstabilityError", "Simulation"]


@ti.data_oriented
class Simulation(FieldAllocation, NeighborSearch, ContactForces, Motion, Stepping, StateReadback):
    """Runs a :class:`Scene`. Read state with the numpy accessors, step with :meth:`run`.

    arch: the Taichi backend (tidem.engine.backend.ARCHES; default: the one in use, else
    auto); stepping: "serial", "lanes" or "parallel" forces a launch (tidem.engine.stepping),
    None chooses one for the sample at every rebuild. A scene of several members (an
    ensemble, tidem.engine.ensemble) steps them together, each as it would be alone."""

    def __init__(self, scene: Scene, arch: str | None = None, stepping: str | None = None):
        scene.validate()
        if arch:
            backend.init(arch)
        else:
            backend.current()
        self.scene = scene
        spheres = scene.sphere_arrays()
        radius = spheres["radius"]
        self.n = len(radius)
        self.members = scene.resolved_members()
        self.n_members = len(self.members)
        self.member_bounds = np.array([m.first for m in self.members] + [self.n])  # sphere ranges
        self.member_dt = [float(m.timestep) for m in self.members]
        self.member_time = [0.0] * self.n_members  # each member's clock (s)
        self.member_steps = [0] * self.n_members  # and its steps (a frozen member's stop)
        self.dt = self.member_dt[0]  # the time step (s); an ensemble's first member's (member_dt: each one's)
        self.step_count = 0
        self.rebuild_count = 0
        self.skin = self.members[0].skin  # Verlet distance (m) of the first member (the only one of a plain scene)
        self.member_max_radius = [float(radius[m.first:m.first + m.count].max()) for m in self.members]
        self.k_spheres = int(scene.max_neighbors)  # mean entries per sphere of the packed tables
        self.k_walls = int(scene.max_wall_contacts)
        self.density_scale = float(scene.density_scale)  # compile-time constants
        self.facet_radius_factor = float(scene.facet_radius_factor)
        self._allocate(scene, spheres)
        self._configure_launch(stepping)
        self._write_initial_values()
        if self.n_clumps:
            self._place_members_now()
        self._need_rebuild = np.ones(self.n_members, bool)  # per member: rebuild its rows before the next step
        self._frozen = np.zeros(self.n_members, bool)  # see freeze_member
        self._copy_kernels = {}  # the read-backs' compiled copy kernels (tidem/engine/field_copy.py)

    @property
    def time(self) -> float:
        """Simulated time (s) of a one-sample scene; an ensemble's members each keep their own
        (``member_time``)."""
        if self.n_members > 1:
            raise AttributeError("an ensemble has one clock per member: read Simulation.member_time[k]")
        return self.member_time[0]

    @time.setter
    def time(self, value: float) -> None:
        if self.n_members > 1:
            raise AttributeError("an ensemble has one clock per member: set Simulation.member_time[k]")
        self.member_time[0] = float(value)

    def step(self) -> None:
        """Advance one time step."""
        self._advance_steps(1)

    def run(self, steps: int, *, check_every: int = 1000) -> None:
        """Advance `steps` steps; stops with InstabilityError if the state turns NaN/inf
        (checked every `check_every` steps and at the end)."""
        steps = int(steps)
        for start in range(0, steps, check_every):
            self._advance_steps(min(check_every, steps - start))
            self.check_finite()

    def check_finite(self) -> None:
        """Raise InstabilityError when a position or velocity is NaN or infinite, naming the
        ensemble members whose spheres it is in (their step, clock and time step)."""
        if self._all_finite():
            return
        if self.n_members == 1:
            raise InstabilityError(
                f"the state became NaN or infinite at step {self.step_count} (t = {self.member_time[0]:.6g} s): "
                f"the time step {self.dt:.3g} s is probably too large for the stiffness or the overlaps", [0])
        state = np.hstack([self.positions(), self.velocities(), self.angular_velocities()])
        finite = np.isfinite(state).all(axis=1)
        bounds = self.member_bounds
        members = [k for k in range(self.n_members) if not finite[bounds[k]:bounds[k + 1]].all()]
        raise InstabilityError("; ".join(
            f"ensemble member {k}: the state became NaN or infinite by its step {self.member_steps[k]} "
            f"(t = {self.member_time[k]:.6g} s): its time step {self.member_dt[k]:.3g} s is probably too large "
            f"for the stiffness or the overlaps" for k in members), members)

    @ti.kernel
    def _all_finite(self) -> ti.i32:
        ok = 1
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            s = self.position[i].sum() + self.velocity[i].sum() + self.angular_velocity[i].sum()
            if not (s == s and ti.abs(s) < 1e300):
                ok = 0
        return ok

    def set_cohesion_now(self) -> None:
        """Bond every touching contact whose material pair is cohesive (YADE setCohesionNow)."""
        self.set_cohesion_now_in(range(self.n_members))

    def set_cohesion_now_in(self, members) -> None:
        """set_cohesion_now for the spheres of `members` only (an ensemble's, tidem.engine.ensemble)."""
        if self._need_rebuild.any():
            self._rebuild_flagged()
        for m in members:
            self._bond_touching(int(self.member_bounds[m]), int(self.member_bounds[m + 1]))

    def release_clumps(self, ids) -> None:
        """Break clumps `ids` into their member spheres (a crushed rock block): from now on
        each member moves on its own (its own sphere's mass and inertia) from the velocity
        and spin it had in the clump; the former members' contacts with each other start
        at the neighbour rebuild this forces. A released clump's clump_state stays as it
        was at its release."""
        ids = np.unique(np.asarray(ids, dtype=np.int64).reshape(-1))
        if len(ids) and not (0 <= ids.min() and ids.max() < self.n_clumps):
            raise ValueError(f"clump ids {ids.tolist()} must lie in [0, {self.n_clumps})")
        clump, count = self.clump.to_numpy(), self.member_count.to_numpy()
        rows = np.flatnonzero(np.isin(clump, ids))
        clump[rows] = -1
        count[ids] = 0
        self.clump.from_numpy(clump)
        self.member_count.from_numpy(count)
        self._need_rebuild[self.member_of_rows(rows)] = True

    def freeze_member(self, k: int) -> None:
        """Stop member k of an ensemble where it is (its spheres, clumps and walls no longer
        move, nor its clock): its protocol has finished while the others go on."""
        self.member_active[k] = 0
        self._frozen[k] = True

    def member_of_rows(self, rows) -> np.ndarray:
        """The member each of the engine's sphere rows `rows` belongs to."""
        return np.searchsorted(self.member_bounds, rows, side="right") - 1

    def set_radii(self, radii) -> None:
        """Give the spheres radii `radii` (m, every sphere in the scene's order; a clump member
        keeps its own: ValueError otherwise), each free sphere's mass and moment of inertia
        following at its material's density (radius growth, geometry/growth.py). The time
        step stays the scene's (set by the radii it was built with); the next step rebuilds
        the contact rows, their cells sized for the largest radius so far."""
        radii = np.asarray(radii, dtype=float)
        old = self.radii()
        if radii.shape != old.shape or not np.all(radii > 0):
            raise ValueError(f"radii: {old.shape[0]} positive values in the scene's order (got shape {radii.shape})")
        members = self.clump_ids() >= 0
        if np.any(radii[members] != old[members]):
            raise ValueError("radii: a clump member keeps its radius (its block is rigid)")
        mass = self.masses() * (radii / old) ** 3
        for field_, values in ((self.radius, radii), (self.mass, mass), (self.inertia, 0.4 * mass * radii ** 2)):
            engine_order = np.empty_like(values)
            engine_order[self.sphere_rank] = values
            field_.from_numpy(engine_order)
        engine_radii = radii[self.sphere_order]
        self.member_max_radius = [max(r, float(engine_radii[a:b].max())) for r, a, b in
                                  zip(self.member_max_radius, self.member_bounds[:-1], self.member_bounds[1:])]
        self.member_max_radius_now.from_numpy(np.array(self.member_max_radius))
        self._need_rebuild[:] = True

    def set_pair_friction(self, a: int, b: int, friction_deg: float) -> None:
        """Set the friction angle (deg, 0-89.9) of the material pair (a, b) (both orders) from
        the next step on: a preparation grows at one friction and settles at another."""
        if not 0.0 <= friction_deg <= 89.9:
            raise ValueError(f"friction_deg = {friction_deg} must be in [0, 89.9]")
        for i, j in ((a, b), (b, a)):
            self.pair[i, j].tan_friction = math.tan(math.radians(friction_deg))

    def set_cohesion_on_new_contacts(self, enabled: bool) -> None:
        """Bond every new cohesive contact from now on (YADE setCohesionOnNewContacts)."""
        self.bond_new[None] = int(enabled)

    def set_velocity(self, ids, velocity=None, angular_velocity=None) -> None:
        """Set the velocity (m/s) and/or angular velocity (rad/s) of spheres `ids`."""
        ids = np.atleast_1d(ids)
        for field_, value in ((self.velocity, velocity), (self.angular_velocity, angular_velocity)):
            if value is not None:
                arr = field_.to_numpy()
                arr[self.sphere_rank[ids]] = value
                field_.from_numpy(arr)

    def wall_index(self, name: str) -> int:
        if name not in self.wall_names:
            raise KeyError(f"no wall named '{name}'; walls are {self.wall_names}")
        return self.wall_names.index(name)

    def set_wall_velocity(self, name: str, velocity) -> None:
        """Prescribe the translation velocity (m/s) of a wall body."""
        self.wall_velocity[self.wall_index(name)] = vec3(*velocity)

    def set_wall_servo(self, name: str, axis, target_force: float, max_speed: float, gain: float = 0.2,
                       integral_gain: float = 0.0) -> None:
        """Servo-control wall `name` along the unit `axis` (pointing away from the particles)
        so that the particles push it along axis with target_force (N); max_speed (m/s)
        caps the servo speed; gain (-) is the fraction of the force error corrected per step;
        integral_gain (-) the fraction added per step to the integral term (g^2 / 4 damps a
        wall on a spring critically; 0: a proportional servo)."""
        if not (target_force >= 0 and max_speed > 0 and 0 < gain <= 1 and 0 <= integral_gain <= 1):
            raise ValueError("servo: target_force must be >= 0 N, max_speed > 0 m/s, gain in (0, 1], "
                             "integral_gain in [0, 1]")
        b = self.wall_index(name)
        a = np.asarray(axis, float)
        self.servo_axis[b] = vec3(*(a / np.linalg.norm(a)))
        self.servo_target[b] = float(target_force)
        self.servo_max_speed[b] = float(max_speed)
        self.servo_gain[b] = float(gain)
        self.servo_integral_gain[b] = float(integral_gain)
        self.servo_integral[b] = 0.0
        self.servo_on[b] = 1

    def release_wall_servo(self, name: str) -> None:
        """Stop servo control of wall `name`; its velocity stays as the servo left it."""
        self.servo_on[self.wall_index(name)] = 0
