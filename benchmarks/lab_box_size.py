"""How the laboratory box's results and cost change with the sphere size: the 60 x 60 x 25 mm
case (cases/lab-60mm.toml) with spheres of a fixed grading (radius_min = 0.6 radius_max) sized so
that the box is H / d mean diameters high (d = radius_min + radius_max), each size on N
packings (`run --seeds`), all at the case's normal stresses:
python benchmarks/lab_box_size.py [--heights 5 6.25 8] [--seeds 3] [--jobs 2] [--out DIR]
[--record docs/results/lab-box-size.json]. A row per size: spheres, the void ratio reached, per
normal stress the peak's mean and standard deviation over the packings and the strain at it,
the envelope with its 95 % intervals, and the wall time of the size's runs."""
import argparse
import json
import time
from pathlib import Path

from tidem.case import case_data
from tidem.engine import backend
from tidem.io.atomic import atomic_write_text
from tidem.io.stamp import measured
from tidem.protocol.repeated import run_seeds

ROOT = Path(__file__).resolve().parent.parent
SHARE = 0.6  # radius_min / radius_max


def sized(data: dict, heights: float) -> dict:
    """The case with spheres whose mean diameter radius_min + radius_max is the box height / heights."""
    d = data["box"]["height"] / heights
    r_max = d / (1 + SHARE)
    return {**data, "name": f"{data['name']}-hd{heights:g}", "soil": {**data["soil"], "radius_min": SHARE * r_max,
                                                                      "radius_max": r_max}}


def size_row(heights: float, radius_max: float, folder: Path, summary: dict, seconds: float) -> dict:
    """The result row of one size from its seeds' summary (tidem/protocol/repeated.py) and their
    own summaries in folder/seed_<s>/ (the largest overlap over the radius at the end of a shear)."""
    runs = summary["runs"]
    env = summary.get("envelope") or {}
    overlaps = [t["largest_overlap"] for r in runs
                for t in json.loads((folder / r["run_dir"] / "summary.json").read_text())["tests"]]
    return {"heights": heights, "seeds": len(runs), "radius_max": radius_max, "largest_overlap": max(overlaps),
            "spheres": [r["sample"]["spheres"] for r in runs], "void_ratio": [r["sample"]["void_ratio"] for r in runs],
            "tests": [{k: t.get(k) for k in ("sigma_n", "peak_shear_stress_mean", "peak_shear_stress_std",
                                             "strain_at_peak_mean", "strain_at_peak_std")} for t in summary["tests"]],
            "cohesion": env.get("cohesion"), "cohesion_ci95": env.get("cohesion_ci95"),
            "friction_deg": env.get("friction_deg"), "friction_deg_ci95": env.get("friction_deg_ci95"),
            "wall_seconds": seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--heights", type=float, nargs="+", default=[5, 6.25, 8])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--out", default="runs/lab-box-size")
    parser.add_argument("--record", help="result file to write (docs/results/lab-box-size.json)")
    args = parser.parse_args()
    backend.init("cpu")
    data = case_data(ROOT / "cases" / "lab-60mm.toml")
    rows = []
    for heights in args.heights:
        started, case = time.perf_counter(), sized(data, heights)
        folder = Path(args.out) / f"hd_{heights:g}"
        summary = run_seeds(case, folder, args.seeds, jobs=args.jobs, render=False)
        rows.append(size_row(heights, case["soil"]["radius_max"], folder, summary, time.perf_counter() - started))
        print(json.dumps(rows[-1]), flush=True)
    result = {"case": data["name"], "what": f"the laboratory box at {len(rows)} sphere sizes, {args.seeds} packings each",
              "command": "python benchmarks/lab_box_size.py " + " ".join(
                  ["--heights", *map(lambda h: f"{h:g}", args.heights), "--seeds", str(args.seeds)]),
              "rows": rows, "measured": measured()}
    if args.record:
        atomic_write_text(Path(args.record), json.dumps(result, indent=2, default=float))


if __name__ == "__main__":
    main()
