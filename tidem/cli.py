"""Direct shear tests of soil and soil-rock mixtures: run, analyse, render, sweep, calibrate, cross-check with
YADE and diagnose the gap to measured curves (docs/reference/command-line.md)."""
from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from tidem.cli_options import add_arch_argument, add_executor_arguments, add_quiet_argument, run_progress
from tidem.gap.cli import add_gap_parser
from tidem.lab.cli import add_observed_parser


def _bench(args) -> int:
    from tidem.engine.bench import run_bench
    result = run_bench(args.packing, steps=args.steps, arch=args.arch, warmup=args.warmup, phases=args.phases,
                       windows=args.windows,
                       threads=args.threads)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>22}: {value}")
    return 0


def _run(args) -> int:
    from pathlib import Path

    from tidem.case import CaseError, case_data, check_normal_stresses, parse_case
    from tidem.engine import backend
    data = case_data(args.case)
    case = parse_case(data, data["name"])  # all case errors before any computation
    if args.sigma:
        check_normal_stresses(args.sigma)
    observed = _observed_for(case, args.observed) if args.observed else None
    out = Path(args.out or f"runs/{case.name}")
    if args.ensemble is True and args.seeds != 1:
        raise CaseError("--ensemble runs one packing's normal stresses together; it does not combine with --seeds")
    if args.seeds != 1:
        from tidem.protocol.repeated import seed_specs
        seed_specs(data, args.seeds, args.sigma or ())  # its errors (0, negative, too many) before any computation
    backend.init(args.arch)
    if args.seeds > 1:
        from tidem.protocol.repeated import run_seeds
        summary = run_seeds(data, out, args.seeds, args.sigma or (), jobs=args.jobs, scheduler=args.scheduler,
                            arch=args.arch, progress=run_progress(args.quiet, "seeds"), render=not args.no_render, observed=observed)
    else:
        from tidem.protocol.pipeline import run_and_report
        summary = run_and_report(case, out, args.sigma, quiet=args.quiet, resume=args.resume,
                                 render=not args.no_render, observed=observed, ensemble=args.ensemble)
    _print_results(summary)
    for skipped in summary.get("skipped", []):
        print(f"skipped {skipped}")
    report = out / "report.html"
    made = report.exists() and (args.seeds > 1 or not args.no_render)  # report_stages writes it unless --no-render
    print(f"results in {out}/" + (f", report {report}" if made else " (no report: --no-render)"))
    return 0


def _study(args) -> int:
    from pathlib import Path

    from tidem.protocol.box_size import box_size_study, sized_case
    from tidem.case import case_data, check_normal_stresses
    from tidem.sweep.spec import RunSpec, parse_settings
    data = RunSpec(case_data(args.case), parse_settings(args.set)).resolved_data()
    name = RunSpec(data).case().name  # all case errors before any computation
    for n in args.diameters:
        sized_case(data, n)
    if args.sigma:
        check_normal_stresses(args.sigma)
    out = Path(args.out or f"runs/box-size-{name}")
    study = box_size_study(data, out, args.diameters, args.seeds, args.sigma or (), jobs=args.jobs,
                           scheduler=args.scheduler, progress=run_progress(args.quiet, "box-size study"))
    for r in study["rows"]:
        print(f"{r['diameters']:g} d ({r['box']:.3f} m, {r['spheres']:.0f} spheres, {r['seeds']} seeds): "
              f"c = {r['cohesion'] / 1e3:.2f} kPa, phi = {r['friction_deg']:.1f} deg")
    print(f"study in {out}/box_size.json, box_size.csv, box_size.png")
    return 0


def _observed_for(case, path: str):
    """The observed curves of --observed, checked against the case's box."""
    from tidem.lab.observed import check_same_box, read_observed
    observed = read_observed(path)
    check_same_box(case, observed)
    return observed


def _print_results(summary: dict) -> None:
    """The peaks, the envelope and the localization of a run's (or a seeds run's) summary."""
    def pm(test, key, scale, digits):
        text = f"{scale * test[key]:.{digits}f}"
        return text + (f" +- {scale * test[key + '_std']:.{digits}f}" if test.get(key + "_std") is not None else "")
    seeds = summary.get("seeds")
    if seeds:
        print(f"{len(seeds)} packings (seeds {', '.join(str(s) for s in seeds)}): mean +- sample standard deviation")
    for test in summary["tests"]:
        servo = f", servo error max {test['servo_error_max']:.1e}" if "servo_error_max" in test else ""
        if test.get("largest_overlap") is not None:
            servo += f", overlap max {100 * test['largest_overlap']:.2g} % of a radius"
        print(f"sigma_n {test['sigma_n'] / 1e3:7.2f} kPa: peak {pm(test, 'peak_shear_stress', 1e-3, 2)} kPa "
              f"at strain {pm(test, 'strain_at_peak', 1, 3)}, residual {pm(test, 'residual_shear_stress', 1e-3, 2)} "
              f"kPa, max dilation {pm(test, 'max_dilation', 1e3, 2)} mm{servo}")
    if "envelope" in summary:
        env = summary["envelope"]
        interval = (f" (95 % intervals {env['cohesion_ci95'][0] / 1e3:.2f} to {env['cohesion_ci95'][1] / 1e3:.2f} kPa, "
                    f"{env['friction_deg_ci95'][0]:.1f} to {env['friction_deg_ci95'][1]:.1f} deg)"
                    if "cohesion_ci95" in env else f" (r2 = {env['r2']:.3f})")
        print(f"Mohr-Coulomb envelope: c = {env['cohesion'] / 1e3:.2f} kPa, phi = {env['friction_deg']:.1f} deg"
              + interval)
    for test in summary["tests"]:
        a = test.get("analysis")
        if a and not seeds:
            print(f"sigma_n {test['sigma_n'] / 1e3:7.2f} kPa: {_zones(a)}")
    from tidem.gap.features import unit_of
    for row in summary.get("observed", []):
        where = "envelope" if row["sigma_kpa"] is None else f"{row['sigma_kpa']:g} kPa"
        z = "" if row["z"] is None else f" ({row['z']:+.1f} std)"
        print(f"observed {where} {row['quantity']} ({unit_of(row['quantity'])}): model {row['model']:.4g}, "
              f"observed {row['observed']:.4g}{z}")


def _zones(a: dict) -> str:
    """One line of a normal stress's analyses (tidem/analysis/analyze.py headline)."""
    def width(key):
        value = a[key]
        return "not found" if value is None else f"{1e3 * value:.0f} mm ({a[key + '_in_d']:.1f} d)"
    return (f"rotation zone {width('rotation_zone_width')}, dilation zone {width('dilation_zone_width')}, "
            f"d = {1e3 * a['mean_soil_diameter']:.1f} mm; force anisotropy peak {a['force_anisotropy_peak']:.2f} "
            f"at strain {a['anisotropy_peak_strain']:.3f}; shear surface roughness {1e3 * a['shear_surface']['std_z']:.1f} mm")


def _analyze(args) -> int:
    from pathlib import Path

    from tidem.analysis import snapshot as snapshot_io
    from tidem.analysis.analyze import analyze_run
    from tidem.protocol.pipeline import NO_SNAPSHOTS
    from tidem.report.plots import all_plots
    run_dir = Path(args.run_dir)
    snapshots = snapshot_io.run_has_snapshots(run_dir)
    results = analyze_run(run_dir) if snapshots else {}
    plots = all_plots(run_dir)
    for name, a in results.items():
        print(f"{name}: {_zones(a)}")
    tables = f"tables in {run_dir}/sigma_*/analysis/" if snapshots else f"skipped {NO_SNAPSHOTS}"
    print(f"{tables}; {len(plots)} figures in {run_dir}/plots/")
    return 0


def _render(args) -> int:
    from pathlib import Path

    from tidem.engine import backend
    backend.init(args.arch)
    from tidem.render.run_renders import render_run
    written = render_run(Path(args.run_dir), width=args.width, animate=not args.no_animations)
    print(f"{len(written['pictures'])} pictures and {len(written['animations'])} animations in "
          f"{args.run_dir}/renders/, VTK in sigma_*/vtk/, report {written['report'][0]}")
    return 0


def _gallery(args) -> int:
    from pathlib import Path

    from tidem.engine import backend
    backend.init(args.arch)
    from tidem.render.gallery import make_gallery
    copied = make_gallery(Path(args.out), Path(args.runs), quiet=args.quiet)
    print(f"{len(copied)} gallery files in {args.out}/")
    return 0


def _sweep(args) -> int:
    from pathlib import Path

    from tidem.sweep.executor import run_sweep, sweep_table
    from tidem.case import case_data
    from tidem.sweep.spec import grid
    specs = grid(case_data(args.case), args.set or [], args.sigma or ())  # every run checked first
    out = Path(args.out or f"runs/sweep-{specs[0].case().name}")
    records = run_sweep(specs, out / "runs", jobs=args.jobs, scheduler=args.scheduler, arch=args.arch,
                        progress=run_progress(args.quiet, "sweep"))
    table = sweep_table(records)
    from tidem.io.atomic import atomic_write_text
    atomic_write_text(out / "sweep.csv", table.to_csv(index=False))
    print(table.drop(columns=["key"]).to_string(index=False))
    print(f"table in {out}/sweep.csv; runs cached in {out}/runs/")
    return 0 if all(r["status"] == "done" for r in records) else 3


def _calibrate(args) -> int:
    from pathlib import Path

    from tidem.sweep.calibrate import calibrate, parse_bounds, parse_weights
    from tidem.case import case_data
    data = case_data(args.case)
    out = Path(args.out or f"runs/calibrate-{data['name']}")
    report = calibrate(data, args.observed, parse_bounds(args.params), out, args.holdout_sigma or (),
                       jobs=args.jobs, scheduler=args.scheduler, max_evaluations=args.max_evaluations,
                       progress=run_progress(args.quiet, "calibration"), seeds=args.seeds,
                       weights=parse_weights(args.weights))
    for name, p in report["parameters"].items():
        low, high = p["bounds"]
        if p["at_bound"]:
            print(f"WARNING {name} = {p['value']:.4g} sits at its {'lower' if p['at_bound'] == 'low' else 'upper'} "
                  f"bound ({low:g}:{high:g}): not a fit; the curves asked for a value beyond it (widen the bound, or "
                  f"no value of it makes the model's curves look like the measured ones)")
        elif p["std_packing"] is None:
            print(f"{name} = {p['value']:.4g} +- {p['std']:.2g} (bounds {low:g}:{high:g}; the fit's curvature on one "
                  f"packing: --seeds N fits on N packings and adds their scatter)")
        else:
            print(f"{name} = {p['value']:.4g} +- {p['std']:.2g} (bounds {low:g}:{high:g}; on {len(report['seeds'])} "
                  f"packings, one packing alone moves it by {p['std_packing']:.2g})")
    for part in ("calibration", "holdout"):
        for sigma, e in report.get(part, {}).items():
            print(f"{part} {sigma} kPa: curve error {100 * e['curve_rms_relative']:.1f} % of the peak, "
                  f"peak error {100 * e['peak_relative_error']:+.1f} %")
    for sigma, r in report["observed_repeats"].items():
        print(f"observed repeats at {sigma} kPa: peaks spread {100 * r['peak_spread']:.1f} % of their mean "
              f"({len(r['peaks'])} specimens)")
    print(f"fitted case {report['fitted_case']}")
    print(f"{report['runs']} runs; report in {out}/calibration.json, figures {out}/fit_*.png")
    return 0


def _crosscheck(args) -> int:
    import shutil
    from pathlib import Path

    from tidem.case import load_case
    case = load_case(args.case)
    if shutil.which(args.yade) is None:
        print(f"tidem crosscheck: {args.yade!r} not found. YADE is not installed: apt-get install yade "
              f"(Debian/Ubuntu, YADE 2023.02a), then run again", file=sys.stderr)
        return 2
    from tidem.engine import backend
    backend.init("cpu")
    from tidem.crosscheck.direct_shear import crosscheck_yade
    sigmas = sorted(case.test.normal_stresses_kpa)
    if args.quick:
        sigmas = [sigmas[0], sigmas[-1]] if len(sigmas) > 1 else sigmas
    out = Path(args.out or f"runs/crosscheck-{case.name}")
    say = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    comparison = crosscheck_yade(case, out, sigmas, yade=args.yade, threads=args.threads, say=say)
    for row in comparison["rows"]:
        unit, scale = ("s", 1.0) if row["quantity"] == "seconds" else (
            ("mm", 1e3) if row["quantity"] == "max_dilation" else ("kPa", 1e-3))
        seed = "" if row["quantity"] == "seconds" else f", other seed {scale * row['tidem_other_seed']:.2f}"
        print(f"{row['sigma_kpa']:g} kPa {row['quantity']}: tidem {scale * row['tidem']:.2f} {unit}, "
              f"YADE {scale * row['yade']:.2f} {unit} ({100 * row['yade_vs_tidem']:+.1f} %){seed}")
    print(f"comparison in {out}/comparison.json, comparison.csv, comparison.png")
    return 0


def _sample(args) -> int:
    import shutil
    from pathlib import Path

    from tidem.case import load_case
    from tidem.engine import backend
    case = load_case(args.case)
    if args.engine == "yade":
        return _yade_sample(case, args)
    backend.init(args.arch)
    from geometry.sample import cached_sample, void_ratio_missed
    from tidem.protocol.runner import progress_printer
    say = (lambda message: None) if args.quiet else progress_printer()
    sample, folder, built = cached_sample(case, progress=lambda m: say(f"sample: {m}"))
    out = Path(args.out or f"runs/{case.name}/sample")
    if out.resolve() != folder.resolve():
        out.mkdir(parents=True, exist_ok=True)
        for path in folder.iterdir():
            shutil.copyfile(path, out / path.name)
    r = sample.report
    target = "from the file" if r["void_ratio_target"] is None else f"target {r['void_ratio_target']:g}"
    print(f"{'built' if built else 'reused cached'} sample {folder.name}: {r['spheres']} spheres "
          f"({r['soil_spheres']} soil, {r['rock_spheres']} in {r['blocks']} blocks), void ratio "
          f"{r['void_ratio']:.3f} ({target}), coordination "
          f"{r['compaction']['coordination_number']:.2f}")
    if r["blocks"]:
        print(f"rock content {100 * r['rock_content']:.2f} % (target {100 * r['rock_content_target']:g} %), "
              f"grading within {r['grading_max_deviation_percent']:.1f} % passing, block fill fraction "
              f"{r['fill_fraction_mean']:.3f} (min {r['fill_fraction_min']:.3f}), protrusion {r['protrusion_max']:.1e} m")
    if void_ratio_missed(r):
        print(void_ratio_missed(r))
    print(f"build time {r['build_seconds']:.1f} s; files in {out}/ (sample.txt: x y z r clump)")
    return 0


def _yade_sample(case, args) -> int:
    """`sample --engine yade`: YADE's own preparation (tidem/crosscheck/preparation.py)."""
    import shutil
    from pathlib import Path

    if shutil.which(args.yade) is None:
        print(f"tidem sample: {args.yade!r} not found. YADE is not installed: apt-get install yade "
              f"(Debian/Ubuntu, YADE 2023.02a), then run again", file=sys.stderr)
        return 2
    from tidem.crosscheck.preparation import prepare_in_yade
    out = Path(args.out or f"runs/{case.name}/sample-yade")
    if not args.quiet:
        print(f"YADE prepares the specimen in {out} (deposition, then a plate at "
              f"{case.soil.preparation_stress_kpa:g} kPa)", file=sys.stderr, flush=True)
    r = prepare_in_yade(case, out, yade=args.yade, threads=args.threads)
    print(f"YADE's specimen: {r['spheres']} spheres, the plate at {r['plate_height']:.5g} m, void ratio "
          f"{r['void_ratio']:.3f} under it ({r['compaction_steps'] + r['settle_steps']} steps, {r['seconds']:.0f} s)")
    print(f"use it as [sample] file = \"{r['file']}\" with [box] height = {r['plate_height']:.5g} (or more)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tidem", description=__doc__)
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND")
    run = sub.add_parser("run", help="run a direct shear case (no CASE: the embedded quick soil case)")
    run.add_argument("case", nargs="?", help="case TOML file (see cases/)")
    run.add_argument("--out", help="run directory (default runs/<case name>)")
    run.add_argument("--sigma", type=float, nargs="+", metavar="KPA", help="normal stresses (kPa), overriding the case")
    add_arch_argument(run)
    add_quiet_argument(run)
    run.add_argument("--resume", action="store_true",
                     help="continue the run in --out that stopped (finished normal stresses are kept)")
    run.add_argument("--no-render", action="store_true", help="skip the renders, animations and report")
    run.add_argument("--ensemble", action=argparse.BooleanOptionalAction, default=None,
                     help="run the normal stresses together as one simulation's members (the same curves, one "
                          "checkpoint for all); default: when they have at most 10,000 spheres in all; a resumed run "
                          "continues as its checkpoints were left")
    run.add_argument("--seeds", type=int, default=1, metavar="N",
                     help="N packings of the case (seeds seed .. seed+N-1), each in OUT/seed_<s>/; mean and "
                          "standard deviation per normal stress, the envelope's 95 %% intervals")
    run.add_argument("--observed", metavar="OBS.toml", help="measured curves (the calibration's format) to overlay "
                                                           "and compare")
    add_executor_arguments(run)
    run.set_defaults(func=_run)
    analyze = sub.add_parser("analyze", help="rotation, Voronoi strain, fabric and shear surface of a run's snapshots, and its figures")
    analyze.add_argument("run_dir", help="a run directory (--out of `tidem run`), finished or interrupted")
    analyze.set_defaults(func=_analyze)
    render = sub.add_parser("render", help="pictures, animations, VTK files and the HTML report of a run")
    render.add_argument("run_dir", help="a run directory with snapshots (analysed: volumetric strain pictures too)")
    render.add_argument("--width", type=int, default=640, help="picture width in pixels (default 640)")
    render.add_argument("--no-animations", action="store_true", help="pictures, VTK and report only")
    add_arch_argument(render)
    render.set_defaults(func=_render)
    gallery = sub.add_parser("gallery", help="the renders/ gallery of the quick cases (runs them unless finished)")
    gallery.add_argument("--out", default="renders", help="gallery folder (default renders)")
    gallery.add_argument("--runs", default="runs", help="where the quick cases' runs are or go (default runs)")
    add_arch_argument(gallery)
    add_quiet_argument(gallery)
    gallery.set_defaults(func=_gallery)
    sweep = sub.add_parser("sweep", help="runs of every combination of --set values (local processes or Dask)")
    sweep.add_argument("case", nargs="?", help="case TOML file (no CASE: the embedded quick soil case)")
    sweep.add_argument("--set", action="append", metavar="SECTION.KEY=V1,V2,...",
                       help="values of a case key to sweep (repeat for a grid)")
    sweep.add_argument("--sigma", type=float, nargs="+", metavar="KPA", help="normal stresses (kPa) of every run")
    sweep.add_argument("--out", help="sweep folder (default runs/sweep-<case>): sweep.csv and the cached runs")
    add_executor_arguments(sweep)
    add_arch_argument(sweep, "cpu", " of each run")
    add_quiet_argument(sweep)
    sweep.set_defaults(func=_sweep)
    calib = sub.add_parser("calibrate", help="fit micro-parameters to observed curves")
    calib.add_argument("case", nargs="?", help="case TOML file (no CASE: the embedded quick soil case)")
    calib.add_argument("--observed", required=True, help="TOML/JSON index of the observed curves")
    calib.add_argument("--params", required=True, nargs="+", metavar="SECTION.KEY=LO:HI",
                       help="parameters to fit and their bounds")
    calib.add_argument("--holdout-sigma", type=float, nargs="+", metavar="KPA",
                       help="observed normal stresses kept out of the fit and predicted")
    calib.add_argument("--max-evaluations", type=int, default=12, help="optimizer iterations (default 12)")
    calib.add_argument("--seeds", type=int, default=1, metavar="N",
                       help="fit on N packings (the case's seed and the next ones); the uncertainty adds their scatter")
    calib.add_argument("--weights", nargs="+", metavar="PART=W",
                       help="the loss's parts: curve, dilation, peak (default curve=1,dilation=1,peak=0)")
    calib.add_argument("--out", help="folder (default runs/calibrate-<case>)")
    add_executor_arguments(calib)
    add_quiet_argument(calib)
    calib.set_defaults(func=_calibrate)
    cross = sub.add_parser("crosscheck", help="the same direct shear test in tidem and in another engine")
    cross.add_argument("engine", choices=["yade"], help="the engine to compare with")
    cross.add_argument("--case", help="case TOML file, soil or S-RM (default: the embedded quick soil case)")
    cross.add_argument("--quick", action="store_true", help="only the lowest and highest normal stresses")
    cross.add_argument("--out", help="folder (default runs/crosscheck-<case>)")
    cross.add_argument("--threads", type=int, default=2, help="YADE threads (-j, default 2)")
    cross.add_argument("--yade", default="yade", help="the YADE executable (default yade)")
    add_quiet_argument(cross)
    cross.set_defaults(func=_crosscheck)
    sample = sub.add_parser("sample", help="build (or reuse from the cache) a case's sample and export it")
    sample.add_argument("case", nargs="?", help="case TOML file (no CASE: the embedded quick soil case)")
    sample.add_argument("--out", help="export folder (default runs/<case name>/sample)")
    add_arch_argument(sample)
    sample.add_argument("--engine", choices=["tidem", "yade"], default="tidem",
                        help="who prepares it (yade: YADE's deposition under a plate, written as a [sample] file)")
    sample.add_argument("--yade", default="yade", help="the YADE executable (default yade)")
    sample.add_argument("--threads", type=int, default=2, help="YADE threads (-j, default 2)")
    add_quiet_argument(sample)
    sample.set_defaults(func=_sample)
    add_gap_parser(sub)
    add_observed_parser(sub)
    study = sub.add_parser("study", help="studies of a case: box-size (its results against the box in mean diameters)")
    study.add_argument("kind", choices=["box-size"], help="which study")
    study.add_argument("case", nargs="?", help="a soil case TOML file (no CASE: the embedded quick soil case)")
    study.add_argument("--diameters", type=float, nargs="+", default=[8, 12, 16, 24], metavar="N",
                       help="box sizes in mean soil diameters (default 8 12 16 24)")
    study.add_argument("--seeds", type=int, nargs="+", default=[3], metavar="N",
                       help="packings per size: one count or one per size (default 3)")
    study.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="a case change for every run")
    study.add_argument("--sigma", type=float, nargs="+", metavar="KPA", help="normal stresses (kPa), overriding the case")
    study.add_argument("--out", help="folder (default runs/box-size-<case>)")
    add_executor_arguments(study)
    add_quiet_argument(study)
    study.set_defaults(func=_study)
    bench = sub.add_parser("bench", help="time the engine on a sphere packing (x y z r file)")
    bench.add_argument("--packing", required=True, help="sphere packing text file (x y z r [clump])")
    bench.add_argument("--steps", type=int, default=200, help="timed steps (default 200)")
    bench.add_argument("--warmup", type=int, default=20, help="untimed steps first, compilation included")
    bench.add_argument("--windows", type=int, default=1, help="timed windows of --steps steps; the median counts")
    add_arch_argument(bench)
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--phases", action="store_true",
                       help="also time each phase of the step (neighbour search, contacts, walls, integration)")
    bench.add_argument("--threads", type=int, help="CPU threads (default: all cores)")
    bench.set_defaults(func=_bench)
    return parser


def _output_folder(args):
    """Where the command writes (its --out, or the run folder it reads and adds to; the default
    --out folders all lie under runs/), None for a command that writes nothing."""
    if getattr(args, "out", None):
        return Path(args.out)
    if getattr(args, "run_dir", None):
        return Path(args.run_dir)
    return Path("runs") if hasattr(args, "out") else None


def main(argv=None) -> int:
    from tidem.io.atomic import OutputError, check_writable, remove_orphaned_temporaries
    from tidem.processes import Stopped, stop_signals_raise
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    stop_signals_raise()
    try:
        folder = _output_folder(args)
        if folder is not None:
            check_writable(folder)  # a read-only folder is named before any computation
            remove_orphaned_temporaries(folder)
        return args.func(args)
    except OutputError as err:
        print(f"tidem {args.command}: error: {err.strerror}", file=sys.stderr)
        return 2
    except (ValueError, FileNotFoundError, KeyError) as err:
        print(f"tidem {args.command}: error: {err}", file=sys.stderr)
        return 2
    except (RuntimeError, KeyboardInterrupt) as err:
        one_run = args.command == "run" and args.seeds == 1  # the others continue from their caches
        hint = "continue with the same command and --resume" if one_run else "run the same command again to continue"
        reason = f" by {signal.Signals(err.signum).name}" if isinstance(err, Stopped) else f": {err or 'interrupted'}"
        print(f"tidem {args.command}: stopped{reason}; what finished is kept"
              f"{f' in {folder}' if folder is not None else ''}; {hint}", file=sys.stderr)
        return 128 + err.signum if isinstance(err, Stopped) else 3

if __name__ == "__main__":
    sys.exit(main())
