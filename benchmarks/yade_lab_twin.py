"""The laboratory chain on data tidem did not make: YADE prepares dense specimens its own way
in the lab case's 60 x 60 mm box (deposition, frictionless, under a plate at the preparation
stress: `tidem sample --engine yade`), shears them with rolling resistance on, and its
curves, with 2 % noise, are written as a laboratory's export with its quirks (stages, a
restart, stale rows, sign glitches: tidem/lab/lab_export.py). Then, as a user would:

1. `tidem observed import` reads the export and reports its cleaning;
2. tidem builds each stated specimen (its height and void ratio, by deposition under a platen)
   and the reached void ratio is set beside the stated one;
3. `tidem calibrate` fits the soil friction and the rolling resistance on three loads (on
   --seeds packings) and predicts the held-out loads' peaks, against the repeats' scatter;
4. `tidem run` shears YADE's first packing from its file (`[sample] file`).

python benchmarks/yade_lab_twin.py [--out DIR] [--record docs/results/yade-lab-twin.json]
[--jobs 2] [--seeds 1] [--max-evaluations 3]. Every stage keeps its outputs in OUT: a stopped run
resumes.
"""
import argparse
import copy
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.case import case_data, parse_case
from tidem.io.atomic import atomic_write_text
from tidem.io.stamp import measured

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "lab-60mm.toml"
TRUTH = {"rolling": True, "eta_roll": 0.3}   # what YADE's specimens have and the base case does not know
PACKINGS = {1: (50.0, 125.0, 200.0, 275.0, 350.0), 2: (50.0, 350.0)}  # YADE seed: its loads (2: repeats)
CALIBRATION, HOLDOUT = (50.0, 200.0, 350.0), (125.0, 275.0)
NOISE = 0.02
PARAMS = ["soil.friction_deg=15:45", "soil.eta_roll=0:0.6"]


def tidem(*args: str, cwd: Path) -> str:
    """`python -m tidem ARGS` in cwd; its stdout (the run's own progress goes to stderr)."""
    done = subprocess.run([sys.executable, "-m", "tidem", *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"tidem {' '.join(args)} failed: {done.stderr[-3000:]}")
    return done.stdout


def twin_data(seed: int, sample_file: str | None = None, height: float | None = None) -> dict:
    """The lab case with YADE's truth, at packing seed `seed`, from its file when given."""
    data = copy.deepcopy(case_data(CASE))
    data["soil"].update(TRUTH)
    data["test"]["seed"] = seed
    if sample_file:
        data["sample"] = {"file": sample_file}
        data["box"]["height"] = height
    return data


def yade_curves(out: Path, say) -> dict:
    """YADE's preparations and shears: per (seed, sigma) the curve and the specimen's state."""
    from geometry.sample import cached_sample
    from tidem.crosscheck.direct_shear import run_yade
    from tidem.crosscheck.preparation import prepare_in_yade
    from tidem.engine import backend
    from tidem.protocol.direct_shear import DirectShearTest
    backend.init("cpu")
    curves = {}
    for seed, sigmas in PACKINGS.items():
        folder = out / f"yade-{seed}"
        started = time.perf_counter()
        prep = prepare_in_yade(parse_case(twin_data(seed)), folder / "preparation")
        say(f"YADE packing {seed}: {prep['spheres']} spheres, plate at {prep['plate_height']:.5f} m, "
            f"void ratio {prep['void_ratio']:.3f} ({time.perf_counter() - started:.0f} s)")
        data = twin_data(seed, prep["file"], prep["plate_height"])
        data["test"]["normal_stresses_kpa"] = list(sigmas)
        case = parse_case(data)
        sample, _, _ = cached_sample(case)
        tests = [DirectShearTest(case, sample, s * 1e3) for s in sigmas]  # their time step, box and speed
        started = time.perf_counter()
        timing, _ = run_yade(case, sample, tests, folder)
        say(f"YADE packing {seed}: sheared at {list(sigmas)} kPa ({time.perf_counter() - started:.0f} s)")
        for sigma in sigmas:
            curve = pd.read_csv(folder / "yade" / f"sigma_{sigma:g}" / "shear.csv")
            curves[(seed, sigma)] = (curve, {"height": prep["plate_height"], "void_ratio": prep["void_ratio"]},
                                     timing[sigma])
    return curves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "runs" / "yade-lab-twin"))
    parser.add_argument("--record", default=None)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--max-evaluations", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=1, help="the calibration's packings (calibrate --seeds)")
    args = parser.parse_args()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    say = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    started = time.perf_counter()
    curves = yade_curves(out, say)
    yade_seconds = time.perf_counter() - started

    from tidem.lab.lab_export import write_lab_export
    export = {f"DS-{sigma:g}-{'AB'[seed - 1]}.csv": (curve, sigma, state)
              for (seed, sigma), (curve, state, _) in curves.items()}
    import_file = write_lab_export(export, out / "export", 0.06, 0.06, 0.05, seed=7, noise=NOISE)
    imported = tidem("observed", "import", str(import_file), "--out", str(out / "observed"), cwd=out)
    say(imported)
    report = json.loads((out / "observed" / "import_report.json").read_text())

    # the base case: the lab case, rolling resistance on but its strength to be fitted, prepared by deposition
    # (frictionless, under a platen), which packs as densely as YADE's (the growth stops at 0.71-0.73 in this box)
    base = copy.deepcopy(case_data(CASE))
    base["soil"].update(rolling=True, preparation="deposition")
    atomic_write_text(out / "base.toml", _toml(base))
    states = sorted({(round(s["height"], 6), round(s["void_ratio"], 6)) for _, s, _ in curves.values()})
    specimens = _tidem_specimens(base, states)
    say(f"tidem specimens: {specimens}")

    started = time.perf_counter()
    calibrated = tidem("calibrate", str(out / "base.toml"), "--observed", str(out / "observed" / "observed.toml"),
                       "--params", *PARAMS, "--holdout-sigma", *(f"{s:g}" for s in HOLDOUT), "--seeds", str(args.seeds),
                       "--max-evaluations", str(args.max_evaluations), "--jobs", str(args.jobs),
                       "--out", str(out / "calibration"), cwd=out)
    calibration_seconds = time.perf_counter() - started
    say(calibrated)
    fit = json.loads((out / "calibration" / "calibration.json").read_text())
    repeats = fit["observed_repeats"]
    scatter = max(r["peak_spread"] for r in repeats.values()) if repeats else None
    holdout = {s: fit["holdout"][s]["peak_relative_error"] for s in fit["holdout"]}

    started = time.perf_counter()
    file_case = twin_data(1, str(out / "yade-1" / "preparation" / "sample.txt"),
                          curves[(1, 50.0)][1]["height"])
    file_case["soil"]["rolling"] = False  # the base case's own physics on YADE's packing
    file_case["name"] = "lab-60mm-yade-packing"
    atomic_write_text(out / "from-file.toml", _toml(file_case))
    ran = tidem("run", str(out / "from-file.toml"), "--out", str(out / "from-file"), "--no-render", cwd=out)
    from_file = json.loads((out / "from-file" / "summary.json").read_text())
    record = {
        "measured": measured(), "case": str(CASE.relative_to(ROOT)), "truth": TRUTH, "noise": NOISE,
        "packings": {str(k): list(v) for k, v in PACKINGS.items()},
        "yade_states": {f"{seed}": state for (seed, _), (_, state, _) in curves.items()},
        "yade_seconds": yade_seconds, "yade_shear_seconds": {f"{k[0]}@{k[1]:g}": v[2] for k, v in curves.items()},
        "import": [{"file": r["source"], "sigma_kpa": r["sigma_kpa"], "changes": r["changes"]} for r in report],
        "tidem_specimens": specimens,
        "calibration": {"parameters": fit["parameters"], "seeds": fit["seeds"], "runs": fit["runs"],
                        "seconds": calibration_seconds, "calibration": fit["calibration"], "holdout": fit["holdout"]},
        "repeat_scatter": scatter, "holdout_peak_errors": holdout,
        "holdout_within_twice_the_repeats": None if scatter is None else all(
            abs(e) <= 2 * scatter for e in holdout.values()),
        "from_file": {"sample": {k: from_file["sample"][k] for k in ("spheres", "void_ratio", "sample_height")},
                      "wall_press": from_file["sample"]["compaction"].get("wall_press"),
                      "tests": [{k: t[k] for k in ("sigma_n", "peak_shear_stress", "strain_at_peak",
                                                   "largest_overlap")} for t in from_file["tests"]],
                      "seconds": time.perf_counter() - started, "stdout": ran.strip().splitlines()[-1]},
    }
    text = json.dumps(record, indent=2, default=float)
    atomic_write_text(out / "record.json", text)
    if args.record:
        atomic_write_text(Path(args.record), text)
    print(text)


def _tidem_specimens(base: dict, states: list[tuple[float, float]]) -> list[dict]:
    """tidem's own build of each stated specimen (its height and void ratio) beside the statement."""
    from geometry.sample import cached_sample
    from tidem.engine import backend
    backend.init("cpu")
    rows = []
    for height, void_ratio in states:
        data = copy.deepcopy(base)
        data["box"]["height"], data["soil"]["void_ratio"] = height, void_ratio
        sample, _, _ = cached_sample(parse_case(data))
        r = sample.report
        rows.append({"stated_height": height, "stated_void_ratio": void_ratio, "void_ratio": r["void_ratio"],
                     "sample_height": r["sample_height"], "spheres": r["spheres"],
                     "within_0.01": abs(r["void_ratio"] - void_ratio) <= 0.01,
                     "jammed_at_scale": r["compaction"].get("jammed_at_scale")})
    return rows


def _toml(data: dict) -> str:
    import tomli_w
    return tomli_w.dumps(data)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
