"""The whole run of a case, its normal stresses one simulation after the other and as one
ensemble (tidem/engine/ensemble.py), alternating, each `python -m tidem run --no-render` in
its own process, as a user runs it:

    python benchmarks/ensemble_run.py [CASE.toml] [--repeats 2] [--out benchmarks/results/ensemble_run.json]

The first pair compiles the kernels each way needs into an empty kernel cache (a user's
first run); the later pairs find them there. Also checked: every stress's shear.csv is the same
byte for byte both ways. Writes one JSON file (docs/tables.py puts it in the README).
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


def timed_run(case: str | None, out: Path, ensemble: bool, kernels: Path) -> float:
    """Wall seconds of one `tidem run` of the case into out, its kernels cached in `kernels`."""
    command = [sys.executable, "-m", "tidem", "run", *([case] if case else []), "--out", str(out), "--no-render",
               "--quiet", "--ensemble" if ensemble else "--no-ensemble"]
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env={**os.environ, "TIDEM_KERNEL_CACHE": str(kernels)})
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("case", nargs="?", help="case TOML (default: the embedded quick case)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", default=str(HERE / "results" / "ensemble_run.json"))
    args = parser.parse_args()
    from tidem.io.stamp import measured
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            row = {}
            for ensemble in (False, True):
                out = Path(tmp) / f"{'ensemble' if ensemble else 'plain'}-{k}"
                row["ensemble_s" if ensemble else "plain_s"] = timed_run(args.case, out, ensemble, Path(tmp) / "kernels")
            plain, together = (Path(tmp) / f"{name}-{k}" for name in ("plain", "ensemble"))
            summary = json.loads((together / "summary.json").read_text())
            row["same_curves"] = all((plain / d.name / "shear.csv").read_bytes() == (d / "shear.csv").read_bytes()
                                     for d in together.glob("sigma_*"))
            rows.append(row)
    result = {"measured": measured(), "case": summary["case"], "spheres": summary["tests"][0]["spheres"],
              "normal_stresses_kpa": [t["sigma_n"] / 1e3 for t in summary["tests"]], "runs": rows}
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(json.dumps(result))


if __name__ == "__main__":
    main()
