"""A sweep on the CPU with each run's normal stresses one simulation after the other and as
one ensemble (tidem/engine/ensemble.py), alternating, each sweep in its own process, as
`tidem sweep` runs it (local worker processes, the cores shared out):

    python benchmarks/sweep_ensemble.py [CASE.toml] [--set soil.friction_deg=20,30] [--repeats 2]
        [--jobs 2] [--out benchmarks/results/sweep_ensemble.json]

Every sweep starts with an empty sweep cache; the kernel cache is shared, so the first pair
compiles the kernels each way needs (a user's first sweep) and the later pairs find them there.
Also checked: every run's shear.csv is the same byte for byte both ways. Writes one JSON file.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).parent

SWEEP = """
import sys
from pathlib import Path
from tidem.case import case_data
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import grid
case, setting, jobs, cache, ensemble = sys.argv[1:6]
run_sweep(grid(case_data(case or None), [setting]), Path(cache), jobs=int(jobs), ensemble=ensemble == "1")
"""


def timed_sweep(case: str, setting: str, jobs: int, cache: Path, ensemble: bool, kernels: Path) -> float:
    """Wall seconds of one sweep into an empty `cache` in a process of its own."""
    command = [sys.executable, "-c", SWEEP, case, setting, str(jobs), str(cache), "1" if ensemble else "0"]
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env={**os.environ, "TIDEM_KERNEL_CACHE": str(kernels)})
    return time.perf_counter() - start


def curves(cache: Path) -> dict[str, bytes]:
    return {str(path.relative_to(cache)): path.read_bytes() for path in sorted(cache.glob("*/run/sigma_*/shear.csv"))}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("case", nargs="?", default="", help="case TOML (default: the embedded quick case)")
    parser.add_argument("--set", dest="setting", default="soil.friction_deg=20,30")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=str(HERE / "results" / "sweep_ensemble.json"))
    args = parser.parse_args()
    from tidem.io.stamp import measured
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k in range(args.repeats):
            row = {}
            for ensemble in (False, True):
                name = f"{'ensemble' if ensemble else 'plain'}-{k}"
                row[f"{name.split('-')[0]}_s"] = timed_sweep(args.case, args.setting, args.jobs, tmp / name, ensemble,
                                                            tmp / "kernels")
            plain, together = curves(tmp / f"plain-{k}"), curves(tmp / f"ensemble-{k}")
            row["same_curves"] = bool(plain) and plain == together
            row["curves"] = len(plain)
            rows.append(row)
            print(json.dumps(row), flush=True)
        records = [json.loads(p.read_text()) for p in sorted((tmp / "plain-0").glob("*/record.json"))]
    result = {"measured": measured(), "case": args.case or "embedded quick case", "set": args.setting,
              "jobs": args.jobs, "spheres": records[0]["tests"][0]["spheres"],
              "normal_stresses_kpa": [t["sigma_n"] / 1e3 for t in records[0]["tests"]], "runs": rows}
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
