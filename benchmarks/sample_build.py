"""Time the stages of a sample build: python benchmarks/sample_build.py CASE.toml [COMPACTION_STEPS].

Runs geometry.sample.build_sample and stamps each progress message; with
COMPACTION_STEPS it stops once the compaction has run that many steps and
prints the time per step (for paper-scale samples that would take hours on a CPU).
"""
import sys
import time

from geometry.sample import build_sample
from tidem.case import load_case
from tidem.engine import backend


class Enough(Exception):
    pass


def main(path: str, compaction_steps: int | None) -> None:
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
    except Enough:
        first_time, _, first_message = next(s for s in stamps if s[1] == "compaction")
        last_time, _, last_message = stamps[-1]
        steps = int(last_message.split()[2].rstrip(",")) - int(first_message.split()[2].rstrip(","))
        print(f"compaction: {steps} steps in {last_time - first_time:.1f} s "
              f"({(last_time - first_time) / steps * 1e3:.2f} ms/step, after the first chunk)")
    print(f"total {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else None)
