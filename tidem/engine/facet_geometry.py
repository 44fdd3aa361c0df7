"""Closest point of a sphere centre on a triangle (face, edge or vertex region)."""
import taichi as ti

from tidem.engine.types import vec3


@ti.func
def closest_point_on_triangle(p: vec3, a: vec3, b: vec3, c: vec3) -> vec3:
    """Point of triangle abc nearest to p, by Voronoi regions of the vertices,
    edges and face (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = ab.dot(ap)
    d2 = ac.dot(ap)
    bp = p - b
    d3 = ab.dot(bp)
    d4 = ac.dot(bp)
    cp = p - c
    d5 = ab.dot(cp)
    d6 = ac.dot(cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    out = vec3(0.0, 0.0, 0.0)
    if d1 <= 0.0 and d2 <= 0.0:
        out = a
    elif d3 >= 0.0 and d4 <= d3:
        out = b
    elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        out = a + (d1 / (d1 - d3)) * ab
    elif d6 >= 0.0 and d5 <= d6:
        out = c
    elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        out = a + (d2 / (d2 - d6)) * ac
    elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        out = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)
    else:
        denom = 1.0 / (va + vb + vc)
        out = a + ab * (vb * denom) + ac * (vc * denom)
    return out


@ti.func
def nearest_on_face(p: vec3, v0: ti.template(), v1: ti.template(), v2: ti.template(),
                    first: ti.i32, count: ti.i32) -> vec3:
    """Nearest point to p over the triangles [first, first + count) of one face."""
    best = closest_point_on_triangle(p, v0[first], v1[first], v2[first])
    best_d2 = (p - best).norm_sqr()
    for t in range(first + 1, first + count):
        q = closest_point_on_triangle(p, v0[t], v1[t], v2[t])
        d2 = (p - q).norm_sqr()
        if d2 < best_d2:
            best = q
            best_d2 = d2
    return best
