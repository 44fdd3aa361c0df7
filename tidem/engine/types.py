"""Taichi value types shared by the engine kernels (SI units, float64)."""
import taichi as ti

real = ti.f64
vec3 = ti.types.vector(3, real)
quat = ti.types.vector(4, real)  # (w, x, y, z)


@ti.dataclass
class ContactHistory:
    """State of one potential contact that must survive neighbour-list rebuilds.

    partner: the other sphere (sphere-sphere table) or wall face (wall table);
    touching: 1 while the bodies overlap or are bonded; bonded: 1 while the
    cohesive bond is intact; normal: contact normal of the last step, from body
    1 to body 2; normal_force: Fn (N, > 0 in compression); shear_force: Fs (N,
    YADE sign: body 1 receives -Fs); bending_moment: Mb (N m); twisting_moment:
    scalar Mt (N m) along the normal; normal_adhesion, shear_adhesion: a_n, a_s
    (N); plastic_normal_disp: u_np (m) of non-fragile bonds.
    """

    partner: ti.i32
    touching: ti.i32
    bonded: ti.i32
    normal: vec3
    normal_force: real
    shear_force: vec3
    bending_moment: vec3
    twisting_moment: real
    normal_adhesion: real
    shear_adhesion: real
    plastic_normal_disp: real


@ti.dataclass
class ContactPhysics:
    """Contact constants of one pair (Ip2): stiffnesses kn, ks (N/m), kr, ktw
    (N m/rad), tan_friction (-), max_roll, max_twist (m, < 0 = elastic),
    normal_adhesion, shear_adhesion (N) a bond would get, flags."""

    kn: real
    ks: real
    kr: real
    ktw: real
    tan_friction: real
    max_roll: real
    max_twist: real
    normal_adhesion: real
    shear_adhesion: real
    cohesive: ti.i32
    fragile: ti.i32
    moment_law: ti.i32
