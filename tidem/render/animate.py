"""Animations of the shear from a run's snapshots: one frame per snapshot, written as
GIF and MP4 through imageio (MP4 needs imageio-ffmpeg)."""
from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import matplotlib.pyplot as plt
import numpy as np

from tidem.analysis import snapshot as snapshot_io
from tidem.io.atomic import atomic_path
from tidem.render.views import camera_for, colouring, figure_pixels, render


def frames(test_dir: Path, field: str, view: str, width: int = 480) -> list[np.ndarray]:
    """(H, W, 3) uint8 frames of every snapshot of a normal stress's folder; the colour
    limits of a field are those of the last snapshot, kept over the whole animation."""
    from tidem.render.raster import SphereRaster
    paths = snapshot_io.in_run(test_dir)
    if not paths:
        raise ValueError(f"{test_dir}: no snapshots to animate")
    start, end = snapshot_io.read(paths[0]), snapshot_io.read(paths[-1])

    def strain_field(path):
        fields = test_dir / "analysis" / "fields" / path.name
        return np.load(fields)["volumetric_strain"] if field == "volumetric_strain" else None

    limits = colouring(field, end, start, strain_field(paths[-1])).limits
    camera, _ = camera_for(end, view, width)  # the largest extent of the moved box
    raster, images = SphereRaster(camera.width, camera.height, len(end["radius"])), []
    for path in paths:
        snap = snapshot_io.read(path)
        fig = render(snap, colouring(field, snap, start, strain_field(path), limits), view, width, raster, camera)
        images.append(figure_pixels(fig))
        plt.close(fig)
    return images


def write_animation(images: list[np.ndarray], path: Path, fps: float = 4.0) -> Path:
    """Write frames as a GIF (.gif) or an MP4 (.mp4, H.264 through ffmpeg), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: an animation is .gif or .mp4")
    with atomic_path(path, suffix=".tmp" + suffix) as tmp:
        if suffix == ".gif":
            imageio.mimsave(tmp, images, duration=1.0 / fps, loop=0)
        else:
            even = [im[: im.shape[0] // 2 * 2, : im.shape[1] // 2 * 2] for im in images]  # H.264: even sizes
            imageio.mimsave(tmp, even, fps=fps, macro_block_size=1)
    return path
