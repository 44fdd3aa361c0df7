"""Repeated specimens (`tidem run --seeds N`): a case run on N packings, packing seeds
``seed, seed + 1, ..., seed + N - 1``, through the sweep executor (local processes or Dask;
a finished seed is never redone, so a stopped run continues), each seed a whole run
directory ``OUT/seed_<s>/``, and their statistics in ``OUT/summary.json`` and
``OUT/seeds.csv``.

Per normal stress, each result key (peak_shear_stress, strain_at_peak,
residual_shear_stress, max_dilation, Pa, -, Pa, m) gets ``<key>_mean`` and ``<key>_std``
(the sample standard deviation, N - 1 in the denominator), and ``<key>`` itself is the
mean, so scripts that read a single run's summary read a seeds run's alike; each seed's
analyses (ANALYSIS_KEYS: band widths, force-anisotropy peak, shear-surface roughness, mean
soil diameter) get ``_mean``, ``_std`` and how many seeds found them. The envelope
is the Mohr-Coulomb fit to the mean peaks; its 95 % intervals are Student's t over the
seeds' own envelopes (cohesion and tan(phi) are linear in the peaks, so their mean over
the seeds is the fit to the mean peaks): mean +- t(0.975, N - 1) s / sqrt(N).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from tidem.io.atomic import atomic_write_text
from tidem.lab.repeats import mean_std
from tidem.protocol.mohr_coulomb import mohr_coulomb
from tidem.io.stamp import measured
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

RESULT_KEYS = ("peak_shear_stress", "strain_at_peak", "residual_shear_stress", "max_dilation")
# a seeds run's analysis key -> where a run's analysis (summary.json) holds it
ANALYSIS_KEYS = {"rotation_zone_width": ("rotation_zone_width",), "dilation_zone_width": ("dilation_zone_width",),
                 "force_anisotropy_peak": ("force_anisotropy_peak",),
                 "shear_surface_roughness": ("shear_surface", "std_z"), "mean_soil_diameter": ("mean_soil_diameter",)}
SEEDS_MAX = 1000


def seed_specs(case_data: dict, seeds: int, sigmas=(), least: int = 2) -> list[RunSpec]:
    """One run per packing seed, from the case's seed on; ValueError for a seed count
    outside [least, SEEDS_MAX] or a case whose sample is a given packing (it has no seeds)."""
    if not least <= seeds <= SEEDS_MAX:
        raise ValueError(f"--seeds {seeds}: must be in [{least}, {SEEDS_MAX}]" + (" (1 is a plain run)" if least > 1 else ""))
    first = RunSpec(case_data, {}, tuple(sigmas)).case()
    if first.sample.file:
        raise ValueError(f"--seeds: the case shears the given packing [sample] file = {first.sample.file!r}, "
                         f"which has no other seeds")
    return [RunSpec(case_data, {"test.seed": first.test.seed + k}, tuple(sigmas)) for k in range(seeds)]


def run_seeds(case_data: dict, out: Path, seeds: int, sigmas=(), jobs: int | None = None,
              scheduler: str | None = None, arch: str = "cpu", progress=None, render: bool = True,
              observed=None) -> dict:
    """Run the seeds (seed_specs), then each seed's analyses and figures (renders for the
    first seed only) and the seeds' summary, figures and report; returns the summary.
    RuntimeError naming the failed seeds when any failed (the finished ones are kept)."""
    out = Path(out)
    specs = seed_specs(case_data, seeds, sigmas)
    folders = seed_folders(specs, out)
    records = run_sweep(specs, out / "seed_records", jobs=jobs, scheduler=scheduler, arch=arch, progress=progress,
                        run_dirs=folders)
    return seeds_of_runs(specs, records, out, render, observed)


def seed_folders(specs: list[RunSpec], out: Path) -> dict[str, Path]:
    """Each seed's run directory, OUT/seed_<s>/, by its spec's key."""
    return {spec.key(): Path(out) / f"seed_{spec.case().test.seed}" for spec in specs}


def seeds_of_runs(specs: list[RunSpec], records: list[dict], out: Path, render: bool = True, observed=None) -> dict:
    """The second half of run_seeds, on the seeds' finished runs (their sweep records) in
    seed_folders(specs, out): each seed's analyses and figures, the seeds' summary and table,
    and for two or more seeds their report; returns the summary (for one seed: its envelope
    without intervals)."""
    from tidem.protocol.pipeline import report_stages
    from tidem.report.seeds import seeds_report
    out = Path(out)
    folders = seed_folders(specs, out)
    failed = [(spec.case().test.seed, record["error"]) for spec, record in zip(specs, records)
              if record["status"] != "done"]
    if failed:
        raise RuntimeError("seed run(s) failed: " + "; ".join(f"seed {s}: {e}" for s, e in failed))
    runs = []
    for k, spec in enumerate(specs):
        folder = folders[spec.key()]
        summary = report_stages(folder, render=render and k == 0, observed=observed)
        runs.append({"seed": spec.case().test.seed, "run_dir": folder.name, "summary": summary})
    summary = seeds_summary(runs)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=float))
    atomic_write_text(out / "seeds.csv", seeds_table(summary).to_csv(index=False))
    if len(runs) > 1:  # one seed's report is its run directory's own
        seeds_report(out, observed)
    return json.loads((out / "summary.json").read_text())


def seeds_summary(runs: list[dict]) -> dict:
    """The seeds' summary (module docstring) from [{"seed", "run_dir", "summary"}]."""
    first = runs[0]["summary"]
    sigmas = [t["sigma_n"] for t in first["tests"]]
    tests = []
    for i, sigma in enumerate(sigmas):
        per_seed = [run["summary"]["tests"][i] for run in runs]
        test = {"sigma_n": sigma, "seeds": len(runs)}
        for key in RESULT_KEYS:
            stat = mean_std([t[key] for t in per_seed])
            test.update({key: stat["mean"], f"{key}_mean": stat["mean"], f"{key}_std": stat["std"]})
        analyses = [t["analysis"] for t in per_seed if t.get("analysis")]
        if analyses:
            test["analysis"] = {}
            for key, path in ANALYSIS_KEYS.items():
                stat = mean_std([_at(a, path) for a in analyses])
                test["analysis"].update({f"{key}_mean": stat["mean"], f"{key}_std": stat["std"],
                                         f"{key}_found": stat["n"], f"{key}_of": len(analyses)})
        tests.append(test)
    summary = {"case": first["case"], "measured": measured(), "settings": first["settings"],
               "seeds": [run["seed"] for run in runs],
               "standard_deviation": "sample (N - 1)", "tests": tests,
               "runs": [{"seed": run["seed"], "run_dir": run["run_dir"], "sample": _sample_state(run["summary"]),
                         "tests": run["summary"]["tests"], "envelope": run["summary"].get("envelope")}
                        for run in runs]}
    if len(sigmas) >= 2:
        peaks = [[t["peak_shear_stress"] for t in run["summary"]["tests"]] for run in runs]
        summary["envelope"] = (seeds_envelope(np.array(sigmas), peaks) if len(runs) > 1
                               else mohr_coulomb(np.array(sigmas), np.array(peaks[0])))
    return summary


def seeds_envelope(sigma: np.ndarray, peaks: list[list[float]]) -> dict:
    """The fit to the mean peaks (Pa) and the 95 % intervals over the seeds' own fits."""
    peaks = np.asarray(peaks, float)
    envelope = mohr_coulomb(sigma, peaks.mean(axis=0))
    fits = [mohr_coulomb(sigma, p) for p in peaks]
    cohesion = np.array([f["cohesion"] for f in fits])
    slope = np.tan(np.radians([f["friction_deg"] for f in fits]))
    half = stats.t.ppf(0.975, len(fits) - 1) / math.sqrt(len(fits))
    c_mean, s_mean = cohesion.mean(), slope.mean()
    envelope.update({
        "cohesion_std": float(cohesion.std(ddof=1)), "friction_deg_std": float(np.degrees(np.arctan(slope)).std(ddof=1)),
        "cohesion_ci95": [float(c_mean - half * cohesion.std(ddof=1)), float(c_mean + half * cohesion.std(ddof=1))],
        "friction_deg_ci95": [float(np.degrees(np.arctan(s_mean - half * slope.std(ddof=1)))),
                              float(np.degrees(np.arctan(s_mean + half * slope.std(ddof=1))))],
        "seeds": len(fits)})
    return envelope


def _at(analysis: dict, path: tuple):
    for name in path:
        analysis = (analysis or {}).get(name)
    return analysis


def _sample_state(summary: dict) -> dict:
    sample = summary.get("sample", {})
    return {k: sample.get(k) for k in ("spheres", "soil_spheres", "rock_spheres", "blocks", "void_ratio",
                                       "void_ratio_target", "sample_height", "rock_content")}


def seeds_table(summary: dict) -> pd.DataFrame:
    """One row per seed and normal stress: seed, sigma_n and the result keys (SI)."""
    rows = [{"seed": run["seed"], "sigma_n": t["sigma_n"], **{k: t[k] for k in RESULT_KEYS},
             "void_ratio": run["sample"]["void_ratio"]}
            for run in summary["runs"] for t in run["tests"]]
    return pd.DataFrame(rows, columns=["seed", "sigma_n", *RESULT_KEYS, "void_ratio"])
