"""All renders of a run: per normal stress the pictures at the end of the shear
(3D, cut-away, cross-sections coloured by rotation, volumetric strain and
displacement) and its VTK files; for the lowest normal stress (the paper's Fig. 11
and 13 use the lowest) the animations of the shear; then the HTML report."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from tidem.analysis import snapshot as snapshot_io
from tidem.render.animate import frames, write_animation
from tidem.render.views import colouring, render, save
from tidem.render.vtk import write_vtk
from tidem.report.html import write_report

PICTURES = (("material", "3d"), ("block", "cutaway"), ("rotation", "section"), ("volumetric_strain", "section"),
            ("displacement", "section"))
ANIMATIONS = (("rotation", "section"), ("volumetric_strain", "section"), ("material", "3d"))


def render_run(run_dir: Path, width: int = 640, animate: bool = True, vtk: bool = True) -> dict[str, list[Path]]:
    """Pictures into RUN_DIR/renders, VTK into sigma_*/vtk, the report RUN_DIR/report.html;
    returns the paths written by kind."""
    run_dir = Path(run_dir)
    out = run_dir / "renders"
    out.mkdir(exist_ok=True)
    tests = sorted((float(f.name.removeprefix("sigma_")), f) for f in run_dir.glob("sigma_*") if snapshot_io.in_run(f))
    written = {"pictures": [], "animations": [], "vtk": []}
    for k, (sigma, folder) in enumerate(tests):
        paths = snapshot_io.in_run(folder)
        start, end = snapshot_io.read(paths[0]), snapshot_io.read(paths[-1])
        fields = folder / "analysis" / "fields" / paths[-1].name
        strain = np.load(fields)["volumetric_strain"] if fields.exists() else None
        for field, view in PICTURES:
            if (field == "block" and not (end["clump"] >= 0).any()) or (field == "volumetric_strain" and strain is None):
                continue
            fig = render(end, colouring(field, end, start, strain), view, width,
                         title=f"{sigma:g} kPa, shear strain {100 * float(end['shear_strain']):.1f} %")
            written["pictures"].append(save(fig, out / f"{sigma:g}kPa_{view}_{field}.png"))
        if animate and k == 0:
            for field, view in ANIMATIONS:
                if field == "volumetric_strain" and strain is None:
                    continue
                images = frames(folder, field, view, width=min(width, 480))
                for suffix in (".gif", ".mp4"):
                    written["animations"].append(write_animation(images, out / f"{sigma:g}kPa_{view}_{field}{suffix}"))
        if vtk:
            written["vtk"] += write_vtk(folder)
    gifs = [p for p in written["animations"] if p.suffix == ".gif"]
    written["report"] = [write_report(run_dir, written["pictures"] + gifs)]
    return written
