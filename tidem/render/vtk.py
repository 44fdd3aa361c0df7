"""VTK files of a run's snapshots for ParaView (through meshio): per snapshot the
spheres as points with their fields (``particles_<snapshot>.vtu``: radius, clump,
velocity, displacement and rotation since the start of the shear, volumetric strain
when analysed) and the moved box as quads (``box_<snapshot>.vtu``), and a ``.pvd``
collection indexing them by shear strain. In ParaView: open ``particles.pvd``, apply
Glyph (sphere, scale by radius, factor 2)."""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from tidem.analysis import snapshot as snapshot_io
from tidem.io.atomic import atomic_path, atomic_write_text
from tidem.render.views import _box_corners


def _box_mesh(snap: dict) -> meshio.Mesh:
    points, quads = [], []
    for low, high in _box_corners(snap):
        base = len(points)
        points += [[x, y, z] for z in (low[2], high[2]) for y in (low[1], high[1]) for x in (low[0], high[0])]
        # faces of the half box (corner k: x bit 0, y bit 1, z bit 2)
        quads += [[base + a for a in face] for face in ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6),
                                                         (0, 2, 6, 4), (1, 3, 7, 5))]
    return meshio.Mesh(np.array(points, float), [("quad", np.array(quads))])


def write_vtk(test_dir: Path, out_dir: Path | None = None) -> list[Path]:
    """The VTK files of every snapshot of a normal stress's folder (default into
    test_dir/vtk); returns the two .pvd files."""
    paths = snapshot_io.in_run(test_dir)
    if not paths:
        raise ValueError(f"{test_dir}: no snapshots to export")
    out_dir = Path(out_dir or test_dir / "vtk")
    out_dir.mkdir(parents=True, exist_ok=True)
    start = snapshot_io.read(paths[0])
    entries = []
    for path in paths:
        snap = snapshot_io.read(path)
        n = len(snap["radius"])
        data = {"radius": snap["radius"], "clump": snap["clump"].astype(np.int32), "velocity": snap["velocity"],
                "displacement": snap["position"] - start["position"],
                "rotation": snap["rotation"] - start["rotation"]}
        fields = test_dir / "analysis" / "fields" / path.name
        if fields.exists():
            with np.load(fields) as f:
                data["volumetric_strain"] = f["volumetric_strain"]
                data["cell_volume"] = f["cell_volume"]
        particles = meshio.Mesh(snap["position"], [("vertex", np.arange(n).reshape(-1, 1))], point_data=data)
        stem = path.stem
        for name, mesh in ((f"particles_{stem}.vtu", particles), (f"box_{stem}.vtu", _box_mesh(snap))):
            with atomic_path(out_dir / name, suffix=".tmp.vtu") as tmp:
                meshio.write(tmp, mesh, file_format="vtu")
        entries.append((float(snap["shear_strain"]), stem))
    written = []
    for kind in ("particles", "box"):
        rows = "\n".join(f'    <DataSet timestep="{strain:.6g}" file={quoteattr(f"{kind}_{stem}.vtu")}/>'
                         for strain, stem in entries)
        text = (f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n{rows}\n'
                f'  </Collection>\n</VTKFile>\n')
        atomic_write_text(out_dir / f"{kind}.pvd", text)
        written.append(out_dir / f"{kind}.pvd")
    return written
