"""Neighbour search: the packed contact rows of each sphere, rebuilt from a cell grid.

Contact history lives in the rows of two tables (sphere-sphere, j > i; and sphere-wall
face), so a rebuild keeps every entry that carries history and only appends new
candidates: nothing is lost, and a full table stops the run with a CapacityError naming
the capacity. The rows are packed (sphere i's entries are ``sphere_start[i] + [0,
sphere_count[i])``, and ``wall_start`` / ``wall_count`` for the wall table, rows in sphere
order, no empty slots between them), so a step streams through contiguous memory; the
partner lists that gather each sphere's shares are packed the same way. A rebuild counts
each row, places the rows by a prefix sum, then writes them (history first) and adopts
them. The cells' members are sorted, so the rows come out in the same order on every run.
"""
import numpy as np
import taichi as ti

from tidem.engine.errors import CapacityError
from tidem.engine.types import ContactHistory, vec3

ivec3 = ti.types.vector(3, ti.i32)


class NeighborSearch:
    """The rebuild of the contact rows (a part of :class:`tidem.engine.simulation.Simulation`)."""

    @ti.kernel
    def _grid(self):
        """Each member's bounds and neighbour grid: cells of side its largest diameter plus its
        skin, grown by 1.25 until they fit the member's share of the cell arrays."""
        ti.loop_config(serialize=True)
        for m in range(self.n_members):
            self.lower[m] = vec3(1e300, 1e300, 1e300)
            self.upper[m] = vec3(-1e300, -1e300, -1e300)
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            m = self.member[i]
            ti.atomic_min(self.lower[m], self.position[i])
            ti.atomic_max(self.upper[m], self.position[i])
        ti.loop_config(serialize=True)
        for m in range(self.n_members):
            r = self.member_max_radius_now[m]
            lower, upper = self.lower[m] - r, self.upper[m] + r
            cell = 2.0 * r + self.member_skin[m]
            extent = ti.max(upper - lower, cell)
            while ti.ceil(extent[0] / cell) * ti.ceil(extent[1] / cell) * ti.ceil(extent[2] / cell) \
                    > self.grid_capacity[m]:
                cell *= 1.25
            self.grid_origin[m] = lower
            self.grid_cell[m] = cell
            self.grid_dims[m] = ti.cast(ti.ceil(extent / cell), ti.i32)

    @ti.func
    def _cell_of(self, p, m):
        """The cell (3 indices) of member m's grid that holds point p."""
        dims = self.grid_dims[m]
        c = ti.cast(ti.floor((p - self.grid_origin[m]) / self.grid_cell[m]), ti.i32)
        return ti.math.clamp(c, ivec3(0, 0, 0), dims - 1)

    @ti.func
    def _cell_id(self, c, m):
        """The index in the cell arrays of cell c of member m's grid."""
        dims = self.grid_dims[m]
        return self.grid_first_cell[m] + (c[0] * dims[1] + c[1]) * dims[2] + c[2]

    @ti.kernel
    def _bin_spheres(self):
        ti.loop_config(serialize=self.serial_loops)
        for c in range(self.n_cells_max):
            self.cell_count[c] = 0
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            m = self.member[i]
            c = self._cell_id(self._cell_of(self.position[i], m), m)
            ti.atomic_add(self.cell_count[c], 1)
        ti.loop_config(serialize=True)
        for c in range(self.n_cells_max):
            self.cell_start[c] = 0 if c == 0 else self.cell_start[c - 1] + self.cell_count[c - 1]
        ti.loop_config(serialize=self.serial_loops)
        for c in range(self.n_cells_max):
            self.cell_fill[c] = self.cell_start[c]
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            m = self.member[i]
            c = self._cell_id(self._cell_of(self.position[i], m), m)
            slot = ti.atomic_add(self.cell_fill[c], 1)
            self.cell_members[slot] = i
        ti.loop_config(serialize=self.serial_loops)
        for c in range(self.n_cells_max):  # sorted members: rows come out in the same order on every run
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
    def _sphere_candidates(self, i, row: ti.template(), first, kept, write: ti.template()):
        """Sphere i's new sphere candidates: spheres j > i of its member (not of its clump)
        within the radii plus the member's skin that its old row does not keep, in cell
        order. Returns kept plus their number; with write, they are appended to row[first + kept:]."""
        filled = kept
        pi = self.position[i]
        m = self.member[i]
        dims, skin = self.grid_dims[m], self.member_skin[m]
        ci = self._cell_of(pi, m)
        for o in range(27):
            cj = ci + ivec3(o // 9 - 1, (o // 3) % 3 - 1, o % 3 - 1)
            if all(cj >= 0) and all(cj < dims):
                c = self._cell_id(cj, m)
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
    def _wall_candidates(self, i, row: ti.template(), first, kept, write: ti.template()):
        """Sphere i's new wall candidates: its member's faces within its radius plus the
        member's skin that its old row does not keep, in face order (returns and writes as
        _sphere_candidates)."""
        filled = kept
        m = self.member[i]
        skin = self.member_skin[m]
        for f in range(self.member_face_first[m], self.member_face_first[m + 1]):
            if self._may_reach_face(i, f, self.radius[i] + skin):
                if (self.position[i] - self._face_point(i, f)).norm() < self.radius[i] + skin:
                    filled = self._offer(self.wall_contacts, self.wall_start, self.wall_count, i, f, row, first,
                                         filled, write)
        return filled

    @ti.func
    def _may_reach_face(self, i, f, reach):
        """False when sphere i's centre lies farther than reach (m) from the plane of face f's
        first triangle, by more than the face's corners stray from that plane and a rounding
        margin: no point of the face is then within reach, and its nearest point (a search of
        its triangles) need not be found. Walls translate only, so the plane's normal and the
        slack stay as built. The test skips only faces the exact test would reject, so the rows
        come out as before."""
        v0 = self.tri_vertex[0][self.face_first[f]]
        plane_distance = ti.abs(self.face_normal[f].dot(self.position[i] - v0))
        return plane_distance <= reach * (1.0 + 1e-9) + self.face_plane_slack[f]

    @ti.func
    def _candidates(self, walls: ti.template(), i, first, kept, write: ti.template()):
        filled = 0
        if ti.static(walls):
            filled = self._wall_candidates(i, self.rebuilt_contacts, first, kept, write)
        else:
            filled = self._sphere_candidates(i, self.rebuilt_contacts, first, kept, write)
        return filled

    @ti.kernel
    def _count_rows(self, table: ti.template(), start: ti.template(), count: ti.template(),
                    walls: ti.template()) -> ti.i32:
        """Each rebuilt row's length (kept history plus new candidates; a row of a member that
        this rebuild leaves as it was keeps every entry) and first entry (rows packed in
        sphere order); returns the entries in all."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            if self.rebuilding[self.member[i]] != 0:
                kept = 0
                for e in range(start[i], start[i] + count[i]):
                    if self._carries_history(table.load(e)):
                        kept += 1
                self.rebuilt_count[i] = self._candidates(walls, i, 0, kept, False)
            else:
                self.rebuilt_count[i] = count[i]
        total = 0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            self.rebuilt_start[i] = total
            total += self.rebuilt_count[i]
        return total

    @ti.kernel
    def _fill_rows(self, table: ti.template(), start: ti.template(), count: ti.template(), walls: ti.template(),
                   total: ti.i32):
        """Write the rebuilt rows (history first, then the new candidates; the rows this
        rebuild leaves as they were, copied whole) and adopt them."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            first = self.rebuilt_start[i]
            if self.rebuilding[self.member[i]] != 0:
                kept = self._copy_history(table, start[i], count[i], self.rebuilt_contacts, first)
                self._candidates(walls, i, first, kept, True)
            else:
                for s in range(count[i]):
                    self.rebuilt_contacts.store(first + s, table.load(start[i] + s))
        ti.loop_config(serialize=self.serial_loops)
        for e in range(total):
            table.store(e, self.rebuilt_contacts.load(e))
        ti.loop_config(serialize=self.serial_loops)
        for i in range(self.n):
            start[i] = self.rebuilt_start[i]
            count[i] = self.rebuilt_count[i]

    def _rebuild_rows(self, walls: bool) -> None:
        """Rebuild one packed table's rows, or stop with a CapacityError before writing any."""
        table, start, count = ((self.wall_contacts, self.wall_start, self.wall_count) if walls else
                               (self.sphere_contacts, self.sphere_start, self.sphere_count))
        total = self._count_rows(table, start, count, walls)
        capacity = table.capacity
        if total > capacity:
            name, option, per_sphere = (("sphere-wall", "max_wall_contacts", self.k_walls) if walls else
                                        ("sphere-sphere", "max_neighbors", self.k_spheres))
            raise CapacityError(
                f"the {name} contact table is full: its rows need {total} entries but the capacity is {capacity} "
                f"({per_sphere} per sphere on average); raise Scene.{option} (e.g. to {int(1.5 * total / self.n) + 1})")
        self._fill_rows(table, start, count, walls, total)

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
            if self.rebuilding[self.member[i]] != 0:
                self.position_at_rebuild[i] = self.position[i]
        ti.loop_config(serialize=True)
        for m in range(self.n_members):
            if self.rebuilding[m] != 0:
                self.max_displacement_sq[m] = 0.0
                self.max_wall_displacement[m] = 0.0

    def rebuild_neighbors(self) -> None:
        """Rebuild both contact tables' rows now, keeping every contact's history."""
        self._need_rebuild[:] = True
        self._rebuild_flagged()

    def _rebuild_flagged(self) -> None:
        """Rebuild the rows of the members marked in _need_rebuild; the others' rows stay as
        they are, as they would in a simulation of that member alone."""
        if self.n_members > 1:  # one member is always rebuilt (rebuilding holds 1 from the start)
            self.rebuilding.from_numpy(self._need_rebuild.astype(np.int32))
        self._grid()
        self._bin_spheres()
        self._rebuild_rows(False)
        self._build_partner_rows()
        if self.n_faces:
            self._rebuild_rows(True)
        self._mark_rebuilt()
        self.rebuild_count += 1
        self._need_rebuild[:] = False
        if self.stepping == "auto" and self.lanes:
            self._choose_launch()
