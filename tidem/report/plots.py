"""The paper's figures from a run directory, drawn headless with matplotlib (Agg).

Each function reads the run's files (docs/reference/output-files.md and the analyses'
CSVs), draws one figure, writes it as a PNG and returns the (open) Figure;
all_plots draws them all and closes them.
"""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tidem.io.atomic import atomic_path  # noqa: E402


def save_figure(fig, path: Path):
    with atomic_path(path, suffix=".tmp.png") as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
    return fig


def _tests(run_dir: Path) -> list[tuple[float, Path]]:
    """(normal stress in kPa, folder) of each normal stress of a run, in increasing stress."""
    folders = [(float(f.name.removeprefix("sigma_")), f) for f in run_dir.glob("sigma_*") if (f / "shear.csv").exists()]
    return sorted(folders)


def shear_curves(run_dir: Path, out: Path, observed: dict[float, pd.DataFrame] | None = None,
                 observed_label: str = "observed", title: str = "") -> plt.Figure:
    """Fig. 7/8 of a run: its shear.csv curves (curves_figure)."""
    return curves_figure({sigma: pd.read_csv(folder / "shear.csv") for sigma, folder in _tests(run_dir)}, out,
                         observed, observed_label, title)


def curves_figure(curves: dict[float, pd.DataFrame], out: Path, observed: dict[float, pd.DataFrame] | None = None,
                  observed_label: str = "observed", title: str = "") -> plt.Figure:
    """Shear stress (kPa) and normal displacement (mm) against shear strain (%), one curve per
    normal stress (kPa: a shear.csv frame); observed points (shear_strain, shear_stress[,
    normal_disp]) when given."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 7.2), sharex=True)
    if title:
        top.set_title(title)
    for sigma, frame in sorted(curves.items()):
        line, = top.plot(100 * frame["shear_strain"], frame["shear_stress"] / 1e3, label=f"{sigma:g} kPa")
        bottom.plot(100 * frame["shear_strain"], 1e3 * frame["normal_disp"], color=line.get_color())
        seen = (observed or {}).get(sigma)
        if seen is not None:
            top.plot(100 * seen["shear_strain"], seen["shear_stress"] / 1e3, "o", color=line.get_color(), ms=4,
                     mfc="none", label=f"{sigma:g} kPa {observed_label}")
            if "normal_disp" in seen:
                bottom.plot(100 * seen["shear_strain"], 1e3 * seen["normal_disp"], "o", color=line.get_color(),
                            ms=4, mfc="none")
    top.set_ylabel("shear stress (kPa)")
    bottom.set_ylabel("normal displacement (mm, + dilation)")
    bottom.set_xlabel("shear strain (%)")
    top.legend(title="normal stress")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return save_figure(fig, out)


def envelope(run_dir: Path, out: Path) -> plt.Figure:
    """Fig. 9: peak shear stress against normal stress (kPa) and the Mohr-Coulomb line."""
    summary = json.loads((run_dir / "summary.json").read_text())
    sigma = np.array([t["sigma_n"] for t in summary["tests"]]) / 1e3
    peak = np.array([t["peak_shear_stress"] for t in summary["tests"]]) / 1e3
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    ax.plot(sigma, peak, "o", label="peaks")
    env = summary.get("envelope")
    if env:
        s = np.linspace(0, 1.1 * sigma.max(), 50)
        ax.plot(s, env["cohesion"] / 1e3 + s * np.tan(np.radians(env["friction_deg"])),
                label=f"c = {env['cohesion'] / 1e3:.1f} kPa, phi = {env['friction_deg']:.1f} deg")
    ax.set_xlabel("normal stress (kPa)")
    ax.set_ylabel("peak shear stress (kPa)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend()
    ax.grid(alpha=0.3)
    return save_figure(fig, out)


def strain_profiles(test_dir: Path, out: Path) -> plt.Figure:
    """Fig. 13: mean Voronoi volumetric strain (%) per height bin, one curve per snapshot."""
    frame = pd.read_csv(test_dir / "analysis" / "volumetric_strain_profile.csv")
    fig, ax = plt.subplots(figsize=(5.0, 5.6))
    strains = sorted(frame["shear_strain"].unique())
    colours = plt.cm.viridis(np.linspace(0, 1, len(strains)))
    for strain, colour in zip(strains, colours):
        part = frame[frame["shear_strain"] == strain]
        ax.plot(100 * part["mean_volumetric_strain"], part["z"], color=colour, label=f"{100 * strain:.1f} %")
    ax.set_xlabel("mean volumetric strain of the Voronoi cells (%)")
    ax.set_ylabel("height z (m)")
    ax.legend(title="shear strain", fontsize="small")
    ax.grid(alpha=0.3)
    return save_figure(fig, out)


def rose_diagrams(test_dir: Path, out: Path, panels: int = 4) -> plt.Figure:
    """Fig. 15: rose diagrams of the mean normal contact force (N) by contact direction in the
    x-z plane inside the localization band, at `panels` snapshots over the shear."""
    frame = pd.read_csv(test_dir / "analysis" / "rose.csv")
    strains = sorted(frame["shear_strain"].unique())
    chosen = [strains[int(round(k))] for k in np.linspace(0, len(strains) - 1, min(panels, len(strains)))]
    fig, axes = plt.subplots(1, len(chosen), subplot_kw={"projection": "polar"}, figsize=(3.4 * len(chosen), 3.9),
                             layout="constrained")  # the layout keeps titles and angle labels apart
    for ax, strain in zip(np.atleast_1d(axes), chosen):
        part = frame[frame["shear_strain"] == strain]
        theta = np.radians(part["angle_deg"].to_numpy())
        width = np.pi / len(part)
        force = part["mean_normal_force"].to_numpy()
        for shift in (0.0, np.pi):  # a contact direction and its opposite
            ax.bar(theta + shift, force, width=width, color="tab:blue", alpha=0.8)
        ax.set_title(f"shear strain {100 * strain:.1f} %", fontsize="medium", pad=12)
        ax.set_thetagrids([0, 45, 90, 135, 180, 225, 270, 315], ["0", "45", "90", "135", "180", "225", "270", "315"])
        ax.set_yticklabels([])
    fig.suptitle("mean normal contact force (N) by contact direction (deg), x-z plane, 0 = +x")
    return save_figure(fig, out)


def shear_surface_map(test_dir: Path, out: Path) -> plt.Figure:
    """Fig. 10: the shear surface's height (mm) over the sample's plan (m)."""
    frame = pd.read_csv(test_dir / "analysis" / "shear_surface.csv")
    xs, ys = np.unique(frame["x"]), np.unique(frame["y"])
    grid = np.full((len(ys), len(xs)), np.nan)
    grid[np.searchsorted(ys, frame["y"]), np.searchsorted(xs, frame["x"])] = 1e3 * frame["z_surface"]
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    dx = xs[1] - xs[0] if len(xs) > 1 else 1.0
    dy = ys[1] - ys[0] if len(ys) > 1 else 1.0
    image = ax.imshow(grid, origin="lower", cmap="coolwarm",
                      extent=(xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2))
    fig.colorbar(image, ax=ax, label="shear surface height z (mm)")
    ax.set_xlabel("x (m), shear direction")
    ax.set_ylabel("y (m)")
    return save_figure(fig, out)


def all_plots(run_dir: Path, out_dir: Path | None = None, observed=None) -> list[Path]:
    """Every figure of a run into out_dir (default RUN_DIR/plots), observed curves
    (tidem.lab.observed.Observed) overlaid on the shear curves when given; per-stress figures get
    the stress in their name. Returns the paths written."""
    run_dir = Path(run_dir)
    out_dir = Path(out_dir or run_dir / "plots")
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(partial(shear_curves, observed=observed.curves if observed else None), run_dir, "shear_curves.png")]
    if (run_dir / "summary.json").exists() and len(_tests(run_dir)) >= 2:
        jobs.append((envelope, run_dir, "envelope.png"))
    for sigma, folder in _tests(run_dir):
        if (folder / "analysis" / "rose.csv").exists():
            jobs += [(strain_profiles, folder, f"volumetric_strain_{sigma:g}kPa.png"),
                     (rose_diagrams, folder, f"rose_{sigma:g}kPa.png"),
                     (shear_surface_map, folder, f"shear_surface_{sigma:g}kPa.png")]
    for draw, source, name in jobs:
        plt.close(draw(source, out_dir / name))
    return [out_dir / name for _, _, name in jobs]
