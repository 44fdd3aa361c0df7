"""Command-line options that several subcommands share (tidem/cli.py, tidem/gap/cli.py)."""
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
