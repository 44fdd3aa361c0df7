"""The Taichi DEM engine: spheres, rigid facet walls, persistent contacts.

One step (YADE's engine order, :meth:`Simulation._step`):

1. rebuild the neighbour rows when some sphere or wall moved more than the
   skin allows (:meth:`Simulation.rebuild_neighbors`);
2. ``_sphere_rows`` and ``_wall_rows`` of each sphere: the contact law of
   :mod:`tidem.engine.contact_law` on every row entry; each sphere sums its own
   rows' forces, and ``_gather_partners`` / ``_sum_wall_forces`` /
   ``_gather_clump_forces`` add the shares of partners, walls and clumps in a
   fixed order (no floating-point atomics), so a run is bitwise reproducible
   on any thread count;
3. ``_move_sphere``: leapfrog with local non-viscous damping (clumps: the
   aspherical rotation step), then servo walls;
4. ``_move_walls``: walls advance by their velocity; returns whether the next
   step must rebuild.

How steps are launched (``Simulation(stepping=...)``; all three run the same arithmetic in
the same order, so they give bitwise the same state, tested):

* ``"lanes"`` (``_advance_in_lanes``), the CPU with two or more threads: one launch for many
  steps, one lane per thread, each lane a fixed contiguous share of the spheres (whole
  SUM_CHUNK chunks) and of the clumps, the lanes meeting at spinning barriers wherever a
  loop reads what another lane wrote; lane 0 moves the walls. On the 2-core test VM a Taichi
  parallel loop costs 90-180 us to start (an idle virtual CPU halts and must be woken), more
  than a small step's work; spinning lanes pay it once per launch. Inside a lane a field
  that one iteration owns is updated as ``x[i] = x[i] + v``: Taichi keeps ``+=`` on a field
  atomic in a nested loop.
* ``"serial"`` (``_advance_serially``): many steps in one launch on one thread.
* ``"parallel"`` (``_advance``): a parallel launch per step (the GPU).

With ``stepping=None`` the choice is made at every rebuild (``_choose_launch``): one thread
or a small sample steps serially; above SERIAL_MAX_SPHERES lanes; in between lanes only where
the sphere order keeps contacts within a lane (a lane reading spheres that another lane has
just moved waits for their cache lines). Measured with 2 threads: the 10,000-sphere bed in
cell order 1.5-1.6x faster in lanes than serially, the same bed shuffled 0.95x, the
100,000 bed 1.3x the parallel launches, the quick shear samples (spheres in the order they
were built) 0.45-0.75x: those step serially.

Contact history lives in the rows of two tables (sphere-sphere, j > i; and
sphere-wall face), so a rebuild keeps every entry that carries history and
only appends new candidates: nothing is lost, and a full table stops the run
with an error naming the capacity. The rows are packed (sphere i's entries are
``sphere_start[i] + [0, sphere_count[i])``, and ``wall_start`` / ``wall_count``
for the wall table, rows in sphere order, no empty slots between them), so a
step streams through contiguous memory; the partner lists that gather each
sphere's shares are packed the same way. A rebuild counts each row, places the
rows by a prefix sum, then writes them (history first) and adopts them.
"""

import math

import numpy as np
import taichi as ti

from tidem.engine import backend
from tidem.engine.contact_law import (PairParameters, bond, contact_physics, force_on_body1,
                                      moment_on_body2, update_contact)
from tidem.engine.facet_geometry import nearest_on_face
from tidem.engine.history import HistoryTable
from tidem.engine.integrator import (aspherical_rotation_step, damped, damped_torque, rotate_quaternion,
                                    rotation_matrix)
from tidem.engine.scene import Scene
from tidem.engine.types import ContactHistory, real, vec3


class CapacityError(RuntimeError):
    """A fixed-capacity table is full."""


class InstabilityError(RuntimeError):
    """The state became NaN or infinite."""


ivec3 = ti.types.vector(3, ti.i32)
SUM_CHUNK = 256  # spheres per partial sum of the wall forces (a fixed summation order)
SERIAL_MAX_SPHERES = 20000  # up to this size the rebuild runs on one thread and lanes must pay (_choose_launch)
LANE_STRIDE = 512  # Taichi's CPU range-for gives a thread at least 512 iterations: one lane each
LANE_SPIN_LIMIT = 10 ** 9  # spins of a lane at a barrier before the launch counts as stalled


STEPPINGS = ("serial", "lanes", "parallel")
LANES_MIN_CHUNKS = 2  # SUM_CHUNK chunks per lane, at least, for lanes to share the work evenly
# most sphere-table entries whose two spheres lie in different lanes' shares for lanes to
# pay below SERIAL_MAX_SPHERES (10,000-sphere bed in cell order: 0.017, lanes 1.5x faster
# than serial; the same bed shuffled: 0.50, lanes 0.95x)
LANES_MAX_CROSSING = 0.1


@ti.data_oriented
class Simulation:
    """Runs a :class:`Scene`. Read state with the numpy accessors, step with :meth:`run`."""

    def __init__(self, scene: Scene, arch: str | None = None, stepping: str | None = None):
        scene.validate()
        if arch:
            backend.init(arch)
        else:
            backend.current()
        spheres = scene.sphere_arrays()
        mats = scene.materials.arrays()
        self.scene = scene
        self._initial_values = []  # see _initially
        self.n = n = len(spheres["radius"])
        self.dt = scene.resolved_timestep()
        self.time = 0.0
        self.step_count = 0
        self.rebuild_count = 0
        radius = spheres["radius"]
        self.skin = float(scene.skin if scene.skin is not None else 0.5 * radius.min())
        self.max_radius = float(radius.max())
        self.k_spheres = int(scene.max_neighbors)  # mean entries per sphere of the packed tables
        self.k_walls = int(scene.max_wall_contacts)
        pool, wall_pool = n * self.k_spheres, n * self.k_walls

        # spheres
        self.position = vec3.field(shape=n)
        self.velocity = vec3.field(shape=n)
        self.angular_velocity = vec3.field(shape=n)
        self.orientation = ti.Vector.field(4, real, shape=n)
        self.rotation = vec3.field(shape=n)  # cumulative rotation vector, sum of w dt (rad)
        self.force = vec3.field(shape=n)
        self.torque = vec3.field(shape=n)
        self.radius = ti.field(real, shape=n)
        self.mass = ti.field(real, shape=n)
        self.inertia = ti.field(real, shape=n)
        self.material = ti.field(ti.i32, shape=n)
        self.clump = ti.field(ti.i32, shape=n)
        self.blocked = ti.field(ti.i32, shape=n)
        self.position_at_rebuild = vec3.field(shape=n)

        rho = mats["density"][spheres["material"]]
        mass = rho * 4.0 / 3.0 * math.pi * radius ** 3
        self._initially(self.position, spheres["position"])
        self._initially(self.velocity, spheres["velocity"])
        self._initially(self.angular_velocity, spheres["angular_velocity"])
        self._initially(self.orientation, np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)))
        self._initially(self.radius, radius)
        self._initially(self.mass, mass)
        self._initially(self.inertia, 0.4 * mass * radius ** 2)
        self._initially(self.material, spheres["material"])
        self._initially(self.clump, spheres["clump"])
        self._initially(self.blocked, spheres["blocked"])

        # materials
        m = len(mats["young"])
        self.young = ti.field(real, shape=m)
        self.poisson = ti.field(real, shape=m)
        self._initially(self.young, mats["young"])
        self._initially(self.poisson, mats["poisson"])
        self.pair = PairParameters.field(shape=(m, m))
        self._initially(self.pair, {k: mats[k] for k in PairParameters.members.keys()})

        self._allocate_walls(scene)
        self._allocate_clumps(scene, spheres)

        # contact tables and neighbour grid
        # a part of the history that no material pair can give (moments, bonds) is not stored
        moments, bonds = bool(mats["moment_law"].any()), bool(mats["cohesive"].any())
        self.sphere_contacts = HistoryTable(pool, moments, bonds)  # packed rows, see the module docstring
        self.sphere_start = ti.field(ti.i32, shape=n)
        self.sphere_count = ti.field(ti.i32, shape=n)
        self.wall_contacts = HistoryTable(wall_pool, moments, bonds)  # packed the same way
        self.wall_start = ti.field(ti.i32, shape=n)
        self.wall_count = ti.field(ti.i32, shape=n)
        self.rebuilt_contacts = HistoryTable(max(pool, wall_pool), moments, bonds)  # the rows a rebuild writes
        self.rebuilt_start = ti.field(ti.i32, shape=n)
        self.rebuilt_count = ti.field(ti.i32, shape=n)
        # deterministic force sums (no floating-point atomics): each contact's force on
        # its second body, read back by that body in a sorted order
        self.pair_force = vec3.field(shape=pool)  # force on sphere i (N), per sphere-table entry
        self.pair_torque = vec3.field(shape=pool)  # torque on the partner (N m)
        self.partner_entries = ti.field(ti.i32, shape=pool)  # sorted entries naming j, packed
        self.partner_start = ti.field(ti.i32, shape=n)
        self.partner_count = ti.field(ti.i32, shape=n)
        self.wall_entry_force = vec3.field(shape=wall_pool)  # force on the wall (N), per wall-table entry
        self.wall_entry_torque = vec3.field(shape=wall_pool)  # torque on the wall (N m)
        self.wall_entry_stiffness = ti.field(real, shape=wall_pool)
        self.wall_share_force = vec3.field(shape=n)  # force of a sphere's wall contacts on it (N)
        self.wall_share_torque = vec3.field(shape=n)  # their torque on it (N m)
        self.n_chunks = (n + SUM_CHUNK - 1) // SUM_CHUNK
        self.n_cells_max = 2 * n + 64
        self.cell_count = ti.field(ti.i32, shape=self.n_cells_max)
        self.cell_start = ti.field(ti.i32, shape=self.n_cells_max)
        self.cell_fill = ti.field(ti.i32, shape=self.n_cells_max)
        self.cell_members = ti.field(ti.i32, shape=n)
        self.lower = vec3.field(shape=())
        self.upper = vec3.field(shape=())
        self.max_displacement_sq = ti.field(real, shape=())  # largest squared sphere move since the rebuild (m^2)
        self.max_wall_displacement = ti.field(real, shape=())

        # run-time settings (0-d fields: kernels take no arguments, launches stay cheap)
        self.dt_now = ti.field(real, shape=())
        self.damping = ti.field(real, shape=())
        self.gravity = vec3.field(shape=())
        self.bond_new = ti.field(ti.i32, shape=())
        self._initially(self.dt_now, self.dt)
        self._initially(self.damping, scene.damping)
        self._initially(self.gravity, vec3(*scene.gravity))
        self._initially(self.bond_new, int(scene.cohesion_on_new_contacts))
        # how steps are launched (the module docstring): fixed, or chosen at each rebuild ("auto")
        if stepping not in (None,) + STEPPINGS:
            raise ValueError(f"stepping '{stepping}' must be one of {STEPPINGS} or None (chosen by the sample)")
        cpu = backend.current() == "cpu"
        self.stepping = stepping or "auto"
        self.serial = self.stepping == "serial"  # compile-time: every loop of the step on one thread
        lanes_possible = cpu and backend.cpu_threads() > 1 and self.stepping in ("auto", "lanes")
        self.lanes = backend.cpu_threads() if lanes_possible else 0
        self.launch = stepping or ("parallel" if not cpu else "lanes" if self.lanes else "serial")
        # the neighbour rebuild, the checks and the benchmark phases: one thread for a small
        # CPU sample (a parallel loop would cost more to start than its work)
        self.serial_loops = self.serial or (cpu and n <= SERIAL_MAX_SPHERES)
        self.lane_crossing = 0.0  # see _choose_launch
        self.lane_arrivals = ti.field(ti.i32, shape=())
        self.lane_steps = ti.field(ti.i32, shape=())
        self.lane_rebuild = ti.field(ti.i32, shape=())
        self.lane_stalled = ti.field(ti.i32, shape=())
        self.lane_moved = ti.field(real, shape=max(self.lanes, 1))
        self.density_scale = float(scene.density_scale)  # compile-time constants
        self.facet_radius_factor = float(scene.facet_radius_factor)
        for field, values in self._initial_values:
            if field.shape == ():
                field[None] = values
            else:
                field.from_numpy(values)
        del self._initial_values
        if self.n_clumps:
            self._place_members_now()
        self._need_rebuild = True

    def _initially(self, field, values) -> None:
        """Give `field` its initial values once every field of the simulation is declared: a
        write to a field closes Taichi's tree of the fields declared so far, and a process may
        hold 512 trees; so each Simulation makes one."""
        self._initial_values.append((field, values))

    def _allocate_clumps(self, scene: Scene, spheres: dict) -> None:
        clumps = scene.clumps
        ids = spheres["clump"]
        if ids.max() >= len(clumps):
            raise ValueError("a sphere names a clump that was not added with Scene.add_clump")
        self.n_clumps = nc = len(clumps)
        size = max(nc, 1)
        self.clump_position = vec3.field(shape=size)
        self.clump_velocity = vec3.field(shape=size)
        self.clump_angular_velocity = vec3.field(shape=size)
        self.clump_angular_momentum = vec3.field(shape=size)
        self.clump_orientation = ti.Vector.field(4, real, shape=size)
        self.clump_inertia = vec3.field(shape=size)  # principal moments (kg m2)
        self.clump_mass = ti.field(real, shape=size)
        self.clump_force = vec3.field(shape=size)
        self.clump_torque = vec3.field(shape=size)
        self.clump_rotation = vec3.field(shape=size)  # cumulative rotation vector (rad)
        self.member_offset = vec3.field(shape=self.n)  # member centre in the clump's body frame (m)
        self.member_first = ti.field(ti.i32, shape=size)  # members are contiguous sphere ids
        self.member_count = ti.field(ti.i32, shape=size)
        if not nc:
            return
        from scipy.spatial.transform import Rotation
        offsets = np.zeros((self.n, 3))
        angular_momentum = []
        for c, props in enumerate(clumps):
            offsets[ids == c] = props.offsets
            w = np.array(scene.clump_velocities[c][1])
            rot = Rotation.from_quat(np.roll(props.orientation, -1)).as_matrix()
            angular_momentum.append(rot @ (props.principal_inertia * scene.density_scale * (rot.T @ w)))
        self._initially(self.member_offset, offsets)
        first = np.array([np.flatnonzero(ids == c)[0] for c in range(nc)], np.int32)
        count = np.bincount(ids[ids >= 0], minlength=nc).astype(np.int32)
        if any(np.any(ids[f:f + k] != c) for c, (f, k) in enumerate(zip(first, count))):
            raise ValueError("clump members must be consecutive spheres (add them with Scene.add_clump)")
        self._initially(self.member_first, first)
        self._initially(self.member_count, count)
        self._initially(self.clump_position, np.array([p.center for p in clumps]))
        self._initially(self.clump_velocity, np.array([v[0] for v in scene.clump_velocities], float))
        self._initially(self.clump_angular_velocity, np.array([v[1] for v in scene.clump_velocities], float))
        self._initially(self.clump_angular_momentum, np.array(angular_momentum))
        self._initially(self.clump_orientation, np.array([p.orientation for p in clumps]))
        self._initially(self.clump_inertia, np.array([p.principal_inertia for p in clumps]))
        self._initially(self.clump_mass, np.array([p.mass for p in clumps]))

    def _allocate_walls(self, scene: Scene) -> None:
        walls = scene.walls
        tri_v, tri_body, face_first, face_count, face_body, face_normal = [], [], [], [], [], []
        for b, wall in enumerate(walls):
            for group in wall.faces():
                face_first.append(len(tri_v))
                face_count.append(len(group))
                face_body.append(b)
                tri = wall.vertices[wall.triangles[group[0]]]
                normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
                face_normal.append(normal / np.linalg.norm(normal))
                for t in group:
                    tri_v.append(wall.vertices[wall.triangles[t]])
                    tri_body.append(b)
        self.n_walls = nb = max(len(walls), 1)
        self.n_faces = len(face_first)
        self.n_tris = nt = max(len(tri_v), 1)
        nf = max(self.n_faces, 1)
        self.tri_vertex = [vec3.field(shape=nt) for _ in range(3)]
        self.tri_body = ti.field(ti.i32, shape=nt)
        self.face_first = ti.field(ti.i32, shape=nf)
        self.face_tri_count = ti.field(ti.i32, shape=nf)
        self.face_body = ti.field(ti.i32, shape=nf)
        self.face_normal = vec3.field(shape=nf)
        self.wall_velocity = vec3.field(shape=nb)
        self.wall_force = vec3.field(shape=nb)
        self.wall_torque = vec3.field(shape=nb)
        self.wall_reference = vec3.field(shape=nb)
        self.wall_displacement = vec3.field(shape=nb)  # total since start (m)
        self.wall_material = ti.field(ti.i32, shape=nb)
        self.wall_stiffness = ti.field(real, shape=nb)  # sum of kn of the wall's contacts (N/m)
        chunks = (self.n + SUM_CHUNK - 1) // SUM_CHUNK
        self.wall_partial_force = vec3.field(shape=(chunks, nb))
        self.wall_partial_torque = vec3.field(shape=(chunks, nb))
        self.wall_partial_stiffness = ti.field(real, shape=(chunks, nb))
        self.servo_on = ti.field(ti.i32, shape=nb)
        self.servo_axis = vec3.field(shape=nb)
        self.servo_target = ti.field(real, shape=nb)
        self.servo_max_speed = ti.field(real, shape=nb)
        self.servo_gain = ti.field(real, shape=nb)
        self.servo_integral_gain = ti.field(real, shape=nb)
        self.servo_integral = ti.field(real, shape=nb)  # the integral term's speed (m/s)
        self.wall_names = [w.name for w in walls]
        if walls:
            verts = np.array(tri_v)
            for k in range(3):
                self._initially(self.tri_vertex[k], verts[:, k, :])
            self._initially(self.tri_body, np.array(tri_body, np.int32))
            self._initially(self.face_first, np.array(face_first, np.int32))
            self._initially(self.face_tri_count, np.array(face_count, np.int32))
            self._initially(self.face_body, np.array(face_body, np.int32))
            self._initially(self.face_normal, np.array(face_normal))
            self._initially(self.wall_velocity, np.array([w.velocity for w in walls], float))
            self._initially(self.wall_reference, np.array([w.reference_point for w in walls]))
            self._initially(self.wall_material, np.array([w.material for w in walls], np.int32))

    # ------------------------------------------------------------------ neighbour search
    @ti.kernel
    def _bounds(self):
        self.lower[None] = vec3(1e300, 1e300, 1e300)
        self.upper[None] = vec3(-1e300, -1e300, -1e300)
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            ti.atomic_min(self.lower[None], self.position[i])
            ti.atomic_max(self.upper[None], self.position[i])

    @ti.func
    def _cell_of(self, p, origin, cell, dims):
        c = ti.cast(ti.floor((p - origin) / cell), ti.i32)
        return ti.math.clamp(c, ivec3(0, 0, 0), dims - 1)

    @ti.func
    def _cell_id(self, c, dims):
        return (c[0] * dims[1] + c[1]) * dims[2] + c[2]

    @ti.kernel
    def _bin_spheres(self, origin: vec3, cell: real, dims: ivec3):
        n_cells = dims[0] * dims[1] * dims[2]
        ti.loop_config(serialize=self.serial_loops)
        for c in range(n_cells):
            self.cell_count[c] = 0
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            c = self._cell_id(self._cell_of(self.position[i], origin, cell, dims), dims)
            ti.atomic_add(self.cell_count[c], 1)
        ti.loop_config(serialize=True)
        for c in range(n_cells):
            self.cell_start[c] = 0 if c == 0 else self.cell_start[c - 1] + self.cell_count[c - 1]
        ti.loop_config(serialize=self.serial_loops)
        for c in range(n_cells):
            self.cell_fill[c] = self.cell_start[c]
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            c = self._cell_id(self._cell_of(self.position[i], origin, cell, dims), dims)
            slot = ti.atomic_add(self.cell_fill[c], 1)
            self.cell_members[slot] = i
        ti.loop_config(serialize=self.serial_loops)
        for c in range(n_cells):  # sorted members: rows come out in the same order on every run
            self._sort_range(self.cell_members, self.cell_start[c], self.cell_count[c])

    @ti.func
    def _sort_range(self, keys: ti.template(), first, count):
        """Insertion sort of keys[first:first + count] (short ranges)."""
        for a in range(first + 1, first + count):
            key = keys[a]
            b = a - 1
            while b >= first and keys[b] > key:
                keys[b + 1] = keys[b]
                b -= 1
            keys[b + 1] = key

    @ti.func
    def _carries_history(self, h):
        """True for an entry a rebuild must keep: touching or bonded."""
        return h.touching != 0 or h.bonded != 0

    @ti.func
    def _copy_history(self, src: ti.template(), src_first, count, dst: ti.template(), dst_first):
        """Copy, in order, the entries of src[src_first:src_first + count] that carry history
        to dst from dst_first (src may be dst with the same first: a compaction); returns how many."""
        kept = 0
        for s in range(count):
            h = src.load(src_first + s)
            if self._carries_history(h):
                dst.store(dst_first + kept, h)
                kept += 1
        return kept

    @ti.func
    def _keeps(self, table: ti.template(), first, count, partner):
        """True when an entry of table[first:first + count] that carries history names partner."""
        found = False
        for s in range(count):
            h = table.load(first + s)
            if h.partner == partner and self._carries_history(h):
                found = True
        return found

    @ti.func
    def _offer(self, table: ti.template(), start: ti.template(), count: ti.template(), i, partner,
               row: ti.template(), first, filled, write: ti.template()):
        """A candidate of sphere i: counted (and, with write, put at row[first + filled]) unless
        i's old row keeps it; returns the new fill."""
        fill = filled
        if not self._keeps(table, start[i], count[i], partner):
            if ti.static(write):
                row.store(first + fill, ContactHistory(partner=partner))
            fill += 1
        return fill

    @ti.func
    def _sphere_candidates(self, i, origin, cell, dims, skin, row: ti.template(), first, kept, write: ti.template()):
        """Sphere i's new sphere candidates: spheres j > i (not of its clump) within the radii
        plus the skin that its old row does not keep, in cell order. Returns kept plus their
        number; with write, they are appended to row[first + kept:]."""
        filled = kept
        pi = self.position[i]
        ci = self._cell_of(pi, origin, cell, dims)
        for o in range(27):
            cj = ci + ivec3(o // 9 - 1, (o // 3) % 3 - 1, o % 3 - 1)
            if all(cj >= 0) and all(cj < dims):
                c = self._cell_id(cj, dims)
                for k in range(self.cell_start[c], self.cell_start[c] + self.cell_count[c]):
                    j = self.cell_members[k]
                    same_clump = self.clump[i] >= 0 and self.clump[i] == self.clump[j]
                    if j > i and not same_clump:
                        reach = self.radius[i] + self.radius[j] + skin
                        if (self.position[j] - pi).norm_sqr() < reach * reach:
                            filled = self._offer(self.sphere_contacts, self.sphere_start, self.sphere_count, i, j,
                                                 row, first, filled, write)
        return filled

    @ti.func
    def _wall_candidates(self, i, skin, row: ti.template(), first, kept, write: ti.template()):
        """Sphere i's new wall candidates: faces within its radius plus the skin that its old
        row does not keep, in face order (returns and writes as _sphere_candidates)."""
        filled = kept
        for f in range(self.n_faces):
            if (self.position[i] - self._face_point(i, f)).norm() < self.radius[i] + skin:
                filled = self._offer(self.wall_contacts, self.wall_start, self.wall_count, i, f, row, first, filled,
                                     write)
        return filled

    @ti.func
    def _candidates(self, walls: ti.template(), i, origin, cell, dims, skin, first, kept, write: ti.template()):
        filled = 0
        if ti.static(walls):
            filled = self._wall_candidates(i, skin, self.rebuilt_contacts, first, kept, write)
        else:
            filled = self._sphere_candidates(i, origin, cell, dims, skin, self.rebuilt_contacts, first, kept, write)
        return filled

    @ti.kernel
    def _count_rows(self, table: ti.template(), start: ti.template(), count: ti.template(), walls: ti.template(),
                    origin: vec3, cell: real, dims: ivec3, skin: real) -> ti.i32:
        """Each rebuilt row's length (kept history plus new candidates) and first entry (rows
        packed in sphere order); returns the entries in all."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            kept = 0
            for e in range(start[i], start[i] + count[i]):
                if self._carries_history(table.load(e)):
                    kept += 1
            self.rebuilt_count[i] = self._candidates(walls, i, origin, cell, dims, skin, 0, kept, False)
        total = 0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            self.rebuilt_start[i] = total
            total += self.rebuilt_count[i]
        return total

    @ti.kernel
    def _fill_rows(self, table: ti.template(), start: ti.template(), count: ti.template(), walls: ti.template(),
                   origin: vec3, cell: real, dims: ivec3, skin: real, total: ti.i32):
        """Write the rebuilt rows (history first, then the new candidates) and adopt them."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            first = self.rebuilt_start[i]
            kept = self._copy_history(table, start[i], count[i], self.rebuilt_contacts, first)
            self._candidates(walls, i, origin, cell, dims, skin, first, kept, True)
        ti.loop_config(serialize=self.serial_loops)
        for e in range(total):
            table.store(e, self.rebuilt_contacts.load(e))
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            start[i] = self.rebuilt_start[i]
            count[i] = self.rebuilt_count[i]

    def _rebuild_rows(self, walls: bool, grid: tuple) -> None:
        """Rebuild one packed table's rows, or stop with a CapacityError before writing any."""
        table, start, count = ((self.wall_contacts, self.wall_start, self.wall_count) if walls else
                               (self.sphere_contacts, self.sphere_start, self.sphere_count))
        total = self._count_rows(table, start, count, walls, *grid)
        capacity = table.capacity
        if total > capacity:
            name, option, per_sphere = (("sphere-wall", "max_wall_contacts", self.k_walls) if walls else
                                        ("sphere-sphere", "max_neighbors", self.k_spheres))
            raise CapacityError(
                f"the {name} contact table is full: its rows need {total} entries but the capacity is {capacity} "
                f"({per_sphere} per sphere on average); raise Scene.{option} (e.g. to {int(1.5 * total / self.n) + 1})")
        self._fill_rows(table, start, count, walls, *grid, total)

    @ti.kernel
    def _build_partner_rows(self):
        """For each sphere j, the sorted list of the sphere-table entries that name it."""
        ti.loop_config(serialize=self.serial_loops)
        for j in range(self.n):
            self.partner_count[j] = 0
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            for s in range(self.sphere_count[i]):
                ti.atomic_add(self.partner_count[self.sphere_contacts.partner(self.sphere_start[i] + s)], 1)
        total = 0
        ti.loop_config(serialize=True)
        for j in range(self.n):
            self.partner_start[j] = total
            total += self.partner_count[j]
            self.partner_count[j] = 0
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            for s in range(self.sphere_count[i]):
                e = self.sphere_start[i] + s
                j = self.sphere_contacts.partner(e)
                slot = ti.atomic_add(self.partner_count[j], 1)
                self.partner_entries[self.partner_start[j] + slot] = e
        ti.loop_config(serialize=self.serial_loops)
        for j in range(self.n):
            self._sort_range(self.partner_entries, self.partner_start[j], self.partner_count[j])

    @ti.kernel
    def _mark_rebuilt(self):
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            self.position_at_rebuild[i] = self.position[i]
        self.max_displacement_sq[None] = 0.0
        self.max_wall_displacement[None] = 0.0

    def rebuild_neighbors(self) -> None:
        """Rebuild both contact tables' rows now, keeping every contact's history."""
        self._bounds()
        lower = self.lower[None].to_numpy() - self.max_radius
        upper = self.upper[None].to_numpy() + self.max_radius
        cell = 2.0 * self.max_radius + self.skin
        extent = np.maximum(upper - lower, cell)
        while np.prod(np.ceil(extent / cell)) > self.n_cells_max:
            cell *= 1.25
        grid = vec3(*lower), cell, ivec3(*np.ceil(extent / cell).astype(np.int32)), self.skin
        self._bin_spheres(*grid[:3])
        self._rebuild_rows(False, grid)
        self._build_partner_rows()
        if self.n_faces:
            self._rebuild_rows(True, grid)
        self._mark_rebuilt()
        self.rebuild_count += 1
        self._need_rebuild = False
        if self.stepping == "auto" and self.lanes:
            self._choose_launch()

    def _choose_launch(self) -> None:
        """Auto stepping on the CPU: lanes for a sample above SERIAL_MAX_SPHERES; below it,
        lanes only where each lane gets LANES_MIN_CHUNKS chunks and the sphere order keeps
        contacts within a lane (at most LANES_MAX_CROSSING of the entries cross: a lane
        reading spheres that another lane has just moved waits for their cache lines),
        else one serial launch."""
        if self.n > SERIAL_MAX_SPHERES:
            self.launch = "lanes"  # the crossing is not measured (it would read the table back each rebuild)
            return
        share = -(-self.n_chunks // self.lanes) * SUM_CHUNK
        counts = self.sphere_count.to_numpy()
        rows = np.repeat(np.arange(self.n) // share, counts)
        partners = self.sphere_contacts.frictional.partner.to_numpy()[:len(rows)] // share
        self.lane_crossing = float(np.mean(rows != partners)) if len(rows) else 0.0
        even = self.n_chunks >= LANES_MIN_CHUNKS * self.lanes
        self.launch = "lanes" if even and self.lane_crossing <= LANES_MAX_CROSSING else "serial"

    # ------------------------------------------------------------------ contacts
    @ti.func
    def _sphere_pair_physics(self, i, j):
        mi, mj = self.material[i], self.material[j]
        return contact_physics(self.young[mi], self.poisson[mi], self.radius[i], self.young[mj], self.poisson[mj],
                               self.radius[j], self.pair[mi, mj], self.pair[mj, mi])

    @ti.func
    def _wall_pair_physics(self, i, b):
        """Ip2 of sphere i and wall body b: the wall side's radius is facet_radius_factor x R."""
        mw, ms = self.wall_material[b], self.material[i]
        r = self.radius[i]
        return contact_physics(self.young[mw], self.poisson[mw], self.facet_radius_factor * r, self.young[ms],
                               self.poisson[ms], r, self.pair[mw, ms], self.pair[ms, mw])

    @ti.func
    def _sphere_rows(self, i):
        """Sphere i's row contacts: its force summed in row order, each partner's share stored."""
        dt, bond_new = self.dt_now[None], self.bond_new[None]
        force_i, torque_i = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)
        for e in range(self.sphere_start[i], self.sphere_start[i] + self.sphere_count[i]):
            h = self.sphere_contacts.load(e)
            j = h.partner
            ri, rj = self.radius[i], self.radius[j]
            d = self.position[j] - self.position[i]
            dist = d.norm()
            penetration = ri + rj - dist
            f1, torque_j = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)
            if penetration > 0.0 or h.touching != 0:
                n = d / dist
                phys = self._sphere_pair_physics(i, j)
                wi, wj = self.angular_velocity[i], self.angular_velocity[j]
                alpha = (ri + rj) / (ri + rj - penetration)
                relative_velocity = ((self.velocity[j] - self.velocity[i]) * alpha + wj.cross(-rj * n)
                                     - wi.cross(ri * n))
                h = update_contact(h, phys, n, penetration, relative_velocity, wj - wi,
                                   0.5 * dt * n.dot(wi + wj), dt, bond_new)
                self.sphere_contacts.store(e, h)
                if h.touching != 0:
                    f1 = force_on_body1(h)
                    m2 = moment_on_body2(h)
                    force_i += f1
                    torque_i += (ri - 0.5 * penetration) * n.cross(f1) - m2
                    torque_j = (rj - 0.5 * penetration) * n.cross(f1) + m2
            self.pair_force[e] = f1
            self.pair_torque[e] = torque_j
        self.force[i] = force_i
        self.torque[i] = torque_i

    @ti.func
    def _gather_partners(self, j):
        """Sphere j adds the forces of the entries that name it, in sorted entry order."""
        force_j, torque_j = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)
        for r in range(self.partner_start[j], self.partner_start[j] + self.partner_count[j]):
            e = self.partner_entries[r]
            force_j -= self.pair_force[e]
            torque_j += self.pair_torque[e]
        self.force[j] = self.force[j] + force_j
        self.torque[j] = self.torque[j] + torque_j

    @ti.func
    def _face_point(self, i, f):
        return nearest_on_face(self.position[i], self.tri_vertex[0], self.tri_vertex[1], self.tri_vertex[2],
                               self.face_first[f], self.face_tri_count[f])

    @ti.func
    def _is_duplicate(self, i, f, q):
        """True when a lower-numbered face of the same wall as face f touches sphere i at the
        same point q (a convex edge or vertex shared by two faces): only one contact counts."""
        duplicate = 0
        for t in range(self.wall_start[i], self.wall_start[i] + self.wall_count[i]):
            g = self.wall_contacts.partner(t)
            if g < f and self.face_body[g] == self.face_body[f]:
                if (self._face_point(i, g) - q).norm() < 1e-9 * self.radius[i]:
                    duplicate = 1
        return duplicate

    @ti.func
    def _wall_rows(self, i):
        """Sphere i's wall contacts: its force summed in row order (added to the sphere after
        its partners' shares), each wall's share stored."""
        dt, bond_new = self.dt_now[None], self.bond_new[None]
        force_i, torque_i = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)
        for e in range(self.wall_start[i], self.wall_start[i] + self.wall_count[i]):
            h = self.wall_contacts.load(e)
            f = h.partner
            r = self.radius[i]
            q = self._face_point(i, f)
            d = self.position[i] - q
            dist = d.norm()
            penetration = r - dist
            f1, torque_wall, kn = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0), 0.0
            if (penetration > 0.0 or h.touching != 0) and self._is_duplicate(i, f, q):
                penetration = -1.0
            if penetration > 0.0 or h.touching != 0:
                n = self.face_normal[f]
                if dist > 1e-12 * r:
                    n = d / dist
                b = self.face_body[f]
                phys = self._wall_pair_physics(i, b)
                w = self.angular_velocity[i]
                # YADE's facet contacts: branch vector to the contact point, no alpha scaling
                relative_velocity = (self.velocity[i] - self.wall_velocity[b]) + w.cross(-(r - 0.5 * penetration) * n)
                h = update_contact(h, phys, n, penetration, relative_velocity, w, 0.5 * dt * n.dot(w),
                                   dt, bond_new)
                self.wall_contacts.store(e, h)
                if h.touching != 0:
                    f1 = force_on_body1(h)
                    m2 = moment_on_body2(h)
                    lever = r - 0.5 * penetration
                    force_i -= f1
                    torque_i += lever * n.cross(f1) + m2
                    contact_point = self.position[i] - lever * n
                    torque_wall = (contact_point - self.wall_reference[b]).cross(f1) - m2
                    kn = phys.kn
            self.wall_entry_force[e] = f1
            self.wall_entry_torque[e] = torque_wall
            self.wall_entry_stiffness[e] = kn
        if self.wall_count[i] > 0:  # only these are read (_move_sphere): no traffic for the others
            self.wall_share_force[i] = force_i
            self.wall_share_torque[i] = torque_i

    @ti.func
    def _sum_wall_forces(self):
        """Wall force, torque and stiffness summed in a fixed order: per chunk of
        SUM_CHUNK spheres in parallel, then the chunks in order."""
        ti.loop_config(serialize=self.serial)
        for c in range(self.n_chunks):
            self._sum_wall_chunk(c)
        self._combine_wall_chunks()

    @ti.func
    def _sum_wall_chunk(self, c):
        """The wall sums of the spheres of chunk c (its entries in row order)."""
        for b in range(self.n_walls):
            self.wall_partial_force[c, b] = vec3(0.0, 0.0, 0.0)
            self.wall_partial_torque[c, b] = vec3(0.0, 0.0, 0.0)
            self.wall_partial_stiffness[c, b] = 0.0
        for i in range(c * SUM_CHUNK, ti.min((c + 1) * SUM_CHUNK, self.n)):
            for e in range(self.wall_start[i], self.wall_start[i] + self.wall_count[i]):
                if self.wall_entry_stiffness[e] > 0.0:  # touching (the others add exact zeros)
                    b = self.face_body[self.wall_contacts.partner(e)]
                    self.wall_partial_force[c, b] = self.wall_partial_force[c, b] + self.wall_entry_force[e]
                    self.wall_partial_torque[c, b] = self.wall_partial_torque[c, b] + self.wall_entry_torque[e]
                    self.wall_partial_stiffness[c, b] = self.wall_partial_stiffness[c, b] + self.wall_entry_stiffness[e]

    @ti.func
    def _combine_wall_chunks(self):
        """Each wall's sums: its chunks' partial sums in chunk order."""
        ti.loop_config(serialize=True)
        for b in range(self.n_walls):
            force, torque, stiffness = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0), 0.0
            for c in range(self.n_chunks):
                force += self.wall_partial_force[c, b]
                torque += self.wall_partial_torque[c, b]
                stiffness += self.wall_partial_stiffness[c, b]
            self.wall_force[b] = force
            self.wall_torque[b] = torque
            self.wall_stiffness[b] = stiffness

    @ti.kernel
    def _bond_touching(self):
        """Bond every overlapping (or already touching) contact of a cohesive pair."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            for e in range(self.sphere_start[i], self.sphere_start[i] + self.sphere_count[i]):
                h = self.sphere_contacts.load(e)
                j = h.partner
                d = self.position[j] - self.position[i]
                if h.touching == 0 and d.norm() < self.radius[i] + self.radius[j]:
                    h = ContactHistory(partner=j, touching=1, normal=d.normalized())
                self.sphere_contacts.store(e, bond(h, self._sphere_pair_physics(i, j)))
            for e in range(self.wall_start[i], self.wall_start[i] + self.wall_count[i]):
                h = self.wall_contacts.load(e)
                f = h.partner
                q = self._face_point(i, f)
                d = self.position[i] - q
                r = self.radius[i]
                if h.touching == 0 and d.norm() < r and not self._is_duplicate(i, f, q):
                    h = ContactHistory(partner=f, touching=1, normal=d.normalized())
                self.wall_contacts.store(e, bond(h, self._wall_pair_physics(i, self.face_body[f])))

    # ------------------------------------------------------------------ motion
    @ti.func
    def _integrate_sphere(self, i):
        """Leapfrog of free sphere i under its contact force, gravity and damping; returns its
        squared displacement since the last rebuild (m^2; 0 for a clump member)."""
        dt, gravity = self.dt_now[None], self.gravity[None]
        damping, density_scale = self.damping[None], self.density_scale
        moved = 0.0
        if self.clump[i] < 0:
            blocked = self.blocked[i]
            m = self.mass[i]
            acc = (self.force[i] + m * gravity) / (m * density_scale)
            alpha = self.torque[i] / (self.inertia[i] * density_scale)
            v = self.velocity[i]
            w = self.angular_velocity[i]
            for k in ti.static(range(3)):
                if blocked & (1 << k):
                    acc[k] = 0.0
                if blocked & (1 << (k + 3)):
                    alpha[k] = 0.0
            v += damped(acc, v, dt, damping) * dt
            w += damped(alpha, w, dt, damping) * dt
            self.velocity[i] = v
            self.angular_velocity[i] = w
            self.position[i] = self.position[i] + v * dt
            self.rotation[i] = self.rotation[i] + w * dt
            self.orientation[i] = rotate_quaternion(self.orientation[i], w * dt)
            moved = (self.position[i] - self.position_at_rebuild[i]).norm_sqr()
        return moved

    @ti.func
    def _gather_clump_forces(self, c):
        """Member forces into clump c in member order: F = sum f, M = sum (t + (x - x_clump) x f)."""
        force, torque = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0)
        for i in range(self.member_first[c], self.member_first[c] + self.member_count[c]):
            f = self.force[i]
            force += f
            torque += self.torque[i] + (self.position[i] - self.clump_position[c]).cross(f)
        self.clump_force[c] = force
        self.clump_torque[c] = torque

    @ti.func
    def _integrate_clump(self, c):
        """Leapfrog of clump c: translation as a sphere, rotation from the angular momentum."""
        dt, gravity = self.dt_now[None], self.gravity[None]
        damping, s = self.damping[None], self.density_scale
        m = self.clump_mass[c]
        v = self.clump_velocity[c]
        acc = (self.clump_force[c] + m * gravity) / (m * s)
        v += damped(acc, v, dt, damping) * dt
        self.clump_velocity[c] = v
        self.clump_position[c] = self.clump_position[c] + v * dt
        torque = damped_torque(self.clump_torque[c], self.clump_angular_velocity[c], damping)
        q, angular_momentum, w = aspherical_rotation_step(self.clump_orientation[c],
                                                          self.clump_angular_momentum[c], torque,
                                                          self.clump_inertia[c] * s, dt)
        self.clump_orientation[c] = q
        self.clump_angular_momentum[c] = angular_momentum
        self.clump_angular_velocity[c] = w
        self.clump_rotation[c] = self.clump_rotation[c] + w * dt

    @ti.func
    def _place_member(self, i):
        """A clump member follows its clump rigidly: position, velocity, spin, orientation.
        Returns its squared displacement since the last rebuild (m^2; 0 for a free sphere)."""
        moved = 0.0
        c = self.clump[i]
        if c >= 0:
            q = self.clump_orientation[c]
            arm = rotation_matrix(q) @ self.member_offset[i]
            w = self.clump_angular_velocity[c]
            self.position[i] = self.clump_position[c] + arm
            self.velocity[i] = self.clump_velocity[c] + w.cross(arm)
            self.angular_velocity[i] = w
            self.orientation[i] = q
            self.rotation[i] = self.clump_rotation[c]
            moved = (self.position[i] - self.position_at_rebuild[i]).norm_sqr()
        return moved

    @ti.kernel
    def _place_members_now(self):
        for i in range(self.n):
            ti.atomic_max(self.max_displacement_sq[None], self._place_member(i))

    @ti.func
    def _servo_walls(self):
        """Servo-controlled walls, a PI law on the force error e (N) along the servo axis
        (the direction that unloads the wall): speed = g e / (k dt) + sum of h e / (k dt)
        over the steps (k: the wall's contact stiffness, N/m), both terms capped; the
        integral term removes the lag of a proportional servo behind a steady motion
        such as dilation."""
        dt = self.dt_now[None]
        ti.loop_config(serialize=True)
        for b in range(self.n_walls):
            if self.servo_on[b] != 0:
                axis = self.servo_axis[b]
                error = self.wall_force[b].dot(axis) - self.servo_target[b]
                cap = self.servo_max_speed[b]
                speed = -cap
                if self.wall_stiffness[b] > 0.0:
                    relative = error / (self.wall_stiffness[b] * dt)
                    integral = ti.math.clamp(self.servo_integral[b] + self.servo_integral_gain[b] * relative,
                                             -cap, cap)
                    self.servo_integral[b] = integral
                    speed = ti.math.clamp(self.servo_gain[b] * relative + integral, -cap, cap)
                else:
                    self.servo_integral[b] = 0.0
                v = self.wall_velocity[b]
                self.wall_velocity[b] = v - v.dot(axis) * axis + speed * axis

    @ti.func
    def _move_walls(self) -> ti.i32:
        dt, skin = self.dt_now[None], self.skin
        ti.loop_config(serialize=True)
        for t in range(self.n_tris):
            shift = self.wall_velocity[self.tri_body[t]] * dt
            for k in ti.static(range(3)):
                self.tri_vertex[k][t] = self.tri_vertex[k][t] + shift
        wall_move = 0.0
        ti.loop_config(serialize=True)
        for b in range(self.n_walls):
            step = self.wall_velocity[b] * dt
            self.wall_displacement[b] = self.wall_displacement[b] + step
            self.wall_reference[b] = self.wall_reference[b] + step
            wall_move = ti.max(wall_move, step.norm())
        self.max_wall_displacement[None] = self.max_wall_displacement[None] + wall_move
        d = ti.sqrt(self.max_displacement_sq[None])
        return int(2.0 * d > skin or d + self.max_wall_displacement[None] > skin)

    @ti.kernel
    def _all_finite(self) -> ti.i32:
        ok = 1
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            s = self.position[i].sum() + self.velocity[i].sum() + self.angular_velocity[i].sum()
            if not (s == s and ti.abs(s) < 1e300):
                ok = 0
        return ok

    # ------------------------------------------------------------------ the step
    @ti.func
    def _move_sphere(self, j):
        """Sphere j takes its wall contacts' force (after its partners') and moves; returns
        its squared displacement since the last rebuild (m^2)."""
        if ti.static(self.n_faces > 0):
            if self.wall_count[j] > 0:  # without wall entries the share is zero
                self.force[j] = self.force[j] + self.wall_share_force[j]
                self.torque[j] = self.torque[j] + self.wall_share_torque[j]
        return self._integrate_sphere(j)

    @ti.func
    def _move_clump(self, c):
        if self.member_count[c] > 0:  # a released clump (release_clumps) stays where it was
            self._gather_clump_forces(c)
            self._integrate_clump(c)

    @ti.func
    def _move_clumps(self):
        if ti.static(self.n_clumps > 0):
            ti.loop_config(serialize=self.serial)
            for c in range(self.n_clumps):
                self._move_clump(c)
            ti.loop_config(serialize=self.serial)
            for i in range(self.n):
                ti.atomic_max(self.max_displacement_sq[None], self._place_member(i))

    @ti.func
    def _step(self) -> ti.i32:
        """One step in three parallel loops (each sphere's rows; the wall sums; each sphere
        gathers its partners' shares and moves), then clumps and walls. Returns 1 when the
        next step must rebuild."""
        for i in range(self.n):
            self._sphere_rows(i)
            if ti.static(self.n_faces > 0):
                self._wall_rows(i)
        if ti.static(self.n_faces > 0):
            self._sum_wall_forces()
        for j in range(self.n):
            self._gather_partners(j)
            ti.atomic_max(self.max_displacement_sq[None], self._move_sphere(j))
        self._move_clumps()
        self._servo_walls()
        return self._move_walls()

    @ti.kernel
    def _advance(self) -> ti.i32:
        """One step, its loops parallel. Returns 1 when the next step must rebuild."""
        return self._step()

    @ti.func
    def _lane_barrier(self, passed):
        """Wait, spinning (so the thread stays awake), until every lane has reached barrier
        number passed + 1 of this launch; returns passed + 1. A lane that spins more than
        LANE_SPIN_LIMIT times marks the launch stalled rather than hang."""
        ti.atomic_add(self.lane_arrivals[None], 1)
        target = (passed + 1) * self.lanes
        spins = 0
        while spins < LANE_SPIN_LIMIT:
            # an atomic that changes nothing reads the count afresh (a plain load would be
            # hoisted out of the loop, and an atomic add of 0 simplified into one)
            if ti.atomic_max(self.lane_arrivals[None], -1) >= target:
                break
            spins += 1
        if spins >= LANE_SPIN_LIMIT:
            self.lane_stalled[None] = 1
        return passed + 1

    @ti.kernel
    def _advance_in_lanes(self, steps: ti.i32) -> ti.types.vector(2, ti.i32):
        """Up to `steps` steps in one launch on `lanes` threads: each lane owns a contiguous
        share of the spheres (whole SUM_CHUNK chunks) and of the clumps, and does the step's
        loops on them, with a barrier wherever the next loop reads what other lanes wrote;
        lane 0 does the walls. The same arithmetic in the same order as ``_step``, so the
        state is bitwise the one of the serial launch. Returns (steps done, 1 when the next
        step must rebuild)."""
        self.lane_arrivals[None] = 0
        self.lane_steps[None] = 0
        self.lane_rebuild[None] = 0
        self.lane_stalled[None] = 0
        for t in range(self.lanes * LANE_STRIDE):
            lane = t // LANE_STRIDE
            if t % LANE_STRIDE != 0:
                continue
            chunks = (self.n_chunks + self.lanes - 1) // self.lanes
            first_chunk, end_chunk = lane * chunks, ti.min((lane + 1) * chunks, self.n_chunks)
            lo, hi = ti.min(first_chunk * SUM_CHUNK, self.n), ti.min(end_chunk * SUM_CHUNK, self.n)
            clumps = (self.n_clumps + self.lanes - 1) // self.lanes
            passed = 0
            for _ in range(steps):
                if self.lane_rebuild[None] == 0 and self.lane_stalled[None] == 0:
                    for i in range(lo, hi):
                        self._sphere_rows(i)
                        if ti.static(self.n_faces > 0):
                            self._wall_rows(i)
                    if ti.static(self.n_faces > 0):
                        for c in range(first_chunk, end_chunk):
                            self._sum_wall_chunk(c)
                    passed = self._lane_barrier(passed)
                    moved = 0.0
                    for j in range(lo, hi):
                        self._gather_partners(j)
                        moved = ti.max(moved, self._move_sphere(j))
                    if ti.static(self.n_clumps > 0):
                        passed = self._lane_barrier(passed)
                        for c in range(lane * clumps, ti.min((lane + 1) * clumps, self.n_clumps)):
                            self._move_clump(c)
                        passed = self._lane_barrier(passed)
                        for i in range(lo, hi):
                            moved = ti.max(moved, self._place_member(i))
                    self.lane_moved[lane] = moved
                    passed = self._lane_barrier(passed)
                    if lane == 0:
                        for other in range(self.lanes):
                            self.max_displacement_sq[None] = ti.max(self.max_displacement_sq[None],
                                                                    self.lane_moved[other])
                        if ti.static(self.n_faces > 0):
                            self._combine_wall_chunks()
                        self._servo_walls()
                        self.lane_rebuild[None] = self._move_walls()
                        self.lane_steps[None] = self.lane_steps[None] + 1
                    passed = self._lane_barrier(passed)
        return ti.Vector([self.lane_steps[None], self.lane_rebuild[None]])

    @ti.kernel
    def _advance_serially(self, steps: ti.i32) -> ti.types.vector(2, ti.i32):
        """Up to `steps` steps in one launch on one thread, for samples so small that starting
        a parallel loop costs more than its work; stops after a step that asks for a rebuild.
        Returns (steps done, 1 when the next step must rebuild)."""
        done, rebuild = 0, 0
        ti.loop_config(serialize=True)
        for _ in range(steps):
            if rebuild == 0:
                rebuild = self._step()
                done += 1
        return ti.Vector([done, rebuild])

    def _advance_steps(self, steps: int) -> None:
        while steps > 0:
            if self._need_rebuild:
                self.rebuild_neighbors()
            if self.launch == "serial":
                done, rebuild = (int(v) for v in self._advance_serially(steps))
            elif self.launch == "lanes":
                done, rebuild = (int(v) for v in self._advance_in_lanes(steps))
                if self.lane_stalled[None]:
                    raise RuntimeError(f"the {self.lanes} stepping lanes stalled at step {self.step_count + done}: "
                                       "a thread did not reach a barrier (too few CPU threads?)")
            else:
                done, rebuild = 1, self._advance()
            for _ in range(done):
                self.time += self.dt
            self.step_count += done
            self._need_rebuild = bool(rebuild)
            steps -= done

    # ------------------------------------------------------------------ public API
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
        """Raise InstabilityError when a position or velocity is NaN or infinite."""
        if not self._all_finite():
            raise InstabilityError(
                f"the state became NaN or infinite at step {self.step_count} (t = {self.time:.6g} s): "
                f"the time step {self.dt:.3g} s is probably too large for the stiffness or the overlaps")

    def set_cohesion_now(self) -> None:
        """Bond every touching contact whose material pair is cohesive (YADE setCohesionNow)."""
        if self._need_rebuild:
            self.rebuild_neighbors()
        self._bond_touching()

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
        clump[np.isin(clump, ids)] = -1
        count[ids] = 0
        self.clump.from_numpy(clump)
        self.member_count.from_numpy(count)
        self._need_rebuild = True

    def set_cohesion_on_new_contacts(self, enabled: bool) -> None:
        """Bond every new cohesive contact from now on (YADE setCohesionOnNewContacts)."""
        self.bond_new[None] = int(enabled)

    def set_velocity(self, ids, velocity=None, angular_velocity=None) -> None:
        """Set the velocity (m/s) and/or angular velocity (rad/s) of spheres `ids`."""
        ids = np.atleast_1d(ids)
        for field_, value in ((self.velocity, velocity), (self.angular_velocity, angular_velocity)):
            if value is not None:
                arr = field_.to_numpy()
                arr[ids] = value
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

    def wall_velocities(self) -> np.ndarray:
        """(B, 3) current wall velocities (m/s)."""
        return self.wall_velocity.to_numpy()[: len(self.wall_names)]

    def wall_forces(self) -> np.ndarray:
        """(B, 3) net force (N) the spheres exert on each wall body, from the last step."""
        return self.wall_force.to_numpy()[: len(self.wall_names)]

    def wall_torques(self) -> np.ndarray:
        """(B, 3) net torque (N m) on each wall body about its (moving) reference point."""
        return self.wall_torque.to_numpy()[: len(self.wall_names)]

    def wall_displacements(self) -> np.ndarray:
        """(B, 3) displacement (m) of each wall body since the start."""
        return self.wall_displacement.to_numpy()[: len(self.wall_names)]

    def positions(self) -> np.ndarray:
        return self.position.to_numpy()

    def velocities(self) -> np.ndarray:
        return self.velocity.to_numpy()

    def angular_velocities(self) -> np.ndarray:
        return self.angular_velocity.to_numpy()

    def rotations(self) -> np.ndarray:
        """(N, 3) cumulative rotation vectors, sum of w dt (rad)."""
        return self.rotation.to_numpy()

    def orientations(self) -> np.ndarray:
        """(N, 4) unit quaternions (w, x, y, z)."""
        return self.orientation.to_numpy()

    def forces(self) -> np.ndarray:
        """(N, 3) contact force (N) on each sphere from the last step (gravity excluded)."""
        return self.force.to_numpy()

    def torques(self) -> np.ndarray:
        return self.torque.to_numpy()

    def radii(self) -> np.ndarray:
        return self.radius.to_numpy()

    def masses(self) -> np.ndarray:
        return self.mass.to_numpy()

    def inertias(self) -> np.ndarray:
        return self.inertia.to_numpy()

    def _table(self, table, count) -> tuple[np.ndarray, dict]:
        """The touching entries of a packed table (its rows fill its first entries in sphere
        order): their spheres and their fields."""
        counts = count.to_numpy()
        rows = np.repeat(np.arange(self.n), counts)
        data = table.to_numpy(len(rows))
        live = data["touching"] != 0
        return rows[live], {k: v[live] for k, v in data.items()}

    def contacts(self) -> dict[str, np.ndarray]:
        """Current sphere-sphere contacts: id1 < id2, normal (1 to 2), normal_force (N,
        > 0 compression), shear_force, bending_moment, twisting_moment, bonded."""
        rows, d = self._table(self.sphere_contacts, self.sphere_count)
        return {"id1": rows, "id2": d["partner"], "normal": d["normal"], "normal_force": d["normal_force"],
                "shear_force": d["shear_force"], "bending_moment": d["bending_moment"],
                "twisting_moment": d["twisting_moment"], "bonded": d["bonded"].astype(bool)}

    def wall_contacts_table(self) -> dict[str, np.ndarray]:
        """Current sphere-wall contacts: sphere, wall (body index), face, normal (wall to
        sphere), normal_force, shear_force, bending_moment, twisting_moment, bonded."""
        rows, d = self._table(self.wall_contacts, self.wall_count)
        face_body = self.face_body.to_numpy()
        return {"sphere": rows, "wall": face_body[d["partner"]], "face": d["partner"], "normal": d["normal"],
                "normal_force": d["normal_force"], "shear_force": d["shear_force"],
                "bending_moment": d["bending_moment"], "twisting_moment": d["twisting_moment"],
                "bonded": d["bonded"].astype(bool)}

    def clump_state(self) -> dict[str, np.ndarray]:
        """Per clump: position (centre of mass, m), velocity, angular_velocity (global,
        rad/s), angular_momentum (N m s), orientation (w, x, y, z), rotation (cumulative
        rotation vector, rad), mass (kg), principal_inertia (kg m2)."""
        k = self.n_clumps
        return {"position": self.clump_position.to_numpy()[:k], "velocity": self.clump_velocity.to_numpy()[:k],
                "angular_velocity": self.clump_angular_velocity.to_numpy()[:k],
                "angular_momentum": self.clump_angular_momentum.to_numpy()[:k],
                "orientation": self.clump_orientation.to_numpy()[:k],
                "rotation": self.clump_rotation.to_numpy()[:k], "mass": self.clump_mass.to_numpy()[:k],
                "principal_inertia": self.clump_inertia.to_numpy()[:k]}

    def packing(self):
        """The current spheres as a Packing (clump ids in the fifth column)."""
        from tidem.packing import Packing
        return Packing(self.positions(), self.radii(), self.clump.to_numpy())

    def unbalanced_force(self) -> float:
        """YADE's unbalancedForce over the free spheres (-): mean |contact force +
        weight| / mean |contact force| over the contacts; inf with no contacts."""
        free = self.clump.to_numpy() < 0
        net = self.forces()[free] + self.masses()[free, None] * np.asarray(self.scene.gravity)
        c = self.contacts()
        if not len(c["normal_force"]) or not free.any():
            return math.inf
        contact = np.linalg.norm(c["normal_force"][:, None] * c["normal"] + c["shear_force"], axis=1)
        return float(np.mean(np.linalg.norm(net, axis=1)) / max(np.mean(contact), 1e-300))

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy (J) of free spheres and clumps (not
        the released ones), real masses."""
        free = self.clump.to_numpy() < 0
        m, inertia = self.masses()[free], self.inertias()[free]
        v, w = self.velocities()[free], self.angular_velocities()[free]
        energy = 0.5 * np.sum(m * np.sum(v * v, 1)) + 0.5 * np.sum(inertia * np.sum(w * w, 1))
        if self.n_clumps:
            c = self.clump_state()
            whole = self.member_count.to_numpy()[:self.n_clumps] > 0
            energy += 0.5 * np.sum((c["mass"] * np.sum(c["velocity"] ** 2, 1))[whole])
            energy += 0.5 * np.sum(np.sum(c["angular_momentum"] * c["angular_velocity"], 1)[whole])
        return float(energy)
