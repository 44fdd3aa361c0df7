"""Command line: `python -m tidem SUBCOMMAND` (see shared/spec/interfaces.md)."""
from __future__ import annotations

import argparse
import json
import sys

from tidem.engine.backend import ARCHES


def _bench(args) -> int:
    from tidem.bench import run_bench
    result = run_bench(args.packing, steps=args.steps, arch=args.arch, warmup=args.warmup)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>22}: {value}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tidem", description=__doc__)
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND")
    bench = sub.add_parser("bench", help="time the engine on a sphere packing (x y z r file)")
    bench.add_argument("--packing", required=True, help="sphere packing text file (x y z r [clump])")
    bench.add_argument("--steps", type=int, default=200, help="timed steps (default 200)")
    bench.add_argument("--warmup", type=int, default=20, help="untimed steps first, compilation included")
    bench.add_argument("--arch", choices=ARCHES, default="auto", help="Taichi backend (default auto)")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.set_defaults(func=_bench)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError, KeyError) as err:
        print(f"tidem {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
