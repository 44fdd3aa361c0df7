"""The figures and report of a repeated-specimens run (`tidem run --seeds N`, tidem/protocol/repeated.py):
the curves as a band (the mean over the seeds +- one sample standard deviation, on a common
strain grid), the envelope with every seed's peaks and the 95 % band of the seeds' envelopes,
and OUT/report.html with the statistics, then the first seed's own report sections."""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from tidem.io.atomic import atomic_write_text  # noqa: E402
from tidem.lab.observed import compared_to_observed, run_curves  # noqa: E402
from tidem.report.html import (RESULT_COLUMNS, case_section, html_table, inline_image, observed_section,  # noqa: E402
                               page, specimen_section)
from tidem.lab.specimen import runs_state  # noqa: E402
from tidem.report.plots import save_figure  # noqa: E402

GRID_POINTS = 200


def on_grid(frames: list[pd.DataFrame], column: str) -> tuple[np.ndarray, np.ndarray]:
    """The strain grid (0 to the shortest curve's end) and each curve's column on it (rows)."""
    end = min(float(f["shear_strain"].iloc[-1]) for f in frames)
    grid = np.linspace(0.0, end, GRID_POINTS)
    return grid, np.array([np.interp(grid, f["shear_strain"], f[column]) for f in frames])


def band_curves(seed_dirs: list[Path], out: Path, observed=None) -> plt.Figure:
    """Shear stress (kPa) and normal displacement (mm) against shear strain (%): per normal
    stress the seeds' mean and a band of +- one standard deviation; observed points if given."""
    runs = [run_curves(d) for d in seed_dirs]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 7.2), sharex=True)
    top.set_title(f"{len(runs)} packings: mean and +- 1 standard deviation")
    for sigma in sorted(runs[0]):
        frames = [run[sigma] for run in runs]
        colour = None
        for ax, column, scale in ((top, "shear_stress", 1e-3), (bottom, "normal_disp", 1e3)):
            grid, values = on_grid(frames, column)
            mean, std = scale * values.mean(axis=0), scale * values.std(axis=0, ddof=1)
            line, = ax.plot(100 * grid, mean, color=colour, label=f"{sigma:g} kPa" if ax is top else None)
            colour = line.get_color()
            ax.fill_between(100 * grid, mean - std, mean + std, color=colour, alpha=0.25, lw=0)
        seen = (observed.curves if observed else {}).get(sigma)
        if seen is not None:
            top.plot(100 * seen["shear_strain"], seen["shear_stress"] / 1e3, "o", color=colour, ms=4, mfc="none",
                     label=f"{sigma:g} kPa observed")
            if "normal_disp" in seen:
                bottom.plot(100 * seen["shear_strain"], 1e3 * seen["normal_disp"], "o", color=colour, ms=4,
                            mfc="none")
    top.set_ylabel("shear stress (kPa)")
    bottom.set_ylabel("normal displacement (mm, + dilation)")
    bottom.set_xlabel("shear strain (%)")
    top.legend(title="normal stress", fontsize="small")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return save_figure(fig, out)


def envelope_band(summary: dict, out: Path) -> plt.Figure:
    """Peak against normal stress (kPa): every seed's peaks, their means +- one standard
    deviation, the fit to the means and the 95 % band of the seeds' envelopes."""
    sigma = np.array([t["sigma_n"] for t in summary["tests"]]) / 1e3
    peaks = np.array([[t["peak_shear_stress"] for t in run["tests"]] for run in summary["runs"]]) / 1e3
    env = summary["envelope"]
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    for row in peaks:
        ax.plot(sigma, row, ".", color="0.6")
    ax.errorbar(sigma, peaks.mean(axis=0), yerr=peaks.std(axis=0, ddof=1), fmt="o", capsize=3,
                label=f"mean +- 1 std of {len(peaks)} packings")
    s = np.linspace(0, 1.1 * sigma.max(), 50)
    lines = np.array([[f["cohesion"] / 1e3 + x * math.tan(math.radians(f["friction_deg"])) for x in s]
                      for f in (run["envelope"] for run in summary["runs"])])
    half = stats.t.ppf(0.975, len(lines) - 1) * lines.std(axis=0, ddof=1) / math.sqrt(len(lines))
    fit = env["cohesion"] / 1e3 + s * math.tan(math.radians(env["friction_deg"]))
    c_lo, c_hi = (v / 1e3 for v in env["cohesion_ci95"])
    p_lo, p_hi = env["friction_deg_ci95"]
    ax.plot(s, fit, label=f"c = {env['cohesion'] / 1e3:.1f} [{c_lo:.1f}, {c_hi:.1f}] kPa\n"
                          f"phi = {env['friction_deg']:.1f} [{p_lo:.1f}, {p_hi:.1f}] deg (95 %)")
    ax.fill_between(s, fit - half, fit + half, alpha=0.2, lw=0)
    ax.set_xlabel("normal stress (kPa)")
    ax.set_ylabel("peak shear stress (kPa)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return save_figure(fig, out)


def _pm(test: dict, key: str, scale: float, digits: int) -> str:
    mean, std = test[f"{key}_mean"], test[f"{key}_std"]
    if mean is None:
        return "-"
    return f"{scale * mean:.{digits}f} +- {scale * std:.{digits}f}" if std is not None else f"{scale * mean:.{digits}f}"


def seeds_report(out: Path, observed=None) -> Path:
    """OUT/plots/shear_band.png, OUT/plots/envelope_band.png and OUT/report.html of a seeds run
    (with observed curves: the comparison in summary.json's "observed" and the figures)."""
    out = Path(out)
    summary = json.loads((out / "summary.json").read_text())
    seed_dirs = [out / run["run_dir"] for run in summary["runs"]]
    if observed is not None:
        summary["observed"] = compared_to_observed([run_curves(d) for d in seed_dirs], observed)
        summary["observed_specimens"] = runs_state(observed, [run["sample"] for run in summary["runs"]])
        atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=float))
    (out / "plots").mkdir(exist_ok=True)
    figures = [out / "plots" / "shear_band.png"]
    plt.close(band_curves(seed_dirs, figures[0], observed))
    if summary.get("envelope"):
        figures.append(out / "plots" / "envelope_band.png")
        plt.close(envelope_band(summary, figures[1]))
    n = len(summary["seeds"])
    results = [[f"{t['sigma_n'] / 1e3:g}", _pm(t, "peak_shear_stress", 1e-3, 2), _pm(t, "strain_at_peak", 1, 3),
                _pm(t, "residual_shear_stress", 1e-3, 2), _pm(t, "max_dilation", 1e3, 2)] for t in summary["tests"]]
    samples = [[run["seed"], run["sample"]["spheres"], run["sample"]["blocks"], f"{run['sample']['void_ratio']:.3f}",
                html.escape(run["run_dir"])] for run in summary["runs"]]
    parts = [f"<h1>tidem run: {html.escape(summary['case'])}, {n} packings (seeds "
             f"{', '.join(str(s) for s in summary['seeds'])})</h1>",
             *case_section({"settings": summary["settings"]}),
             html_table(samples, ["seed", "spheres", "rock blocks", "void ratio", "run directory"]),
             "<h2>Results: mean +- sample standard deviation over the packings</h2>",
             html_table(results, RESULT_COLUMNS),
             inline_image(figures[0], "shear curves: mean and band of +- 1 standard deviation")]
    if summary.get("observed"):
        parts += observed_section(summary["observed"])
    if summary.get("observed_specimens"):
        parts += specimen_section(summary["observed_specimens"])
    env = summary.get("envelope")
    if env:
        parts += ["<h2>Mohr-Coulomb envelope</h2>",
                  f"<p>fit to the mean peaks: c = {env['cohesion'] / 1e3:.2f} kPa (95 % interval "
                  f"{env['cohesion_ci95'][0] / 1e3:.2f} to {env['cohesion_ci95'][1] / 1e3:.2f}, std over the packings "
                  f"{env['cohesion_std'] / 1e3:.2f}), phi = {env['friction_deg']:.1f} deg (95 % interval "
                  f"{env['friction_deg_ci95'][0]:.1f} to {env['friction_deg_ci95'][1]:.1f}, std "
                  f"{env['friction_deg_std']:.1f})</p>", inline_image(figures[1], "envelope of the packings")]
    zones = [[f"{t['sigma_n'] / 1e3:g}"] + [_zone(a, key) for key in ("rotation_zone_width", "dilation_zone_width")]
             for t in summary["tests"] if (a := t.get("analysis"))]
    if zones:
        parts += ["<h2>Localization over the packings</h2>",
                  html_table(zones, ["normal stress (kPa)", "rotation zone (mm)", "dilation zone (mm)"])]
    report = seed_dirs[0] / "report.html"
    if report.exists():
        parts.append(f"<p>The first packing's full report (shear surface, rotation, Voronoi, profiles, rose "
                     f"diagrams, animations): <a href='{html.escape(summary['runs'][0]['run_dir'])}/report.html'>"
                     f"{html.escape(summary['runs'][0]['run_dir'])}/report.html</a>.</p>")
    path = out / "report.html"
    atomic_write_text(path, page(f"tidem {out.name}", parts))
    return path


def _zone(analysis: dict, key: str) -> str:
    mean, std = analysis[f"{key}_mean"], analysis[f"{key}_std"]
    found = f" (found in {analysis[f'{key}_found']} of {analysis[f'{key}_of']})"
    if mean is None:
        return "not found"
    return (f"{1e3 * mean:.0f} +- {1e3 * std:.0f}" if std is not None else f"{1e3 * mean:.0f}") + found
