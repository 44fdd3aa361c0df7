"""The split shear box of docs/reference/protocol.md as facet wall bodies.

Interior [0, L] x [0, W] x [0, top]; the shear plane at z = H/2. The lower box
(floor and four sides up to the plane) moves -x, the upper box (four sides
above the plane and the top platen) +x. Two horizontal plates at the plane
close the overhangs: at +x one reaches out from the lower box's +x side (and
moves with the lower box), at -x one reaches out from the upper box's -x side
(and moves with the upper box).
"""
from __future__ import annotations

from dataclasses import dataclass

from tidem.engine import walls
from tidem.engine.walls import WallBody

LOWER = ("floor", "lower_x0", "lower_x1", "lower_y0", "lower_y1", "plate_x1")
UPPER = ("platen", "upper_x0", "upper_x1", "upper_y0", "upper_y1", "plate_x0")


@dataclass(frozen=True)
class ShearBox:
    """length L (x), width W (y), height H of the box (m), top: height of the upper
    sides (m, >= the sample), overhang: length of the closing plates (m), gap: the
    opening between the halves (m): the lower box ends gap/2 below the shear plane,
    the upper box begins gap/2 above it."""

    length: float
    width: float
    height: float
    top: float
    overhang: float
    gap: float = 0.0

    @property
    def shear_plane(self) -> float:
        return self.height / 2

    @property
    def area(self) -> float:
        return self.length * self.width

    def wall_bodies(self, material: int, platen_height: float) -> list[WallBody]:
        """The twelve wall bodies, named as in LOWER and UPPER; the platen at platen_height."""
        L, W, top, o = self.length, self.width, self.top, self.overhang
        low, high = self.shear_plane - self.gap / 2, self.shear_plane + self.gap / 2
        rect = walls.rectangle
        # each plate and platen spans a little beyond the box so no edge is ever open
        m = 0.02 * max(L, W)
        return [
            rect("floor", (-o, -m, 0), (L + 2 * o, 0, 0), (0, W + 2 * m, 0), material),
            rect("lower_x0", (0, -m, 0), (0, W + 2 * m, 0), (0, 0, low), material),
            rect("lower_x1", (L, -m, 0), (0, W + 2 * m, 0), (0, 0, low), material),
            rect("lower_y0", (-o, 0, 0), (L + 2 * o, 0, 0), (0, 0, low), material),
            rect("lower_y1", (-o, W, 0), (L + 2 * o, 0, 0), (0, 0, low), material),
            rect("plate_x1", (L, -m, low), (o, 0, 0), (0, W + 2 * m, 0), material),
            rect("platen", (-o, -m, platen_height), (L + 2 * o, 0, 0), (0, W + 2 * m, 0), material),
            rect("upper_x0", (0, -m, high), (0, W + 2 * m, 0), (0, 0, top - high), material),
            rect("upper_x1", (L, -m, high), (0, W + 2 * m, 0), (0, 0, top - high), material),
            rect("upper_y0", (-o, 0, high), (L + 2 * o, 0, 0), (0, 0, top - high), material),
            rect("upper_y1", (-o, W, high), (L + 2 * o, 0, 0), (0, 0, top - high), material),
            rect("plate_x0", (-o, -m, high), (o, 0, 0), (0, W + 2 * m, 0), material),
        ]
