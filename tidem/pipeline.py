"""The whole job of `tidem run`: the direct shear test, then the analyses of its
snapshots, the figures, the renders and the report, each stage reading the files
the one before wrote (so each can be re-run alone: `tidem analyze`, `tidem render`)."""
from __future__ import annotations

from pathlib import Path

from tidem.case import Case


def run_and_report(case: Case, out: Path, normal_stresses_kpa=None, quiet: bool = False, resume: bool = False,
                   render: bool = True) -> dict:
    """run_case, then report_stages; returns the final summary."""
    from tidem.protocol.direct_shear import run_case
    run_case(case, out, normal_stresses_kpa, quiet=quiet, resume=resume)
    return report_stages(out, render=render)


def report_stages(run_dir: Path, render: bool = True) -> dict:
    """On a finished run: the analyses (when it has snapshots), the figures and (render) the
    renders and the report; returns the updated summary."""
    import json

    from tidem.analysis import snapshot as snapshot_io
    from tidem.analysis.analyze import analyze_run
    from tidem.report.plots import all_plots
    run_dir = Path(run_dir)
    snapshots = any(snapshot_io.in_run(f) for f in run_dir.glob("sigma_*"))
    if snapshots:
        analyze_run(run_dir)
    all_plots(run_dir)
    if render and snapshots:
        from tidem.render.run_renders import render_run
        render_run(run_dir)
    return json.loads((run_dir / "summary.json").read_text())
