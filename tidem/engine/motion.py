"""Motion: spheres, clumps and walls advance by one time step.

Spheres: leapfrog with local non-viscous damping (YADE's NewtonIntegrator); clumps: the
same translation and the aspherical rotation step from the angular momentum, their members
placed rigidly; walls: servo-controlled ones set their speed from the force error, then
every wall moves by its velocity, and the step says whether the next must rebuild the rows.
"""
import taichi as ti

from tidem.engine.integrator import (aspherical_rotation_step, damped, damped_torque, rotate_quaternion,
                                    rotation_matrix)
from tidem.engine.types import vec3


class Motion:
    """The step's motion phases (a part of :class:`tidem.engine.simulation.Simulation`)."""

    @ti.func
    def _move_sphere(self, j):
        """Sphere j takes its partners' shares, then its wall contacts' force, and moves;
        returns its squared displacement since the last rebuild (m^2; 0 for a frozen member's)."""
        moved = 0.0
        if self._is_active(j):
            self._gather_partners(j)
            if ti.static(self.n_faces > 0):
                if self.wall_count[j] > 0:  # without wall entries the share is zero
                    self.force[j] = self.force[j] + self.wall_share_force[j]
                    self.torque[j] = self.torque[j] + self.wall_share_torque[j]
            moved = self._integrate_sphere(j)
        return moved

    @ti.func
    def _integrate_sphere(self, i):
        """Leapfrog of free sphere i under its contact force, gravity and damping; returns its
        squared displacement since the last rebuild (m^2; 0 for a clump member)."""
        dt, gravity = self._dt_of_sphere(i), self.gravity[None]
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
    def _move_clump(self, c):
        # a released clump (release_clumps) stays where it was, and so does a frozen member's
        if self.member_count[c] > 0 and self._is_active(self.member_first[c]):
            self._gather_clump_forces(c)
            self._integrate_clump(c)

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
        dt, gravity = self._dt_of_sphere(self.member_first[c]), self.gravity[None]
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
        if c >= 0 and self._is_active(i):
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
            ti.atomic_max(self.max_displacement_sq[self.member[i]], self._place_member(i))

    @ti.func
    def _servo_walls(self):
        """Servo-controlled walls, a PI law on the force error e (N) along the servo axis
        (the direction that unloads the wall): speed = g e / (k dt) + sum of h e / (k dt)
        over the steps (k: the wall's contact stiffness, N/m), both terms capped; the
        integral term removes the lag of a proportional servo behind a steady motion
        such as dilation."""
        ti.loop_config(serialize=True)
        for b in range(self.n_walls):
            dt = self.dt_now[self.wall_member[b]]
            if self.servo_on[b] != 0 and self._member_is_active(self.wall_member[b]):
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
    def _update_walls(self) -> ti.i32:
        """The walls' force sums, servo and motion; returns 1 when the next step must rebuild."""
        if ti.static(self.n_faces > 0):
            self._combine_wall_chunks()
        self._servo_walls()
        return self._move_walls()

    @ti.func
    def _move_walls(self) -> ti.i32:
        """Every wall moves by its velocity; each member whose spheres or walls moved more than
        its skin allows since its last rebuild is marked in rebuild_request. Returns 1 when
        some member is marked."""
        ti.loop_config(serialize=True)
        for t in range(self.n_tris):
            if self._member_is_active(self.wall_member[self.tri_body[t]]):
                shift = self.wall_velocity[self.tri_body[t]] * self.dt_now[self.wall_member[self.tri_body[t]]]
                for k in ti.static(range(3)):
                    self.tri_vertex[k][t] = self.tri_vertex[k][t] + shift
        ti.loop_config(serialize=True)
        for m in range(self.n_members):
            self.member_wall_step[m] = 0.0
        ti.loop_config(serialize=True)
        for b in range(self.n_walls):
            m = self.wall_member[b]
            if self._member_is_active(self.wall_member[b]):
                step = self.wall_velocity[b] * self.dt_now[m]
                self.wall_displacement[b] = self.wall_displacement[b] + step
                self.wall_reference[b] = self.wall_reference[b] + step
                self.member_wall_step[m] = ti.max(self.member_wall_step[m], step.norm())
        rebuild = 0
        ti.loop_config(serialize=True)
        for m in range(self.n_members):
            self.max_wall_displacement[m] = self.max_wall_displacement[m] + self.member_wall_step[m]
            d, skin = ti.sqrt(self.max_displacement_sq[m]), self.member_skin[m]
            request = int(2.0 * d > skin or d + self.max_wall_displacement[m] > skin)
            self.rebuild_request[m] = request
            rebuild = ti.max(rebuild, request)
        return rebuild
