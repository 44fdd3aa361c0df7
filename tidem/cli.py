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


def _run(args) -> int:
    from pathlib import Path

    from tidem.case import load_case
    from tidem.engine import backend
    case = load_case(args.case)  # all case errors before any computation
    backend.init(args.arch)
    from tidem.protocol.direct_shear import run_case
    out = Path(args.out or f"runs/{case.name}")
    summary = run_case(case, out, args.sigma, quiet=args.quiet, resume=args.resume)
    for test in summary["tests"]:
        print(f"sigma_n {test['sigma_n'] / 1e3:7.2f} kPa: peak {test['peak_shear_stress'] / 1e3:7.2f} kPa "
              f"at strain {test['strain_at_peak']:.3f}, residual {test['residual_shear_stress'] / 1e3:6.2f} kPa, "
              f"max dilation {1e3 * test['max_dilation']:6.2f} mm, servo error max {test['servo_error_max']:.1e}")
    if "envelope" in summary:
        env = summary["envelope"]
        print(f"Mohr-Coulomb envelope: c = {env['cohesion'] / 1e3:.2f} kPa, phi = {env['friction_deg']:.1f} deg "
              f"(r2 = {env['r2']:.3f})")
    print(f"results in {out}/")
    return 0


def _analyze(args) -> int:
    from pathlib import Path

    from tidem.analysis.analyze import analyze_run
    from tidem.report.plots import all_plots
    results = analyze_run(Path(args.run_dir))
    plots = all_plots(Path(args.run_dir))
    def mm(width):
        return "not found" if width is None else f"{1e3 * width:.0f} mm"

    def in_d(width):
        return "" if width is None else f" ({width:.1f} d)"

    for name, a in results.items():
        print(f"{name}: rotation zone {mm(a['rotation_zone_width'])}{in_d(a['rotation_zone_width_in_d'])}, "
              f"dilation zone {mm(a['dilation_zone_width'])}{in_d(a['dilation_zone_width_in_d'])}, "
              f"d = {1e3 * a['mean_soil_diameter']:.1f} mm; force anisotropy peak "
              f"{a['force_anisotropy_peak']:.2f} at strain {a['anisotropy_peak_strain']:.3f}; shear surface "
              f"roughness {1e3 * a['shear_surface']['std_z']:.1f} mm")
    print(f"tables in {args.run_dir}/sigma_*/analysis/, {len(plots)} figures in {args.run_dir}/plots/")
    return 0


def _sample(args) -> int:
    import shutil
    from pathlib import Path

    from tidem.case import load_case
    from tidem.engine import backend
    case = load_case(args.case)
    backend.init(args.arch)
    from geometry.sample import cached_sample
    from tidem.protocol.direct_shear import progress_printer
    say = (lambda message: None) if args.quiet else progress_printer()
    sample, folder, built = cached_sample(case, progress=lambda m: say(f"sample: {m}"))
    out = Path(args.out or f"runs/{case.name}/sample")
    if out.resolve() != folder.resolve():
        out.mkdir(parents=True, exist_ok=True)
        for path in folder.iterdir():
            shutil.copyfile(path, out / path.name)
    r = sample.report
    print(f"{'built' if built else 'reused cached'} sample {folder.name}: {r['spheres']} spheres "
          f"({r['soil_spheres']} soil, {r['rock_spheres']} in {r['blocks']} blocks), void ratio "
          f"{r['void_ratio']:.3f} (target {r['void_ratio_target']:g}"
          f"{'' if r['void_ratio_reached'] else ', not reached'}), coordination "
          f"{r['compaction']['coordination_number']:.2f}")
    if r["blocks"]:
        print(f"rock content {100 * r['rock_content']:.2f} % (target {100 * r['rock_content_target']:g} %), "
              f"grading within {r['grading_max_deviation_percent']:.1f} % passing, block fill fraction "
              f"{r['fill_fraction_mean']:.3f} (min {r['fill_fraction_min']:.3f}), protrusion {r['protrusion_max']:.1e} m")
    print(f"build time {r['build_seconds']:.1f} s; files in {out}/ (sample.txt: x y z r clump)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tidem", description=__doc__)
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND")
    run = sub.add_parser("run", help="run a direct shear case (no CASE: the embedded quick soil case)")
    run.add_argument("case", nargs="?", help="case TOML file (see cases/)")
    run.add_argument("--out", help="run directory (default runs/<case name>)")
    run.add_argument("--sigma", type=float, nargs="+", metavar="KPA", help="normal stresses (kPa), overriding the case")
    run.add_argument("--arch", choices=ARCHES, default="auto", help="Taichi backend (default auto)")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    run.add_argument("--resume", action="store_true",
                     help="continue the run in --out that stopped (finished normal stresses are kept)")
    run.set_defaults(func=_run)
    analyze = sub.add_parser("analyze", help="rotation, Voronoi strain, fabric and shear surface of a run's snapshots, and its figures")
    analyze.add_argument("run_dir", help="a run directory (--out of `tidem run`), finished or interrupted")
    analyze.set_defaults(func=_analyze)
    sample = sub.add_parser("sample", help="build (or reuse from the cache) a case's sample and export it")
    sample.add_argument("case", nargs="?", help="case TOML file (no CASE: the embedded quick soil case)")
    sample.add_argument("--out", help="export folder (default runs/<case name>/sample)")
    sample.add_argument("--arch", choices=ARCHES, default="auto", help="Taichi backend (default auto)")
    sample.add_argument("--quiet", action="store_true", help="no progress output")
    sample.set_defaults(func=_sample)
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
    except (RuntimeError, KeyboardInterrupt) as err:
        hint = "; continue with the same command and --resume" if args.command == "run" else ""
        print(f"tidem {args.command}: stopped: {err or 'interrupted'}; what was written so far is kept{hint}",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
