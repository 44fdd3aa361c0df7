"""Cameras: a ray for each pixel, perspective or orthographic, as plain numbers the
render kernels read."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    """eye and target (m), up (a direction), image width and height (pixels);
    perspective: fov_deg, the vertical field of view; orthographic (fov_deg = 0):
    half_height (m), half the height of the view at the target."""

    eye: tuple
    target: tuple
    up: tuple = (0.0, 0.0, 1.0)
    width: int = 640
    height: int = 480
    fov_deg: float = 35.0
    half_height: float = 0.0

    def __post_init__(self):
        if not (self.width >= 1 and self.height >= 1):
            raise ValueError(f"camera: width and height must be >= 1 pixel (got {self.width} x {self.height})")
        if self.fov_deg == 0 and not self.half_height > 0:
            raise ValueError("camera: an orthographic camera (fov_deg = 0) needs half_height > 0 m")
        if not 0 <= self.fov_deg < 170:
            raise ValueError(f"camera: fov_deg must be in [0, 170) (got {self.fov_deg})")

    @property
    def orthographic(self) -> bool:
        return self.fov_deg == 0

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit forward, right and up vectors of the view."""
        forward = np.asarray(self.target, float) - np.asarray(self.eye, float)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, np.asarray(self.up, float))
        if np.linalg.norm(right) < 1e-12:
            raise ValueError("camera: up must not be parallel to the view direction")
        right /= np.linalg.norm(right)
        return forward, right, np.cross(right, forward)

    def pixel_scale(self) -> float:
        """Half the view height: in m at the target (orthographic) or as tan(fov / 2) (perspective)."""
        return self.half_height if self.orthographic else math.tan(math.radians(self.fov_deg) / 2)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(M, 2) pixel coordinates (column, row from the top) of points (M, 3)."""
        forward, right, up = self.basis()
        rel = np.asarray(points, float) - np.asarray(self.eye, float)
        depth = rel @ forward
        scale = self.pixel_scale() * (1.0 if self.orthographic else depth)
        u, v = rel @ right / scale, rel @ up / scale
        half = self.height / 2
        return np.stack([self.width / 2 + u * half, half - v * half], axis=1)


def looking_at_box(lower, upper, width: int = 640, height: int = 480, azimuth_deg: float = -60.0,
                   elevation_deg: float = 25.0, fov_deg: float = 30.0) -> Camera:
    """A perspective camera that frames the box [lower, upper] (m) from the given direction."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    centre = 0.5 * (lower + upper)
    radius = 0.5 * np.linalg.norm(upper - lower)
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    direction = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    distance = 0.9 * radius / math.sin(math.radians(fov_deg) / 2)
    return Camera(tuple(centre + distance * direction), tuple(centre), (0.0, 0.0, 1.0), width, height, fov_deg)


def section_camera(lower, upper, y: float, width: int = 640) -> Camera:
    """An orthographic camera looking along +y at the plane y (m), framing the x-z extent of
    the box [lower, upper]; the image's aspect follows the box's."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    extent_x, extent_z = upper[0] - lower[0], upper[2] - lower[2]
    height = max(1, int(round(width * extent_z / extent_x)))
    centre = (0.5 * (lower[0] + upper[0]), y, 0.5 * (lower[2] + upper[2]))
    eye = (centre[0], lower[1] - 1.0, centre[2])
    return Camera(eye, centre, (0.0, 0.0, 1.0), width, height, fov_deg=0.0, half_height=0.52 * extent_z)
