"""Command-line options that several subcommands share (tidem/cli.py, tidem/gap/cli.py), and
the progress lines of the long ones."""
import sys
import time

from tidem.engine.backend import ARCHES


def add_executor_arguments(parser) -> None:
    """Where a sweep's runs go: --jobs local processes or a Dask --scheduler."""
    parser.add_argument("--jobs", type=int, help="local processes (default: all cores)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a Dask scheduler to send the runs to")


def add_arch_argument(parser, default: str = "auto", of: str = "") -> None:
    """--arch: the Taichi backend (`of`: whose, e.g. " of each run")."""
    parser.add_argument("--arch", choices=ARCHES, default=default, help=f"Taichi backend{of} (default {default})")


def add_quiet_argument(parser) -> None:
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def run_progress(quiet: bool, what: str = "runs"):
    """The sweep executor's progress(done, total, record) for a long command: on stderr a line
    per finished run with the count and, from the mean wall time of the runs finished so far in
    this batch, an estimate of the time left; None (silent) with --quiet."""
    if quiet:
        return None
    batch = {"started": time.monotonic(), "cached": 0}

    def progress(done: int, total: int, record: dict | None) -> None:
        if record is None:  # a batch starts: `done` of its runs were cached
            batch.update(started=time.monotonic(), cached=done)
            return
        ran = done - batch["cached"]
        state = record["status"] if record["status"] == "done" else f"FAILED: {record['error']}"
        left = "" if done >= total or ran <= 0 else (
            f", about {_duration((time.monotonic() - batch['started']) / ran * (total - done))} left")
        print(f"{what}: {done} of {total} runs done{left} ({record['overrides'] or 'the case'}: {state})",
              file=sys.stderr, flush=True)
    return progress
