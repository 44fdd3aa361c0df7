"""Time the stages of a sample build:
python benchmarks/sample_build.py CASE.toml [COMPACTION_STEPS] [--record RESULTS.json].

Runs geometry.sample.build_sample and stamps each progress message; with
COMPACTION_STEPS it stops once the compaction has run that many steps and
prints the time per step (for paper-scale samples that would take hours on a CPU).
With --record, a finished build's row (spheres, steps, density reached, wall time)
replaces the case's row in RESULTS.json (docs/results/sample-builds.json feeds the
README's results table).
"""
import argparse
import json
import time
from pathlib import Path

from geometry.sample import build_sample
from tidem.case import load_case
from tidem.engine import backend
from tidem.io.stamp import measured
from tidem.io.atomic import atomic_write_text


class Enough(Exception):
    pass


def build_row(case_name: str, report: dict) -> dict:
    """The result row of a finished build from its sample report (geometry/sample.py)."""
    keys = ("spheres", "soil_spheres", "rock_spheres", "blocks", "sample_height", "void_ratio",
            "soil_matrix_void_ratio", "void_ratio_target", "rock_content", "build_seconds")
    compaction = report["compaction"]
    return {"case": case_name, **{k: report.get(k) for k in keys}, "method": compaction.get("method", "deposition"),
            "steps": compaction["steps"], "passes": compaction.get("passes"),
            "coordination_number": compaction["coordination_number"]}


def record(path: Path, row: dict) -> None:
    """Replace the case's row in the result file `path` (kept rows keep their own stamps)."""
    data = json.loads(path.read_text()) if path.exists() else {"rows": []}
    rows = [r for r in data["rows"] if r["case"] != row["case"]] + [{**row, "measured": measured()}]
    data = {"measured": measured(), "rows": sorted(rows, key=lambda r: r["case"])}
    atomic_write_text(path, json.dumps(data, indent=2))


def main(path: str, compaction_steps: int | None, record_path: str | None = None) -> None:
    backend.init("auto")
    case = load_case(path)
    start = time.perf_counter()
    stamps = []

    def progress(message: str) -> None:
        now = time.perf_counter() - start
        stage = message.split(":")[0] if message.startswith("compaction") else message
        if not stamps or stamps[-1][1] != stage:
            stamps.append((now, stage, message))
            print(f"{now:8.1f} s  {message}", flush=True)
        if compaction_steps and message.startswith("compaction: step"):
            step = int(message.split()[2].rstrip(","))
            if step >= compaction_steps:
                stamps.append((now, "stopped", message))
                raise Enough

    try:
        sample = build_sample(case, progress)
        print(sample.report)
        if record_path:
            record(Path(record_path), build_row(case.name, sample.report))
    except Enough:
        first_time, _, first_message = next(s for s in stamps if s[1] == "compaction")
        last_time, _, last_message = stamps[-1]
        steps = int(last_message.split()[2].rstrip(",")) - int(first_message.split()[2].rstrip(","))
        print(f"compaction: {steps} steps in {last_time - first_time:.1f} s "
              f"({(last_time - first_time) / steps * 1e3:.2f} ms/step, after the first chunk)")
    print(f"total {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("case")
    parser.add_argument("compaction_steps", nargs="?", type=int, help="stop the compaction after this many steps")
    parser.add_argument("--record", metavar="RESULTS.json", help="write the finished build's row there")
    args = parser.parse_args()
    main(args.case, args.compaction_steps, args.record)
