"""The simulation's Taichi fields: declared once from the scene, with their initial values.

The spheres are kept in the order of Scene.sphere_order: by default sorted by grid cell
(tidem.io.packing.cell_order, clumps kept whole), so that contact partners lie near each other
in memory and the CPU lanes share few contacts, whatever order the scene lists them in; the
read-back (tidem/engine/readback.py) returns them in the scene's order.

A write to a Taichi field closes the tree of the fields declared so far, and a process
may hold 512 trees; so a Simulation declares every field first and writes their initial
values last (:meth:`FieldAllocation._write_initial_values`), making one tree.

:data:`STATE_FIELDS` names the fields that hold the state a run changes (a checkpoint
saves them): everything else is either given by the scene (radii, masses, materials, the
walls' faces) or scratch that each step or rebuild writes before it reads it.
"""
import math

import numpy as np
import taichi as ti

from tidem.engine import field_copy
from tidem.engine.contact_law import PairParameters
from tidem.engine.forces import SUM_CHUNK
from tidem.engine.history import HistoryTable
from tidem.engine.scene import Scene
from tidem.engine.types import real, vec3
from tidem.io.packing import cell_order

STATE_FIELDS = (
    # spheres (position_at_rebuild: where the rebuild test measures the moves from)
    "position", "velocity", "angular_velocity", "orientation", "rotation", "force", "torque", "clump",
    "position_at_rebuild",
    # clumps (member_count is 0 for a released clump)
    "clump_position", "clump_velocity", "clump_angular_velocity", "clump_angular_momentum",
    "clump_orientation", "clump_force", "clump_torque", "clump_rotation", "member_count",
    # the contact rows with their histories, and the partner lists that gather the shares
    "sphere_contacts", "sphere_start", "sphere_count", "wall_contacts", "wall_start", "wall_count",
    "partner_entries", "partner_start", "partner_count",
    # walls and their servos
    "tri_vertex", "wall_velocity", "wall_force", "wall_torque", "wall_stiffness", "wall_reference",
    "wall_displacement", "servo_on", "servo_axis", "servo_target", "servo_max_speed", "servo_gain",
    "servo_integral_gain", "servo_integral",
    # the rebuild test and the run-time settings
    "max_displacement_sq", "max_wall_displacement", "dt_now", "damping", "gravity", "bond_new", "member_active",
)


def state_fields(sim) -> dict:
    """The fields of STATE_FIELDS by name; a contact table's parts as <table>_<part>
    (tidem/engine/history.py), the wall triangles' corners as tri_vertex.<k>."""
    return _expanded({name: getattr(sim, name) for name in STATE_FIELDS})


def all_fields(sim) -> dict:
    """Every Taichi field the simulation holds, named as :func:`state_fields` names them."""
    fields = {name: value for name, value in vars(sim).items()
              if isinstance(value, (ti.ScalarField, ti.MatrixField, ti.StructField, HistoryTable, list))}
    return _expanded(fields)


def _expanded(fields: dict) -> dict:
    out = {}
    for name, value in fields.items():
        if isinstance(value, HistoryTable):
            out.update({f"{name}_{part}": field for part, field in value.parts.items()})
        elif isinstance(value, list):
            out.update({f"{name}.{k}": field for k, field in enumerate(value)
                        if isinstance(field, (ti.ScalarField, ti.MatrixField))})
        else:
            out[name] = value
    return out


class FieldAllocation:
    """Declares the fields of a :class:`tidem.engine.simulation.Simulation` from its scene."""

    def _allocate(self, scene: Scene, spheres: dict) -> None:
        """Every field of the scene's spheres (`spheres`: Scene.sphere_arrays), materials,
        walls, clumps, contact tables and run-time settings (their initial values kept for
        _write_initial_values)."""
        self._initial_values = []  # see _initially
        # the engine's order of the spheres (Scene.sphere_order): row k holds the scene's
        # sphere sphere_order[k]; the scene's sphere i is row sphere_rank[i]
        self.sphere_order = np.concatenate([self._member_order(spheres, a, b) for a, b in
                                            zip(self.member_bounds[:-1], self.member_bounds[1:])])
        self.sphere_rank = np.argsort(self.sphere_order)
        spheres = {key: values[self.sphere_order] for key, values in spheres.items()}
        mats = scene.materials.arrays()
        self._allocate_spheres(spheres, mats)
        self._allocate_materials(mats)
        self._allocate_walls(scene)
        self._allocate_clumps(scene, spheres)
        self._allocate_tables(mats)
        self._allocate_settings(scene)
        self._allocate_members()

    def _member_order(self, spheres: dict, first: int, end: int) -> np.ndarray:
        """The engine's order of the spheres [first, end) of one member (each member is sorted
        on its own, as it would be alone)."""
        if self.scene.sphere_order == "given":
            return np.arange(first, end)
        part = slice(first, end)
        return first + cell_order(spheres["position"][part], spheres["radius"][part], spheres["clump"][part])

    def _allocate_members(self) -> None:
        """Per member of an ensemble (tidem/engine/scene.py, Member; one for a plain scene):
        each sphere's and wall's member, the members' faces and wall-sum chunks, time steps,
        skins and largest radii, the rebuild test's and the neighbour grid's values."""
        k, n = self.n_members, self.n
        self.member = ti.field(ti.i32, shape=n)
        self._initially(self.member, np.repeat(np.arange(k), np.diff(self.member_bounds)).astype(np.int32))
        self.member_face_first = ti.field(ti.i32, shape=k + 1)
        self._initially(self.member_face_first, np.array(self.member_faces, np.int32))
        self.member_chunk_first = ti.field(ti.i32, shape=k + 1)
        self._initially(self.member_chunk_first, np.array(self._member_chunks, np.int32))
        self.member_active = ti.field(ti.i32, shape=k)  # 0: the member is frozen (its protocol has finished)
        self._initially(self.member_active, np.ones(k, np.int32))
        self.dt_now = ti.field(real, shape=k)
        self._initially(self.dt_now, np.array(self.member_dt))
        self.member_skin = ti.field(real, shape=k)
        self._initially(self.member_skin, np.array([m.skin for m in self.members]))
        self.member_max_radius_now = ti.field(real, shape=k)
        self._initially(self.member_max_radius_now, np.array(self.member_max_radius))
        self.max_displacement_sq = ti.field(real, shape=k)  # largest squared sphere move since the rebuild (m^2)
        self.max_wall_displacement = ti.field(real, shape=k)  # sum over the steps of the largest wall move (m)
        self.member_wall_step = ti.field(real, shape=k)  # scratch: this step's largest wall move (m)
        self.rebuild_request = ti.field(ti.i32, shape=k)  # 1: the member's next step must rebuild its rows
        self.rebuilding = ti.field(ti.i32, shape=k)  # 1: the rebuild under way rebuilds the member's rows
        self._initially(self.rebuilding, np.ones(k, np.int32))
        # the neighbour grid of each member (tidem/engine/neighbors.py), its cells after the members' before
        capacity = 2 * np.diff(self.member_bounds) + 64
        self.n_cells_max = int(capacity.sum())
        self.cell_count = ti.field(ti.i32, shape=self.n_cells_max)
        self.cell_start = ti.field(ti.i32, shape=self.n_cells_max)
        self.cell_fill = ti.field(ti.i32, shape=self.n_cells_max)
        self.grid_capacity = ti.field(ti.i32, shape=k)
        self._initially(self.grid_capacity, capacity.astype(np.int32))
        self.grid_first_cell = ti.field(ti.i32, shape=k)
        self._initially(self.grid_first_cell, np.concatenate([[0], np.cumsum(capacity)[:-1]]).astype(np.int32))
        self.grid_origin = vec3.field(shape=k)
        self.grid_cell = ti.field(real, shape=k)
        self.grid_dims = ti.Vector.field(3, ti.i32, shape=k)
        self.lower = vec3.field(shape=k)
        self.upper = vec3.field(shape=k)

    def _allocate_spheres(self, spheres: dict, mats: dict) -> None:
        n = self.n
        radius = spheres["radius"]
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

    def _allocate_materials(self, mats: dict) -> None:
        m = len(mats["young"])
        self.young = ti.field(real, shape=m)
        self.poisson = ti.field(real, shape=m)
        self._initially(self.young, mats["young"])
        self._initially(self.poisson, mats["poisson"])
        self.pair = PairParameters.field(shape=(m, m))
        self._initially(self.pair, {k: mats[k] for k in PairParameters.members.keys()})

    def _allocate_tables(self, mats: dict) -> None:
        """The packed contact tables (tidem/engine/neighbors.py), the per-entry force shares
        and the neighbour grid."""
        n = self.n
        pool, wall_pool = n * self.k_spheres, n * self.k_walls
        # a part of the history that no material pair can give (moments, bonds) is not stored
        moments, bonds = bool(mats["moment_law"].any()), bool(mats["cohesive"].any())
        self.sphere_contacts = HistoryTable(pool, moments, bonds)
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
        self.cell_members = ti.field(ti.i32, shape=n)

    def _allocate_settings(self, scene: Scene) -> None:
        """Run-time settings (0-d fields: kernels take no arguments, launches stay cheap)."""
        self.damping = ti.field(real, shape=())
        self.gravity = vec3.field(shape=())
        self.bond_new = ti.field(ti.i32, shape=())
        self._initially(self.damping, scene.damping)
        self._initially(self.gravity, vec3(*scene.gravity))
        self._initially(self.bond_new, int(scene.cohesion_on_new_contacts))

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
        tri_v, tri_body, face_first, face_count, face_body, face_normal, face_slack = [], [], [], [], [], [], []
        wall_member = np.zeros(max(len(walls), 1), np.int32)
        for m, member in enumerate(self.members):
            wall_member[member.wall_first:member.wall_first + member.wall_count] = m
        for b, wall in enumerate(walls):
            for group in wall.faces():
                face_first.append(len(tri_v))
                face_count.append(len(group))
                face_body.append(b)
                tri = wall.vertices[wall.triangles[group[0]]]
                normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
                face_normal.append(normal / np.linalg.norm(normal))
                corners = wall.vertices[wall.triangles[group].ravel()]
                face_slack.append(float(np.max(np.abs((corners - tri[0]) @ face_normal[-1]))))
                for t in group:
                    tri_v.append(wall.vertices[wall.triangles[t]])
                    tri_body.append(b)
        # a member's faces are contiguous (its walls are): the first of each member, then the end
        self.member_faces = np.searchsorted(wall_member[np.array(face_body, np.int64)],
                                             np.arange(self.n_members + 1)).tolist()
        self.n_walls = nb = max(len(walls), 1)
        self.n_faces = len(face_first)
        self.n_tris = nt = max(len(tri_v), 1)
        nf = max(self.n_faces, 1)
        self.tri_vertex = [vec3.field(shape=nt) for _ in range(3)]
        self.tri_body = ti.field(ti.i32, shape=nt)
        self.face_first = ti.field(ti.i32, shape=nf)
        self.face_tri_count = ti.field(ti.i32, shape=nf)
        self.face_body = ti.field(ti.i32, shape=nf)
        self.face_normal = vec3.field(shape=nf)  # the normal of the face's first triangle
        # the farthest of the face's corners from that triangle's plane (m; 0 for a flat face,
        # which trimesh's facets are to within its tolerance): see NeighborSearch._may_reach_face
        self.face_plane_slack = ti.field(real, shape=nf)
        self.wall_velocity = vec3.field(shape=nb)
        self.wall_force = vec3.field(shape=nb)
        self.wall_torque = vec3.field(shape=nb)
        self.wall_reference = vec3.field(shape=nb)
        self.wall_displacement = vec3.field(shape=nb)  # total since start (m)
        self.wall_material = ti.field(ti.i32, shape=nb)
        self.wall_stiffness = ti.field(real, shape=nb)  # sum of kn of the wall's contacts (N/m)
        # each member's spheres in chunks of SUM_CHUNK from its first (see forces._sum_wall_chunk)
        chunk_first = [np.arange(a, b, SUM_CHUNK) for a, b in zip(self.member_bounds[:-1], self.member_bounds[1:])]
        self._member_chunks = np.concatenate([[0], np.cumsum([len(c) for c in chunk_first])]).tolist()
        starts = np.concatenate(chunk_first)
        self.n_chunks = chunks = len(starts)
        self.chunk_first = ti.field(ti.i32, shape=chunks)
        self.chunk_end = ti.field(ti.i32, shape=chunks)
        self._initially(self.chunk_first, starts.astype(np.int32))
        member_end = np.repeat(self.member_bounds[1:], [len(c) for c in chunk_first])
        self._initially(self.chunk_end, np.minimum(starts + SUM_CHUNK, member_end).astype(np.int32))
        self.wall_member = ti.field(ti.i32, shape=nb)
        self._initially(self.wall_member, wall_member)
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
            self._initially(self.face_plane_slack, np.array(face_slack))
            self._initially(self.wall_velocity, np.array([w.velocity for w in walls], float))
            self._initially(self.wall_reference, np.array([w.reference_point for w in walls]))
            self._initially(self.wall_material, np.array([w.material for w in walls], np.int32))

    def _initially(self, field, values) -> None:
        """Give `field` its initial values once every field of the simulation is declared: a
        write to a field closes Taichi's tree of the fields declared so far, and a process may
        hold 512 trees; so each Simulation makes one."""
        self._initial_values.append((field, values))

    def _write_initial_values(self) -> None:
        """Write every field's initial value, once all the fields are declared, in one kernel
        (tidem/engine/field_copy.py: a from_numpy per field compiled a kernel for each)."""
        field_copy.write(self._initial_values)
        del self._initial_values
