"""How dense spheres pack in the laboratory box: the lab case (cases/lab-60mm.toml, frictionless
growth, the lid at its preparation stress) asked for a void ratio no sphere packing reaches
(0.4), so that it jams and ends at the densest, for spheres sized so that the box is H / d
mean diameters high, with the case's grading (radius_min = 0.6 radius_max) and a wide one
(radius_min = 0.3 radius_max), on a few packing seeds:
python benchmarks/densest_packing.py [--heights 5 6.25 8 12] [--seeds 1 2] [--record PATH].
A row per size and grading: spheres, the densest void ratio of each seed, the lid's height
over the box's, the build time."""
import argparse
import copy
import json
import time
from pathlib import Path

from geometry.sample import build_sample
from tidem.case import CaseError, case_data, parse_case
from tidem.engine import backend
from tidem.io.atomic import atomic_write_text
from tidem.io.stamp import measured

ROOT = Path(__file__).resolve().parent.parent
GRADINGS = {"case (r_min 0.6 r_max)": 0.6, "wide (r_min 0.3 r_max)": 0.3}


def sized(data: dict, heights: float, share: float, seed: int) -> dict:
    """The lab case with spheres of mean diameter (radius_min + radius_max) = H / heights, asked for 0.4."""
    d = data["box"]["height"] / heights
    r_max = d / (1 + share)
    out = copy.deepcopy(data)
    out["soil"].update(radius_min=share * r_max, radius_max=r_max, void_ratio=0.4)
    out["test"]["seed"] = seed
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--heights", type=float, nargs="+", default=[5.0, 6.25, 8.0, 12.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--record", default=None)
    args = parser.parse_args()
    backend.init("cpu")
    data = case_data(ROOT / "cases" / "lab-60mm.toml")
    rows = []
    for label, share in GRADINGS.items():
        for heights in args.heights:
            row = {"grading": label, "heights": heights, "void_ratio": [], "spheres": [], "lid_rise": [],
                   "seconds": []}
            try:
                parse_case(sized(data, heights, share, args.seeds[0]))
            except CaseError as error:  # a sphere too large for the box at this grading
                print(label, heights, f"not built: {error}", flush=True)
                continue
            for seed in args.seeds:
                started = time.perf_counter()
                report = build_sample(parse_case(sized(data, heights, share, seed))).report
                row["seconds"].append(time.perf_counter() - started)
                row["void_ratio"].append(report["void_ratio"])
                row["spheres"].append(report["spheres"])
                row["lid_rise"].append(report["compaction"]["lid_height"] / data["box"]["height"] - 1)
                print(label, heights, seed, report["spheres"], f"{report['void_ratio']:.3f}",
                      f"{row['seconds'][-1]:.0f} s", flush=True)
            rows.append(row)
            _write(args.record, rows)  # each size as it is measured
    print(_write(args.record, rows))


def _write(path: str | None, rows: list[dict]) -> str:
    """The record of the rows measured so far, written to `path` when given; its text."""
    text = json.dumps({"measured": measured(), "case": "cases/lab-60mm.toml", "asked_void_ratio": 0.4, "rows": rows},
                      indent=2)
    if path:
        atomic_write_text(Path(path), text)
    return text


if __name__ == "__main__":
    main()
