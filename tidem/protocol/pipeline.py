"""The whole job of `tidem run`: the direct shear test, then the analyses of its
snapshots, the figures, the renders and the report, each stage reading the files
the one before wrote (so each can be re-run alone: `tidem analyze`, `tidem render`)."""
from __future__ import annotations

from pathlib import Path

from tidem.case import Case

NO_SNAPSHOTS = ("the analyses (rotation, Voronoi strain, fabric, shear surface) and the renders: the run wrote no "
                "snapshots ([test] snapshot_every_strain = 0)")  # what a run without snapshots skips, and why


def run_and_report(case: Case, out: Path, normal_stresses_kpa=None, quiet: bool = False, resume: bool = False,
                   render: bool = True, observed=None, ensemble: bool | None = None) -> dict:
    """run_case, then report_stages; returns the final summary."""
    from tidem.protocol.runner import run_case
    run_case(case, out, normal_stresses_kpa, quiet=quiet, resume=resume, ensemble=ensemble)
    return report_stages(out, render=render, observed=observed)


def report_stages(run_dir: Path, render: bool = True, observed=None) -> dict:
    """On a finished run: the analyses (when it has snapshots), with
    observed curves (tidem.lab.observed.Observed) the comparison in summary.json's "observed",
    the figures and (render) the renders and the report; returns the updated summary.
    A stage that cannot run is named with its reason in summary.json's "skipped" (the
    report shows it); the report is written whenever `render` asks for it, with what the run has."""
    import json

    from tidem.analysis import snapshot as snapshot_io
    from tidem.analysis.analyze import analyze_run
    from tidem.io.atomic import atomic_write_text
    from tidem.lab.observed import compared_to_observed, run_curves
    from tidem.report.plots import all_plots
    from tidem.lab.specimen import runs_state
    run_dir = Path(run_dir)
    summary_file = run_dir / "summary.json"
    snapshots = snapshot_io.run_has_snapshots(run_dir)
    if snapshots:
        analyze_run(run_dir)
    summary = json.loads(summary_file.read_text())
    if observed is not None:
        summary["observed"] = compared_to_observed([run_curves(run_dir)], observed)
        summary["observed_specimens"] = runs_state(observed, [summary["sample"]])
    summary["skipped"] = [] if snapshots else [NO_SNAPSHOTS]
    atomic_write_text(summary_file, json.dumps(summary, indent=2, default=float))
    all_plots(run_dir, observed=observed)
    if render and snapshots:
        from tidem.render.run_renders import render_run
        render_run(run_dir)
    elif render:
        from tidem.report.html import write_report
        write_report(run_dir)
    return json.loads(summary_file.read_text())

