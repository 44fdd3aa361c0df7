"""The cohesive-frictional contact law with moments (YADE CohFrictPhys), as Taichi funcs.

Symbols follow ``docs/reference/contact-law.md``. Body 1 and body 2 of a contact
are two spheres (i < j) or a wall face (1) and a sphere (2); the normal n
points from 1 to 2; penetration > 0 in overlap.

* Ip2 (:func:`contact_physics`): kn = 2 E1 R1 E2 R2 / (E1 R1 + E2 R2),
  ks = 2 (E1 R1 nu1)(E2 R2 nu2) / (E1 R1 nu1 + E2 R2 nu2),
  kr = alphaKr ks R1 R2, ktw = alphaKtw ks R1 R2, a_n = Cn min(R)^2,
  a_s = Cs min(R)^2, maxRoll = min(etaRoll1 R1, etaRoll2 R2).
* Law2 (:func:`update_contact`): Fn = kn (u_n - u_np); Fs rotated into the
  new contact plane, then Fs -= ks du_s; |Fs| <= max(0, a_s + Fn tan(phi));
  Mb -= kr dtheta_bend, Mt -= ktw dtheta_twist, |Mb| <= maxRoll |Fn|,
  |Mt| <= maxTwist |Fn|; fragile bonds break for good on the tensile or the
  shear limit.

The relative velocity at the contact is YADE 2023's (ScGeom::getIncidentVel
with avoidGranularRatcheting): alpha (v2 - v1) + w2 x (-R2 n) - w1 x (R1 n),
alpha = (R1 + R2) / (R1 + R2 - u_n), with constant branch vectors R n; for a
sphere on a wall face it is YADE's facet one: v_sphere - v_wall + w x (-(R - u_n/2) n).

Deviation from YADE, stated: after the small-angle rotation of the stored
shear force and bending moment (YADE's ScGeom::rotate) tidem removes the
component along the new normal, which YADE leaves (a second-order drift).
"""
import taichi as ti

from tidem.engine.types import ContactHistory, ContactPhysics, real, vec3


@ti.dataclass
class PairParameters:
    """Per material pair (a, b) values from :meth:`MaterialTable.arrays`; eta_*
    belong to the side with material a."""

    tan_friction: real
    normal_cohesion: real
    shear_cohesion: real
    alpha_kr: real
    alpha_ktw: real
    eta_roll: real
    eta_twist: real
    cohesive: ti.i32
    fragile: ti.i32
    moment_law: ti.i32


@ti.func
def _series(a: real, b: real) -> real:
    """2 a b / (a + b), 0 if either is 0 (YADE's springs in series)."""
    out = 0.0
    if a > 0.0 and b > 0.0:
        out = 2.0 * a * b / (a + b)
    return out


@ti.func
def _plastic_limit(eta1: real, r1: real, eta2: real, r2: real, enabled: ti.i32) -> real:
    """min(eta1 R1, eta2 R2) when both eta >= 0 and the moment law is on, else -1 (elastic)."""
    out = -1.0
    if enabled != 0 and eta1 >= 0.0 and eta2 >= 0.0:
        out = ti.min(eta1 * r1, eta2 * r2)
    return out


@ti.func
def contact_physics(young1: real, poisson1: real, r1: real, young2: real, poisson2: real, r2: real,
                    p12: PairParameters, p21: PairParameters) -> ContactPhysics:
    """Ip2_CohFrictMat_CohFrictMat_CohFrictPhys for radii r1, r2 (m)."""
    kn = _series(young1 * r1, young2 * r2)
    ks = _series(young1 * r1 * poisson1, young2 * r2 * poisson2)
    r_min = ti.min(r1, r2)
    return ContactPhysics(
        kn=kn, ks=ks,
        kr=p12.alpha_kr * ks * r1 * r2, ktw=p12.alpha_ktw * ks * r1 * r2,
        tan_friction=p12.tan_friction,
        max_roll=_plastic_limit(p12.eta_roll, r1, p21.eta_roll, r2, p12.moment_law),
        max_twist=_plastic_limit(p12.eta_twist, r1, p21.eta_twist, r2, p12.moment_law),
        normal_adhesion=p12.normal_cohesion * r_min * r_min,
        shear_adhesion=p12.shear_cohesion * r_min * r_min,
        cohesive=p12.cohesive, fragile=p12.fragile, moment_law=p12.moment_law)


@ti.func
def rotate_into_plane(v: vec3, old_normal: vec3, normal: vec3, twist_angle: real) -> vec3:
    """Carry a tangential vector of the last step into the current contact plane.

    YADE ScGeom::rotate: v -= v x (n_old x n); v -= v x (twist_angle n); then
    the normal component is removed.
    """
    v = v - v.cross(old_normal.cross(normal))
    v = v - v.cross(twist_angle * normal)
    return v - v.dot(normal) * normal


@ti.func
def bond(h: ContactHistory, phys: ContactPhysics) -> ContactHistory:
    """Create a cohesive bond on a touching contact whose pair is cohesive."""
    if h.touching != 0 and phys.cohesive != 0:
        h.bonded = 1
        h.normal_adhesion = phys.normal_adhesion
        h.shear_adhesion = phys.shear_adhesion
    return h


@ti.func
def _clamp_norm(v: vec3, limit: real) -> vec3:
    """Scale v back to |v| = limit when it exceeds it (limit >= 0)."""
    norm = v.norm()
    if norm > limit:
        v = v * (limit / norm) if norm > 0.0 else v
    return v


@ti.func
def update_contact(h: ContactHistory, phys: ContactPhysics, normal: vec3, penetration: real,
                   relative_velocity: vec3, relative_angular_velocity: vec3, twist_angle: real,
                   dt: real, bond_new: ti.i32) -> ContactHistory:
    """One step of Law2_ScGeom6D_CohFrictPhys_CohesionMoment for one contact.

    relative_velocity: incident velocity of body 2 relative to body 1 at the
    contact (m/s, YADE's alpha-scaled translation plus w x R n); relative_angular_velocity: w2 - w1 (rad/s);
    twist_angle: dt/2 n.(w1 + w2) (rad); bond_new: bond a new cohesive contact.
    Returns the updated history; an erased contact comes back with touching 0.
    """
    out = ContactHistory(partner=h.partner)
    if penetration > 0.0 or h.bonded != 0:
        if h.touching == 0:
            h = ContactHistory(partner=h.partner, touching=1, normal=normal)
            if bond_new != 0:
                h = bond(h, phys)
        fn = phys.kn * (penetration - h.plastic_normal_disp)
        erased = False
        if h.bonded != 0 and -fn > h.normal_adhesion:
            if phys.fragile != 0:
                erased = True  # tensile failure: the bond and the contact are gone
            else:
                fn = -h.normal_adhesion
                h.plastic_normal_disp = penetration + h.normal_adhesion / phys.kn
        if not erased:
            # shear: rotate the stored force, add the elastic increment, Coulomb limit
            fs = rotate_into_plane(h.shear_force, h.normal, normal, twist_angle)
            shear_increment = (relative_velocity - relative_velocity.dot(normal) * normal) * dt
            fs -= phys.ks * shear_increment
            max_fs = ti.max(0.0, h.shear_adhesion + fn * phys.tan_friction)
            if fs.norm() > max_fs:
                if h.bonded != 0 and phys.fragile != 0:
                    h.bonded = 0
                    h.normal_adhesion = 0.0
                    h.shear_adhesion = 0.0
                    max_fs = ti.max(0.0, fn * phys.tan_friction)
                fs = _clamp_norm(fs, max_fs)
            if h.bonded == 0:
                fn = ti.max(fn, 0.0)  # unbonded contacts carry no tension
            # bending and twisting moments, incremental form
            mb = vec3(0.0, 0.0, 0.0)
            mt = 0.0
            if phys.moment_law != 0:
                w_twist = relative_angular_velocity.dot(normal)
                w_bend = relative_angular_velocity - w_twist * normal
                mb = rotate_into_plane(h.bending_moment, h.normal, normal, twist_angle) - phys.kr * w_bend * dt
                mt = h.twisting_moment - phys.ktw * w_twist * dt
                if phys.max_roll >= 0.0:
                    mb = _clamp_norm(mb, phys.max_roll * ti.abs(fn))
                if phys.max_twist >= 0.0:
                    mt = ti.math.clamp(mt, -phys.max_twist * ti.abs(fn), phys.max_twist * ti.abs(fn))
            out = h
            out.normal = normal
            out.normal_force = fn
            out.shear_force = fs
            out.bending_moment = mb
            out.twisting_moment = mt
    return out


@ti.func
def force_on_body1(h: ContactHistory) -> vec3:
    """Contact force on body 1 (N): -(Fn n + Fs); body 2 gets the opposite."""
    return -(h.normal_force * h.normal + h.shear_force)


@ti.func
def moment_on_body2(h: ContactHistory) -> vec3:
    """Contact moment on body 2 (N m): Mb + Mt n; body 1 gets the opposite."""
    return h.bending_moment + h.twisting_moment * h.normal
