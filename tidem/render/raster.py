"""Sphere rendering as Taichi kernels: each sphere is splatted over the pixels of its
screen bounds, each pixel's ray is intersected exactly with it, and the nearest
hit wins a depth buffer (three passes: nearest depth, its sphere, its shade).
No display, no Vulkan, no GPU: it runs on the CPU backend and the same on CUDA.

A clipping plane n . x <= offset keeps one side: a sphere cut by it shows its cut
face, a flat disk facing the plane's normal (cross-sections and cut-away views).
Shading: ambient 0.35 plus 0.65 x Lambert from a light at the camera; background white.
"""

import numpy as np
import taichi as ti

from tidem.engine.types import real, vec3
from tidem.render.camera import Camera

FAR = 1e30


@ti.data_oriented
class SphereRaster:
    """Depth buffer of one image size and sphere buffers of `capacity` spheres, reused over
    frames (the kernels are compiled for these fields: a larger scene needs a new raster)."""

    def __init__(self, width: int, height: int, capacity: int):
        self.width, self.height, self.capacity = width, height, max(int(capacity), 1)
        self.depth = ti.field(real, shape=(width, height))
        self.owner = ti.field(ti.i32, shape=(width, height))
        self.rgb = vec3.field(shape=(width, height))
        self.center = vec3.field(shape=self.capacity)
        self.radius = ti.field(real, shape=self.capacity)
        self.colour = vec3.field(shape=self.capacity)

    def render(self, camera: Camera, centers: np.ndarray, radii: np.ndarray, colours: np.ndarray,
               clip=None, section: bool = False):
        """RGB image (H, W, 3) uint8 and depth (H, W) float (distance along the view
        direction, m; inf where no sphere) of spheres (N, 3) m, (N,) m, colours (N, 3) in
        [0, 1]; clip: (normal, offset) keeps n . x <= offset, None keeps everything;
        section: only the cut faces (the disks in the clipping plane) are drawn."""
        if (camera.width, camera.height) != (self.width, self.height):
            raise ValueError(f"camera is {camera.width} x {camera.height} pixels, this raster "
                             f"{self.width} x {self.height}")
        n = len(radii)
        if n > self.capacity:
            raise ValueError(f"{n} spheres: this raster holds at most {self.capacity}; make a larger one")
        pad = self.capacity - n
        self.center.from_numpy(np.pad(np.asarray(centers, np.float64).reshape(-1, 3), ((0, pad), (0, 0))))
        self.radius.from_numpy(np.pad(np.asarray(radii, np.float64), (0, pad)))
        self.colour.from_numpy(np.pad(np.asarray(colours, np.float64).reshape(-1, 3), ((0, pad), (0, 0))))
        forward, right, up = camera.basis()
        normal, offset, clipped = (np.zeros(3), 0.0, 0) if clip is None else (np.asarray(clip[0], float),
                                                                                 float(clip[1]), 2 if section else 1)
        args = (n, vec3(*camera.eye), vec3(*forward), vec3(*right), vec3(*up), camera.pixel_scale(),
                int(camera.orthographic), vec3(*normal), offset, clipped)
        self._clear()
        self._splat(*args, False)
        self._splat(*args, True)
        self._shade(*args)
        rgb = np.clip(self.rgb.to_numpy() * 255.0 + 0.5, 0, 255).astype(np.uint8).transpose(1, 0, 2)
        depth = self.depth.to_numpy().T.astype(float)
        depth[depth >= 0.5 * FAR] = np.inf
        return rgb, depth

    @ti.kernel
    def _clear(self):
        for px, py in self.depth:
            self.depth[px, py] = FAR
            self.owner[px, py] = 2 ** 30
            self.rgb[px, py] = vec3(1.0, 1.0, 1.0)

    @ti.func
    def _ray(self, px, py, eye, forward, right, up, scale, ortho):
        """Origin and unit direction of pixel (px, py), py counted from the top row."""
        half = 0.5 * self.height
        u = (px + 0.5 - 0.5 * self.width) / half
        v = (half - (py + 0.5)) / half
        origin, direction = eye, forward
        if ortho != 0:
            origin = eye + scale * (u * right + v * up)
        else:
            direction = (forward + scale * (u * right + v * up)).normalized()
        return origin, direction

    @ti.func
    def _hit(self, i, origin, direction, normal, offset, clipped):
        """(distance along the ray, surface normal) of sphere i, or FAR: its near surface on the
        kept side (clipped 0: no plane, 1: a plane), else its cut face where the ray crosses the
        plane inside the sphere (clipped 2: only the cut face)."""
        c, r = self.center[i], self.radius[i]
        oc = origin - c
        b = oc.dot(direction)
        disc = b * b - (oc.dot(oc) - r * r)
        t, surface = FAR, vec3(0.0, 0.0, 0.0)
        if disc >= 0.0:
            root = ti.sqrt(disc)
            t_near, t_far = -b - root, -b + root
            if t_near > 0.0:
                p = origin + t_near * direction
                if clipped == 0 or (clipped == 1 and p.dot(normal) <= offset):
                    t, surface = t_near, (p - c) / r
                else:
                    along = direction.dot(normal)
                    if along != 0.0:
                        t_plane = (offset - origin.dot(normal)) / along
                        if t_near < t_plane < t_far:
                            t, surface = t_plane, normal
        return t, surface

    @ti.func
    def _bounds(self, i, eye, forward, right, up, scale, ortho):
        """Pixel rectangle that holds sphere i's image (conservative), empty if behind the eye."""
        c, r = self.center[i], self.radius[i]
        rel = c - eye
        depth = rel.dot(forward)
        half = 0.5 * self.height
        x0, x1, y0, y1 = 0, -1, 0, -1
        if ortho != 0 or depth > r:
            s = scale
            extent = r / scale * half + 2.0
            if ortho == 0:
                s = scale * depth
                extent = 1.25 * r / (ti.sqrt(depth * depth - r * r) * scale) * half + 2.0
            cx = 0.5 * self.width + rel.dot(right) / s * half
            cy = half - rel.dot(up) / s * half
            x0 = ti.max(0, ti.cast(ti.floor(cx - extent), ti.i32))
            x1 = ti.min(self.width - 1, ti.cast(ti.ceil(cx + extent), ti.i32))
            y0 = ti.max(0, ti.cast(ti.floor(cy - extent), ti.i32))
            y1 = ti.min(self.height - 1, ti.cast(ti.ceil(cy + extent), ti.i32))
        return x0, x1, y0, y1

    @ti.kernel
    def _splat(self, n: ti.i32, eye: vec3, forward: vec3, right: vec3, up: vec3, scale: real, ortho: ti.i32,
               normal: vec3, offset: real, clipped: ti.i32, owners: ti.template()):
        """Every sphere over its pixels: the nearest depth (owners False), then, with the depths
        final, the lowest sphere id at that depth (owners True)."""
        for i in range(n):
            x0, x1, y0, y1 = self._bounds(i, eye, forward, right, up, scale, ortho)
            for px in range(x0, x1 + 1):
                for py in range(y0, y1 + 1):
                    origin, direction = self._ray(px, py, eye, forward, right, up, scale, ortho)
                    t, _ = self._hit(i, origin, direction, normal, offset, clipped)
                    if t < FAR:
                        depth = t * direction.dot(forward) + (origin - eye).dot(forward)
                        if ti.static(owners):
                            if depth == self.depth[px, py]:
                                ti.atomic_min(self.owner[px, py], i)
                        else:
                            ti.atomic_min(self.depth[px, py], depth)

    @ti.kernel
    def _shade(self, n: ti.i32, eye: vec3, forward: vec3, right: vec3, up: vec3, scale: real,
               ortho: ti.i32, normal: vec3, offset: real, clipped: ti.i32):
        light = (-forward + 0.4 * up - 0.3 * right).normalized()
        for px, py in self.owner:
            i = self.owner[px, py]
            if i < n:
                origin, direction = self._ray(px, py, eye, forward, right, up, scale, ortho)
                _, surface = self._hit(i, origin, direction, normal, offset, clipped)
                self.rgb[px, py] = self.colour[i] * (0.35 + 0.65 * ti.abs(surface.dot(light)))
