"""The box-size study (`python -m tidem study box-size`): how a soil case's results depend on
the box, measured in mean soil diameters d = radius_min + radius_max (m).

The case in cubic boxes of each size (length = width = height = n d, the shear plane at half
height), each size on its own packing seeds (tidem/protocol/repeated.py, from the case's seed on), all
runs in one batch of the sweep executor (largest box first, so that the longest run starts at
once). Per size: the box (m), the spheres and the void ratio reached (means over the seeds),
the envelope's c (Pa) and phi (deg) with their 95 % intervals over the seeds (one seed: the
fit alone), the peaks per normal stress (mean and sample standard deviation), and the
rotation and dilation zone widths in mean diameters (the seeds' mean over the normal
stresses and its standard deviation over the seeds). Written to OUT/box_size.json,
OUT/box_size.csv and OUT/box_size.png; each size's seeds run to OUT/box_<n>d/.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.case import CaseError
from tidem.io.atomic import atomic_write_text
from tidem.lab.repeats import mean_std
from tidem.protocol.repeated import seed_folders, seed_specs, seeds_of_runs
from tidem.io.stamp import measured
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

WIDTHS = ("rotation_zone_width", "dilation_zone_width")


def sized_case(case_data: dict, diameters: float) -> dict:
    """The case's data with a cubic box of `diameters` mean soil diameters; CaseError for a
    case with rock (its blocks would need scaling too) or a box the case's checks refuse."""
    case = RunSpec(case_data).case()
    if case.rock.content > 0:
        raise CaseError("study box-size: a soil case only ([rock] content = 0); the blocks would have to be "
                        "scaled with the box")
    side = float(diameters) * (case.soil.radius_min + case.soil.radius_max)
    data = json.loads(json.dumps(case_data))
    data["box"] = {**data.get("box", {}), "length": side, "width": side, "height": side}
    data["name"] = f"{case.name}-box{diameters:g}d"
    RunSpec(data).case()  # the box's own checks (too small for the particles) before any run
    return data


def _size_row(diameters: float, box: float, summary: dict, seconds: float) -> dict:
    """One size's row of the study (module docstring) from its seeds' summary; box: its side (m)."""
    runs = summary["runs"]
    env = summary.get("envelope") or {}
    row = {"diameters": diameters, "box": box, "seeds": len(runs),
           "spheres": float(np.mean([r["sample"]["spheres"] for r in runs])),
           "void_ratio": float(np.mean([r["sample"]["void_ratio"] for r in runs])),
           "cohesion": env.get("cohesion"), "cohesion_ci95": env.get("cohesion_ci95"),
           "friction_deg": env.get("friction_deg"), "friction_deg_ci95": env.get("friction_deg_ci95"),
           "wall_seconds": seconds}
    for t in summary["tests"]:
        row[f"peak_{t['sigma_n'] / 1e3:g}_kpa"] = t["peak_shear_stress_mean"]
        row[f"peak_{t['sigma_n'] / 1e3:g}_kpa_std"] = t["peak_shear_stress_std"]
    for width in WIDTHS:  # per seed: the mean over the normal stresses, in mean diameters
        per_seed = []
        for run in runs:
            values = [t["analysis"][f"{width}_in_d"] for t in run["tests"]
                      if np.isfinite((t.get("analysis") or {}).get(f"{width}_in_d", np.nan))]
            per_seed.append(float(np.mean(values)) if values else None)
        stat = mean_std(per_seed)
        row[f"{width}_in_d"], row[f"{width}_in_d_std"] = stat["mean"], stat["std"]
    return row


def box_size_study(case_data: dict, out: str | Path, diameters: list[float], seeds: list[int], sigmas=(),
                   jobs: int | None = None, scheduler: str | None = None, progress=None) -> dict:
    """Run the study (module docstring): `seeds[k]` packings in a box of `diameters[k]` mean
    diameters (one count for all sizes if one is given); returns OUT/box_size.json's content."""
    out = Path(out)
    if len(seeds) == 1:
        seeds = list(seeds) * len(diameters)
    if len(seeds) != len(diameters):
        raise CaseError(f"--seeds: one count, or one per size ({len(diameters)}), not {len(seeds)}")
    if len(set(diameters)) != len(diameters) or not diameters:
        raise CaseError(f"--diameters {diameters}: distinct sizes, at least one")
    started = time.perf_counter()
    plans = []
    for n, count in sorted(zip(diameters, seeds), reverse=True):
        data = sized_case(case_data, n)
        specs = seed_specs(data, count, sigmas, least=1)
        plans.append((n, data, specs, out / f"box_{n:g}d"))
    folders = {key: folder for _, _, specs, size_out in plans for key, folder in seed_folders(specs, size_out).items()}
    every = [spec for _, _, specs, _ in plans for spec in specs]
    records = {r["key"]: r for r in run_sweep(every, out / "seed_records", jobs, scheduler, progress=progress,
                                              run_dirs=folders)}
    rows = []
    for n, data, specs, size_out in sorted(plans, key=lambda plan: plan[0]):
        summary = seeds_of_runs(specs, [records[spec.key()] for spec in specs], size_out, render=False)
        seconds = sum(records[spec.key()].get("wall_seconds") or 0.0 for spec in specs)
        rows.append(_size_row(n, RunSpec(data).case().box.length, summary, seconds))
    study = {"case": RunSpec(case_data).case().name, "measured": measured(), "rows": rows,
             "sigmas_kpa": list(RunSpec(case_data, {}, tuple(sigmas)).sigmas()),
             "study_seconds": time.perf_counter() - started,
             "definition": "box = length = width = height = diameters x mean soil diameter (radius_min + "
                           "radius_max); c, phi: the envelope of the seeds' mean peaks, 95 % intervals over the "
                           "seeds' own envelopes (Student t); zone widths in mean diameters, mean over the normal "
                           "stresses per seed, then over the seeds; wall_seconds: the runs' own, summed"}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "box_size.json", json.dumps(study, indent=2, default=float))
    atomic_write_text(out / "box_size.csv", pd.DataFrame(rows).to_csv(index=False))
    box_size_figure(study, out / "box_size.png")
    return study


def box_size_figure(study: dict, path: Path) -> Path:
    """c and phi (95 % intervals) and the zone widths (+- one std over the seeds) against the
    box size in mean diameters."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tidem.report.plots import save_figure
    rows = [r for r in study["rows"] if r["cohesion"] is not None]
    n = np.array([r["diameters"] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.8))
    for ax, key, scale, label in ((axes[0], "cohesion", 1e-3, "cohesion c (kPa)"),
                                  (axes[1], "friction_deg", 1.0, "friction angle phi (deg)")):
        value = np.array([scale * r[key] for r in rows])
        ci = [r[f"{key}_ci95"] for r in rows]
        low = np.array([value[k] - scale * c[0] if c else 0.0 for k, c in enumerate(ci)])
        high = np.array([scale * c[1] - value[k] if c else 0.0 for k, c in enumerate(ci)])
        ax.errorbar(n, value, yerr=[low, high], fmt="o-", capsize=3)
        ax.set_ylabel(label)
    for width, marker in zip(WIDTHS, ("o-", "s-")):
        value = np.array([np.nan if r[f"{width}_in_d"] is None else r[f"{width}_in_d"] for r in rows])
        std = np.array([r[f"{width}_in_d_std"] or 0.0 for r in rows])
        axes[2].errorbar(n, value, yerr=std, fmt=marker, capsize=3, label=width.replace("_", " "))
    axes[2].set_ylabel("zone width (mean diameters)")
    axes[2].legend(fontsize="small")
    for ax in axes:
        ax.set_xlabel("box size L / d")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{study['case']}: box-size study (seeds per size: {', '.join(str(r['seeds']) for r in rows)}; "
                 "95 % intervals, zone widths +- 1 std)", fontsize="medium")
    save_figure(fig, path)
    plt.close(fig)
    return path
