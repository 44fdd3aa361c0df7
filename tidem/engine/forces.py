"""Contact forces: the contact law on every entry of each sphere's rows, and the sums.

Each sphere sums its own rows' forces; the shares of its partners (``_gather_partners``),
of the walls (``_sum_wall_chunk`` / ``_combine_wall_chunks``) and of clumps are added in a
fixed order, with no floating-point atomics, so a run is bitwise reproducible on any
thread count. The law itself is :mod:`tidem.engine.contact_law`; the contact stiffnesses
(YADE's Ip2) are computed from the two bodies' materials and radii at every step.
"""
import taichi as ti

from tidem.engine.contact_law import (bond, contact_physics, force_on_body1, moment_on_body2,
                                      update_contact)
from tidem.engine.facet_geometry import nearest_on_face
from tidem.engine.types import ContactHistory, vec3

SUM_CHUNK = 256  # spheres per partial sum of the wall forces (a fixed summation order), from a member's first


class ContactForces:
    """The step's contact phase (a part of :class:`tidem.engine.simulation.Simulation`)."""

    @ti.func
    def _dt_of_sphere(self, i):
        """The time step (s) of sphere i's member (one for a plain scene)."""
        m = 0
        if ti.static(self.n_members > 1):
            m = self.member[i]
        return self.dt_now[m]

    @ti.func
    def _is_active(self, i):
        """False for a sphere of a frozen member of an ensemble (Simulation.freeze_member)."""
        return self._member_is_active(self._member_of(i))

    @ti.func
    def _member_is_active(self, m):
        """False for a frozen member m of an ensemble (always True in a plain scene)."""
        active = True
        if ti.static(self.n_members > 1):
            active = self.member_active[m] != 0
        return active

    @ti.func
    def _contact_rows(self, i):
        """Sphere i's sphere rows, then its wall rows (none for a frozen member's sphere)."""
        if self._is_active(i):
            self._sphere_rows(i)
            if ti.static(self.n_faces > 0):
                self._wall_rows(i)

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
        dt, bond_new = self._dt_of_sphere(i), self.bond_new[None]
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
        dt, bond_new = self._dt_of_sphere(i), self.bond_new[None]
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
    def _sum_wall_chunk(self, c):
        """The wall sums of the spheres of chunk c (its entries in row order)."""
        for b in range(self.n_walls):
            self.wall_partial_force[c, b] = vec3(0.0, 0.0, 0.0)
            self.wall_partial_torque[c, b] = vec3(0.0, 0.0, 0.0)
            self.wall_partial_stiffness[c, b] = 0.0
        for i in range(self.chunk_first[c], self.chunk_end[c]):
            for e in range(self.wall_start[i], self.wall_start[i] + self.wall_count[i]):
                if self.wall_entry_stiffness[e] > 0.0:  # touching (the others add exact zeros)
                    b = self.face_body[self.wall_contacts.partner(e)]
                    self.wall_partial_force[c, b] = self.wall_partial_force[c, b] + self.wall_entry_force[e]
                    self.wall_partial_torque[c, b] = self.wall_partial_torque[c, b] + self.wall_entry_torque[e]
                    self.wall_partial_stiffness[c, b] = self.wall_partial_stiffness[c, b] + self.wall_entry_stiffness[e]

    @ti.func
    def _combine_wall_chunks(self):
        """Each wall's sums: the partial sums of its member's chunks in chunk order."""
        ti.loop_config(serialize=True)
        for b in range(self.n_walls):
            force, torque, stiffness = vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0), 0.0
            m = self.wall_member[b]
            for c in range(self.member_chunk_first[m], self.member_chunk_first[m + 1]):
                force += self.wall_partial_force[c, b]
                torque += self.wall_partial_torque[c, b]
                stiffness += self.wall_partial_stiffness[c, b]
            self.wall_force[b] = force
            self.wall_torque[b] = torque
            self.wall_stiffness[b] = stiffness

    @ti.kernel
    def _bond_touching(self, first: ti.i32, end: ti.i32):
        """Bond every overlapping (or already touching) contact of a cohesive pair of the
        spheres [first, end) (a member's, tidem/engine/scene.py)."""
        ti.loop_config(serialize=self.serial_loops)
        for i in range(first, end):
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
