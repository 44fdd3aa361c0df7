"""Pictures of a snapshot: a 3D view, a cut-away view (the half y < W/2 removed) and the
middle cross-section (the disks where the plane y = W/2 cuts the spheres, seen along +y), spheres coloured by material, rock block, x displacement,
rotation about y or Voronoi volumetric strain, with the moved box drawn over them and
a colour bar; composed headless with matplotlib (Agg)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tidem.render.camera import looking_at_box, section_camera  # noqa: E402
from tidem.render.colour import block_colours, field_colours, material_colours  # noqa: E402

VIEWS = ("3d", "cutaway", "section")
FIELDS = ("material", "block", "displacement", "rotation", "volumetric_strain")


@dataclass(frozen=True)
class Colouring:
    """Sphere colours and, for a field, its colour map, limits and label."""

    colours: np.ndarray
    cmap: str | None = None
    limits: tuple[float, float] | None = None
    label: str = ""


def colouring(field: str, snap: dict, start: dict | None = None, volumetric_strain: np.ndarray | None = None,
              limits: tuple[float, float] | None = None) -> Colouring:
    """Colours of the snapshot's spheres for `field` (one of FIELDS); displacement and rotation
    are counted from `start` (the snapshot at the start of the shear), volumetric_strain is the
    per-sphere array of the analyses (tidem/analysis/analyze.py fields/)."""
    if field not in FIELDS:
        raise ValueError(f"field {field!r}: choose one of {', '.join(FIELDS)}")
    if field == "material":
        return Colouring(material_colours(snap["clump"]))
    if field == "block":
        return Colouring(block_colours(snap["clump"]))
    if field == "volumetric_strain":
        if volumetric_strain is None:
            raise ValueError("volumetric_strain: run the analyses first (tidem analyze RUN_DIR)")
        values, label, cmap = 100 * volumetric_strain, "Voronoi volumetric strain (%)", "RdBu_r"
    else:
        if start is None:
            raise ValueError(f"{field}: needs the snapshot at the start of the shear")
        if field == "displacement":
            values = 1e3 * (snap["position"][:, 0] - start["position"][:, 0])
            label, cmap = "x displacement (mm)", "coolwarm"
        else:
            values = np.degrees(snap["rotation"][:, 1] - start["rotation"][:, 1])
            label, cmap = "rotation about y (deg)", "PuOr"
    colours, used = field_colours(values, cmap, limits, symmetric=True)
    return Colouring(colours, cmap, used, label)


def _box_corners(snap: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """[min, max] corners of the lower and the upper half box (m) as moved at the snapshot."""
    w, z0, plane, z1 = float(snap["width"]), float(snap["floor_z"]), float(snap["shear_plane_z"]), float(snap["platen_z"])
    (lx0, lx1), (ux0, ux1) = snap["lower_x"], snap["upper_x"]
    return [(np.array([lx0, 0, z0]), np.array([lx1, w, plane])), (np.array([ux0, 0, plane]), np.array([ux1, w, z1]))]


def _edges(lower: np.ndarray, upper: np.ndarray) -> list[np.ndarray]:
    corners = np.array([[x, y, z] for x in (lower[0], upper[0]) for y in (lower[1], upper[1])
                        for z in (lower[2], upper[2])])
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    return [corners[[a, b]] for a, b in pairs]


def camera_for(snap: dict, view: str = "3d", width: int = 640):
    """(camera, clipping plane or None) that frame the snapshot's moved box in `view`."""
    if view not in VIEWS:
        raise ValueError(f"view {view!r}: choose one of {', '.join(VIEWS)}")
    boxes = _box_corners(snap)
    lower = np.min([b[0] for b in boxes], axis=0)
    upper = np.max([b[1] for b in boxes], axis=0)
    middle = 0.5 * float(snap["width"])
    keep_back_half = ((0.0, -1.0, 0.0), -middle)  # keep y >= W/2: the cut faces look at the camera
    if view == "section":
        return section_camera(lower, upper, middle, width), keep_back_half
    camera = looking_at_box(lower, upper, width, int(0.75 * width))
    return camera, keep_back_half if view == "cutaway" else None


def render(snap: dict, colours: Colouring, view: str = "3d", width: int = 640, raster=None, camera=None,
           title: str = "") -> plt.Figure:
    """A matplotlib Figure of the snapshot in `view` (one of VIEWS) with the box outline and,
    for a field, a colour bar; camera: the view's camera (default camera_for this snapshot);
    raster: a SphereRaster of the camera's size and enough capacity to reuse."""
    from tidem.render.raster import SphereRaster
    framed, clip = camera_for(snap, view, width)
    camera = camera or framed
    boxes = _box_corners(snap)
    middle = 0.5 * float(snap["width"])
    shown = np.ones(len(snap["radius"]), bool)
    if view == "section":  # only the spheres the plane cuts: their cut disks
        shown = np.abs(snap["position"][:, 1] - middle) < snap["radius"]
    raster = raster or SphereRaster(camera.width, camera.height, int(shown.sum()))
    image, _ = raster.render(camera, snap["position"][shown], snap["radius"][shown], colours.colours[shown], clip,
                             section=view == "section")
    fig, ax = plt.subplots(figsize=(camera.width / 100 + (1.4 if colours.cmap else 0.2), camera.height / 100 + 0.5))
    ax.imshow(image)
    for corner_low, corner_high in boxes:
        for edge in _edges(corner_low, corner_high):
            if view == "section" and np.any(edge[:, 1] > 0):  # the section shows the box's x-z outline once
                continue
            pixels = camera.project(edge)
            ax.plot(pixels[:, 0], pixels[:, 1], color="0.2", lw=0.8)
    ax.set_xlim(0, camera.width)
    ax.set_ylim(camera.height, 0)
    ax.set_axis_off()
    if colours.cmap:
        mappable = plt.cm.ScalarMappable(matplotlib.colors.Normalize(*colours.limits), colours.cmap)
        fig.colorbar(mappable, ax=ax, label=colours.label, shrink=0.8)
    ax.set_title(title or f"shear strain {100 * float(snap['shear_strain']):.1f} %", fontsize="medium")
    return fig


def figure_pixels(fig: plt.Figure) -> np.ndarray:
    """(H, W, 3) uint8 of a drawn figure (for animations)."""
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def save(fig: plt.Figure, path: Path) -> Path:
    """Write the figure as a PNG atomically and close it."""
    from tidem.io.atomic import atomic_path
    with atomic_path(path, suffix=".tmp.png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path
