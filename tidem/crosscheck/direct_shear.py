"""`tidem crosscheck yade`: the direct shear test of a case in tidem and in YADE on the
same sample, and the comparison of their curves.

tidem writes the sample (YADE's sphere format) and a scene file with the case's
materials, the split box as named facets, gravity, damping, tidem's time step and
protocol (servo law and gains, consolidation criteria, cohesion stage, shear speed
and steps per normal stress); tidem/crosscheck/yade_direct_shear.py builds the same
scene in YADE (`yade -jN -n -x`). tidem runs the same tests on the same sample and,
for scale, on a sample of another packing seed: a difference between the engines
is judged against that seed scatter. An S-RM sample's rock blocks go to YADE as clumps
of the same member spheres (rock material, no bonds, no moments), each given tidem's
block mass (rock density x polyhedron volume) and its inertia scaled alike, with the
soil-rock interface friction set through a MatchMaker; YADE writes each clump's mass
and principal inertia (clumps.json) so that the export can be checked.
"""
from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd

from geometry.sample import cached_sample
from tidem.case import Case
from tidem.case_scene import rock_material, soil_material, wall_material
from tidem.io.atomic import atomic_write_text
from tidem.processes import die_with_parent
from tidem.io.packing import Packing, write_packing
from tidem.protocol.mohr_coulomb import mohr_coulomb
from tidem.io.stamp import measured
from tidem.protocol.direct_shear import LOWER, UPPER, DirectShearTest, curve_summary

YADE_SCRIPT = Path(__file__).with_name("yade_direct_shear.py")
INSTALL_HINT = "YADE is not installed: apt-get install yade (Debian/Ubuntu, YADE 2023.02a), then run again"


def _material(m) -> dict:
    return {"young": m.young, "poisson": m.poisson, "friction_deg": m.friction_deg, "density": m.density,
            "is_cohesive": m.is_cohesive, "normal_cohesion": m.normal_cohesion, "shear_cohesion": m.shear_cohesion,
            "moment_law": m.moment_law, "alpha_kr": m.alpha_kr, "alpha_ktw": m.alpha_ktw, "eta_roll": m.eta_roll,
            "eta_twist": m.eta_twist, "fragile": m.fragile}


def clumps_of(sample, density: float) -> list[dict]:
    """Per rock block: its member spheres [x, y, z, r] (m) and its mass (kg)."""
    packing = sample.packing
    return [{"members": np.column_stack([packing.centers[packing.clumps == k], packing.radii[packing.clumps == k]]
                                        ).tolist(), "mass": density * float(volume)}
            for k, volume in enumerate(sample.block_volumes)]


def scene_of(case: Case, tests: list[DirectShearTest], sample_file: Path, clumps: list[dict] = ()) -> dict:
    """The YADE scene file's content for the given tidem tests (one per normal stress);
    sample_file holds the free (soil) spheres, clumps the rock blocks (clumps_of)."""
    first = tests[0]
    t = case.test
    walls = {body.name: body.vertices[body.triangles].tolist()
             for body in first.box.wall_bodies(0, platen_height=first.platen_height)}
    protocol = []
    for test in tests:
        dt, speed = test.sim.dt, test.shear_speed
        protocol.append({"sigma_kpa": test.normal_stress / 1e3, "shear_speed": speed,
                         "shear_steps": int(math.ceil(t.shear_strain_end * test.box.length / (speed * dt))),
                         "log_steps": max(1, int(round(t.log_every_strain * test.box.length / (speed * dt))))})
    return {"sample": str(sample_file), "soil": _material(soil_material(case)), "wall": _material(wall_material(case)),
            "rock": _material(rock_material(case)), "interface_friction_deg": case.rock.interface_friction_deg,
            "clumps": list(clumps),
            "walls": walls, "upper": list(UPPER), "lower": list(LOWER), "gravity": [0.0, 0.0, -9.81],
            "box": {"length": case.box.length, "width": case.box.width},
            "test": {"dt": first.sim.dt, "damping": t.damping, "servo_gain": t.servo_gain,
                     "servo_integral_gain": t.servo_integral_gain,
                     "servo_max_speed": 0.02 * case.soil.radius_min / first.sim.dt,
                     "consolidation_tolerance": t.consolidation_tolerance,
                     "unbalanced_force_max": t.unbalanced_force_max, "consolidation_max_steps": 400_000,
                     "cohesion_stage": t.cohesion_stage},
            "tests": protocol}


def _tidem_curves(case: Case, sample, sigmas: list[float], out: Path, say) -> tuple[list[DirectShearTest], dict]:
    tests, seconds = [], {}
    for sigma in sigmas:
        started = time.perf_counter()
        test = DirectShearTest(case, sample, sigma * 1e3)
        test.consolidate()
        folder = out / f"sigma_{sigma:g}"
        folder.mkdir(parents=True, exist_ok=True)
        test.shear(folder / "shear.csv")
        seconds[sigma] = time.perf_counter() - started
        say(f"tidem {out.name}: {sigma:g} kPa done in {seconds[sigma]:.0f} s")
        tests.append(test)
    return tests, seconds


def _features(folder: Path, sigma: float) -> dict:
    frame = pd.read_csv(folder / f"sigma_{sigma:g}" / "shear.csv")
    if "inertial_number" not in frame:
        frame["inertial_number"] = np.nan
    s = curve_summary(frame, sigma * 1e3)
    return {k: s[k] for k in ("peak_shear_stress", "strain_at_peak", "residual_shear_stress", "max_dilation",
                              "servo_error_max")}


def _relative(value: float, reference: float) -> float:
    """value / reference - 1, NaN where the reference is 0 (a dilation that has not begun)."""
    return value / reference - 1.0 if reference != 0 else float("nan")


def run_yade(case: Case, sample, tests: list[DirectShearTest], out: Path, yade: str = "yade",
             threads: int = 2) -> tuple[dict, float]:
    """The tests' direct shear in YADE on the sample: OUT/sample.txt (the free spheres),
    OUT/yade_scene.json (scene_of: the tests' time step, box, platen and speeds; the rock
    blocks as clumps), YADE's curves in OUT/yade/sigma_<kPa>/shear.csv. Returns YADE's
    seconds per normal stress (kPa) and the YADE process's seconds (0 when OUT already
    holds YADE's finished run of the same scene, which is kept: a stopped validation resumes)."""
    executable = shutil.which(yade)
    if executable is None:
        raise FileNotFoundError(INSTALL_HINT)
    sample_file = out / "sample.txt"
    free = sample.packing.clumps < 0
    write_packing(sample_file, Packing(sample.packing.centers[free], sample.packing.radii[free], None))
    scene_file = out / "yade_scene.json"
    text = json.dumps(scene_of(case, tests, sample_file.resolve(), clumps_of(sample, case.rock.density)), indent=1)
    timing_file = out / "yade" / "timing.json"
    if timing_file.exists() and scene_file.exists() and scene_file.read_text() == text:  # done before: kept
        return {t["sigma_kpa"]: t["seconds"] for t in json.loads(timing_file.read_text())}, 0.0
    timing_file.unlink(missing_ok=True)
    atomic_write_text(scene_file, text)
    started = time.perf_counter()
    done = subprocess.run([executable, f"-j{threads}", "-n", "-x", str(YADE_SCRIPT), str(scene_file),
                           str(out / "yade")], capture_output=True, text=True, preexec_fn=die_with_parent)
    seconds = time.perf_counter() - started
    if done.returncode != 0:
        raise RuntimeError(f"YADE failed (exit {done.returncode}): {done.stderr[-2000:]}")
    timing = {t["sigma_kpa"]: t["seconds"] for t in json.loads((out / "yade" / "timing.json").read_text())}
    return timing, seconds


def crosscheck_yade(case: Case, out: Path, sigmas: list[float], yade: str = "yade", threads: int = 2,
                    seed_scatter: bool = True, say=lambda message: None) -> dict:
    """Run both engines (and, with seed_scatter, tidem on the next packing seed's sample) and
    write OUT/comparison.json and OUT/comparison.csv; returns the comparison."""
    if shutil.which(yade) is None:
        raise FileNotFoundError(INSTALL_HINT)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sample, _, _ = cached_sample(case)
    tests, tidem_seconds = _tidem_curves(case, sample, sigmas, out / "tidem", say)
    say(f"yade: running {len(sigmas)} normal stresses with {threads} threads")
    timing, yade_seconds = run_yade(case, sample, tests, out, yade, threads)
    seed_scatter = seed_scatter and not case.sample.file  # a given packing has no other seed
    if seed_scatter:
        other = dataclasses.replace(case, test=dataclasses.replace(case.test, seed=case.test.seed + 1))
        other_sample, _, _ = cached_sample(other)
        _tidem_curves(other, other_sample, sigmas, out / "tidem_other_seed", say)
    rows = []
    for sigma in sigmas:
        a, b = _features(out / "tidem", sigma), _features(out / "yade", sigma)
        c = _features(out / "tidem_other_seed", sigma) if seed_scatter else {}
        for key in ("peak_shear_stress", "residual_shear_stress", "max_dilation"):
            rows.append({"sigma_kpa": sigma, "quantity": key, "tidem": a[key], "yade": b[key],
                         "tidem_other_seed": c.get(key, np.nan), "yade_vs_tidem": _relative(b[key], a[key]),
                         "seed_scatter": _relative(c.get(key, np.nan), a[key])})
        rows.append({"sigma_kpa": sigma, "quantity": "seconds", "tidem": tidem_seconds[sigma], "yade": timing[sigma],
                     "tidem_other_seed": np.nan, "yade_vs_tidem": _relative(timing[sigma], tidem_seconds[sigma]),
                     "seed_scatter": np.nan})
    table = pd.DataFrame(rows)
    atomic_write_text(out / "comparison.csv", table.to_csv(index=False))
    comparison = {"case": case.name, "measured": measured(), "normal_stresses_kpa": sigmas, "rows": table.to_dict("records"),
                  "yade_process_seconds": yade_seconds, "threads": threads}
    if len(sigmas) >= 2:
        for engine in ("tidem", "yade") + (("tidem_other_seed",) if seed_scatter else ()):
            peaks = table[table["quantity"] == "peak_shear_stress"][engine].to_numpy()
            comparison[f"envelope_{engine}"] = mohr_coulomb(np.array(sigmas) * 1e3, peaks)
    atomic_write_text(out / "comparison.json", json.dumps(comparison, indent=2, default=float))
    _plot(out, sigmas)
    return comparison


def _plot(out: Path, sigmas: list[float]) -> None:
    import matplotlib.pyplot as plt

    from tidem.report.plots import shear_curves
    observed = {s: pd.read_csv(out / "yade" / f"sigma_{s:g}" / "shear.csv") for s in sigmas}
    plt.close(shear_curves(out / "tidem", out / "comparison.png", observed=observed, observed_label="YADE",
                           title="tidem (lines) and YADE (circles) on the same sample"))
