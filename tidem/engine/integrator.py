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


@ti.func
def rotate_quaternion(q: quat, rotation: vec3) -> quat:
    """q rotated by the rotation vector `rotation` (rad, global frame): exp(rotation/2) q, renormalised."""
    angle = rotation.norm()
    out = q
    if angle > 0.0:
        axis = rotation / angle
        s = ti.sin(0.5 * angle)
        dq = quat(ti.cos(0.5 * angle), axis[0] * s, axis[1] * s, axis[2] * s)
        out = quat(dq[0] * q[0] - dq[1] * q[1] - dq[2] * q[2] - dq[3] * q[3],
                   dq[0] * q[1] + dq[1] * q[0] + dq[2] * q[3] - dq[3] * q[2],
                   dq[0] * q[2] - dq[1] * q[3] + dq[2] * q[0] + dq[3] * q[1],
                   dq[0] * q[3] + dq[1] * q[2] - dq[2] * q[1] + dq[3] * q[0])
        out = out / out.norm()
    return out
