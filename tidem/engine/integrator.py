"""Leapfrog helpers: YADE's local non-viscous damping and the quaternion update."""
import taichi as ti

from tidem.engine.types import quat, real, vec3


@ti.func
def damped(acceleration: vec3, velocity: vec3, dt: real, damping: real) -> vec3:
    """Local non-viscous damping (YADE cundallDamp2nd), per component:
    a_i <- a_i (1 - damping sign(a_i (v_i + dt/2 a_i)))."""
    out = acceleration
    for k in ti.static(range(3)):
        out[k] *= 1.0 - damping * ti.math.sign(acceleration[k] * (velocity[k] + 0.5 * dt * acceleration[k]))
    return out


SMALL_ROTATION_SQ = 1e-4  # below this squared angle (rad^2) the half-angle series are exact in float64


@ti.func
def rotate_quaternion(q: quat, rotation: vec3) -> quat:
    """q rotated by the rotation vector `rotation` (rad, global frame): exp(rotation/2) q, renormalised.

    dq = (cos(a/2), sin(a/2)/a rotation), a = |rotation|; below a = 0.01 rad (every step of
    a stable DEM run) cos(a/2) and sin(a/2)/a come from their series to a^4, whose first
    dropped terms (a^6/46080, a^6/645120) are below float64's rounding."""
    angle_sq = rotation.norm_sqr()
    out = q
    if angle_sq > 0.0:
        c, s = 0.0, 0.0
        if angle_sq < SMALL_ROTATION_SQ:
            c = 1.0 - angle_sq / 8.0 + angle_sq * angle_sq / 384.0
            s = 0.5 - angle_sq / 48.0 + angle_sq * angle_sq / 3840.0
        else:
            angle = ti.sqrt(angle_sq)
            c = ti.cos(0.5 * angle)
            s = ti.sin(0.5 * angle) / angle
        dq = quat(c, rotation[0] * s, rotation[1] * s, rotation[2] * s)
        out = quat_multiply(dq, q)
        out = out / out.norm()
    return out


@ti.func
def quat_multiply(a: quat, b: quat) -> quat:
    """Hamilton product a b of quaternions (w, x, y, z)."""
    return quat(a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


@ti.func
def rotation_matrix(q: quat):
    """3x3 rotation of the unit quaternion q (body frame to global frame)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ti.Matrix([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]], dt=real)


@ti.func
def damped_torque(torque: vec3, angular_velocity: vec3, damping: real) -> vec3:
    """Local damping of an aspherical body's torque (YADE cundallDamp1st):
    M_i <- M_i (1 - damping sign(M_i w_i))."""
    out = torque
    for k in ti.static(range(3)):
        out[k] *= 1.0 - damping * ti.math.sign(torque[k] * angular_velocity[k])
    return out


@ti.func
def aspherical_rotation_step(q: quat, angular_momentum: vec3, torque: vec3, inertia: vec3, dt: real):
    """Leapfrog rotation of a rigid body from its global angular momentum (the scheme of
    YADE's exactAsphericalRot): L(n) = L(n-1/2) + dt/2 M estimates the body rates at n,
    which carry q to n+1/2; L(n+1/2) = L(n-1/2) + dt M, taken into the body frame of
    q(n+1/2) (YADE uses q(n) there), gives the rates that carry q from n to n+1.
    inertia: principal moments (kg m2). Returns (q, L, w global)."""
    to_body = rotation_matrix(q).transpose()
    w_body_n = (to_body @ (angular_momentum + 0.5 * dt * torque)) / inertia
    q_half = q + 0.5 * dt * 0.5 * quat_multiply(q, quat(0.0, w_body_n[0], w_body_n[1], w_body_n[2]))
    angular_momentum = angular_momentum + dt * torque
    w_body_half = (rotation_matrix(q_half / q_half.norm()).transpose() @ angular_momentum) / inertia
    q_next = q + dt * 0.5 * quat_multiply(q_half, quat(0.0, w_body_half[0], w_body_half[1], w_body_half[2]))
    q_next = q_next / q_next.norm()
    w_global = rotation_matrix(q_next) @ w_body_half
    return q_next, angular_momentum, w_global
