"""`tidem gallery`: the repository's renders/ folder, a small gallery of the quick cases
(each run into runs/<case> unless a finished run is there already)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from tidem.case import load_case

QUICK_CASES = (None, "cases/srm-quick.toml")  # None: the embedded default soil-quick
KEPT = ("plots/shear_curves.png", "plots/envelope.png", "renders/{s}kPa_3d_material.png",
        "renders/{s}kPa_cutaway_block.png", "renders/{s}kPa_section_rotation.png",
        "renders/{s}kPa_section_rotation.gif", "renders/{s}kPa_section_volumetric_strain.png",
        "plots/rose_{s}kPa.png", "plots/volumetric_strain_{s}kPa.png", "plots/shear_surface_{s}kPa.png")


def make_gallery(out: Path = Path("renders"), runs: Path = Path("runs"), cases=QUICK_CASES,
                 quiet: bool = False) -> list[Path]:
    """Run (or reuse a finished run of) each case, copy its gallery pictures into out/<case name>/; returns them."""
    from tidem.protocol.pipeline import report_stages, run_and_report
    copied = []
    for case_file in cases:
        case = load_case(case_file)
        run_dir = runs / case.name
        if (run_dir / "summary.json").exists():  # finished: the analyses and pictures of the current code
            report_stages(run_dir)
        else:
            run_and_report(case, run_dir, quiet=quiet)
        sigma = min(json.loads((run_dir / "summary.json").read_text())["tests"], key=lambda t: t["sigma_n"])["sigma_n"]
        target = out / case.name
        target.mkdir(parents=True, exist_ok=True)
        for name in KEPT:
            source = run_dir / name.format(s=f"{sigma / 1e3:g}")
            if source.exists():
                shutil.copyfile(source, target / source.name)
                copied.append(target / source.name)
    return copied
