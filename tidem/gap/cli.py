"""`python -m tidem gap twin | diagnose | validate` (tidem/gap/)."""
from __future__ import annotations

from pathlib import Path

from tidem.case import CaseError
from tidem.cli_options import add_executor_arguments, add_quiet_argument, run_progress


def _twin(args) -> int:
    from tidem.gap.effects import effects_for
    from tidem.gap.twin import make_twin
    from tidem.case import case_data
    from tidem.sweep.spec import RunSpec, parse_settings
    data = case_data(args.case)
    case = RunSpec(data).case()
    if bool(args.effect) == bool(args.set):
        raise CaseError("gap twin: give either --effect NAME --strength X or --set SECTION.KEY=VALUE ...")
    if args.effect:
        effect = effects_for(case, [args.effect])[args.effect]
        off, high = effect.span(case)
        if args.strength is None or not off <= args.strength <= high:
            raise CaseError(f"--strength {args.strength}: {args.effect} takes {off:g} to {high:g} {effect.unit}")
        overrides, truth = effect.overrides(args.strength), {"effect": args.effect, "strength": args.strength,
                                                              "range": [off, high]}
    else:
        overrides = parse_settings(args.set)
        truth = {"effect": "overrides", "overrides": overrides}
    index = make_twin(data, overrides, args.out, truth, seed=args.seed, noise=args.noise, sigmas=args.sigma or (),
                      jobs=args.jobs, scheduler=args.scheduler, fields=args.fields, engine=args.engine,
                      state=args.state)
    print(f"twin data in {index} (the truth in {Path(args.out) / 'truth.json'}; do not give it to the diagnosis)")
    return 0


def _diagnose(args) -> int:
    from tidem.gap.diagnose import diagnose
    from tidem.case import case_data
    d = diagnose(case_data(args.case), args.observed, args.out, args.holdout_sigma, args.effects, args.seeds,
                 args.noise, args.jobs, args.scheduler, args.cache, progress=run_progress(args.quiet, "diagnosis"),
                 nuisance=args.nuisance, nuisance_evaluations=args.nuisance_evaluations,
                 probes=not args.no_probes, effect_seeds=args.effect_seeds)
    if d["nuisance"]:
        fitted = ", ".join(f"{n} = {p['value']:.4g} +- {p['std']:.2g} (range {p['bounds'][0]:g} to {p['bounds'][1]:g})"
                           for n, p in d["nuisance"]["parameters"].items())
        print(f"nuisance fitted first ({d['nuisance']['runs']} runs): {fitted}")
    print(f"verdict: {d['verdict']} (calibration gap index {d['gap_calibration']:.2f}, significant from "
          f"{d['significance_threshold']:.2f}: {d['significant_gap']:g} or the largest seed null gap; over the shape "
          f"features {d['shape_gap_calibration']:.2f}, significant from {d['shape_significance_threshold']:.2f}): "
          f"{d['verdict_text']}")
    for sentence in d["shape"]:
        print(f"  the curves: {sentence}")
    for r in d["ranking"]:
        share = f"{r['explained_fraction']:.2f} confirmed" if r["confirmed"] else \
            f"{r['predicted_explained_fraction']:.2f} predicted"
        t = d["tests"][r["effect"]]
        print(f"  {r['effect']:>20}: strength {r['strength']:.4g} {r['unit']}, explains {share}; its test "
              f"{t['statistic']:.1f} against {t['critical']:.1f}: {'passed' if t['passed'] else 'not passed'}")
    if d["separation"]:
        sep = d["separation"]
        told = ", ".join(f"{a['alternative']} ({a['loss_difference']:+.1f} / {a['spread']:.2f}^2 = "
                         f"{a['scaled_loss_difference']:+.1f}"
                         + (f", {a['when_true_critical']:.1f} when it is the truth" if "when_true" in a else "")
                         + ")" for a in sep["alternatives"])
        print(f"  {sep['effect']} told from (loss difference / the seeds' spread along it squared, separable "
              f"from {sep['separation']:.2f} and, for a probe, beyond what its own runs give): {told}"
              + ("; its fit is at the top of its range" if sep["at_edge"] else ""))
    if d["pair"]:
        p = d["pair"]
        print(f"  pair {' + '.join(p['effects'])} at {p['strengths'][0]:.4g} {p['units'][0]} and "
              f"{p['strengths'][1]:.4g} {p['units'][1]}: explains {p['explained_fraction']:.2f} confirmed")
    _print_power(d["power"])
    print(f"held out {d['holdout_sigmas_kpa']} kPa: gap {d['gap_before']:.2f} before, {d['gap_after']:.2f} after "
          f"(shrinkage {100 * d['shrinkage']:.0f} %); {d['simulations']} simulations")
    print(f"diagnosis in {args.out}/diagnosis.json, report {args.out}/report.html")
    return 0


def _print_power(power: dict) -> None:
    """The power table: per effect, the smallest strength told from the packing scatter."""
    from tidem.gap.power import nameable_text, power_text
    for name, p in power.items():
        seen = "not within its range" if p["detectable_strength"] is None else \
            f"from {p['detectable_strength']:.4g} ({100 * p['fraction_of_range']:.0f} % of its range)"
        print(f"  power: {name} is told from the packing scatter {seen} (gap index at the range's top "
              f"{p['gap_index_at_top']:.2f}, threshold {p['threshold']:.2f})")
        if "test_detectable_strength" in p:
            own = "not within its range" if p["test_detectable_strength"] is None else \
                f"from {p['test_detectable_strength']:.4g} ({100 * p['test_fraction_of_range']:.0f} % of its range)"
            print(f"         by its own test {own} (statistic at the range's top {p['test_statistic_at_top']:.2f}, "
                  f"critical {p['test_critical']:.2f})")
            print(f"         by its own test with {100 * p['power']:.0f} % chance {power_text(p)}")
        if "nameable_strength" in p:
            print(f"         named with confidence {nameable_text(p)}")


def _validate(args) -> int:
    from tidem.gap.validate import validate
    from tidem.case import case_data
    noise = 0.0 if args.noise is None else args.noise  # twins carry no repeats
    report = validate(case_data(args.case), args.out, args.effects, args.seeds, noise, args.twin_seed,
                      holdout_kpa=args.holdout_sigma, jobs=args.jobs, scheduler=args.scheduler,
                      progress=run_progress(args.quiet, "validation"), fields=args.fields, nuisance=args.nuisance,
                      nuisance_evaluations=args.nuisance_evaluations, engine=args.engine,
                      power_check=args.power_check, confirm=args.confirm, probes=not args.no_probes,
                      state=args.state, only=args.twins)
    for row in report["twins"]:
        strength = "" if row["true_strength"] is None else \
            f", strength {row['true_strength']:.4g} -> {row['fitted_strength']:.4g}"
        print(f"{row['twin']:>34}: {row['verdict']:<20} {'ok' if row['correct'] else 'WRONG'}{strength}, "
              f"held-out gap {row['gap_before']:.2f} -> {row['gap_after']:.2f}, ranked first {row['ranked_first']}"
              + ("" if row["acts_on"] is None else
                 f", {'first' if row['ranked_first_in_part'] else 'not first'} in the {row['acts_on']} part"))
    _print_power(report["power"])
    for row in report["power_check"]:
        print(f"power check, {row['twin']} at {row['true_strength']:.4g}: {row['verdict']} "
              f"({'named' if row['correct'] else 'not named'}), gap index {row['gap_calibration']:.2f}")
    if report["ranked_first_fraction"] is not None:
        chance = report["chance_first_in_part"]
        print(f"registered effects ranked first: {100 * report['ranked_first_fraction']:.0f} %; first in the part "
              f"of the curve they act on: {100 * report['ranked_first_in_part_fraction']:.0f} %; named or first "
              f"in their part: {report['named_or_first_in_part']} of {report['registered_twins']}"
              + ("" if chance is None else f" (an effect is first in its part on {100 * chance:.0f} % of the twins "
                                           f"without it)"))
    shrinkage = report["median_holdout_shrinkage"]  # None without a registered effect's twin (--twins none)
    print(f"accuracy {100 * report['accuracy']:.0f} %, median held-out shrinkage "
          f"{'-' if shrinkage is None else f'{shrinkage:.2f}'}, {report['wall_seconds']:.0f} s; "
          f"confusion matrix in {args.out}/confusion.csv")
    return 0


def add_gap_parser(sub) -> None:
    """The `gap` subcommand and its three actions."""
    gap = sub.add_parser("gap", help="diagnose the sim-to-real gap (twin, diagnose, validate)")
    actions = gap.add_subparsers(dest="action", metavar="ACTION", required=True)
    twin = actions.add_parser("twin", help="'measured' data from the model with a hidden effect, another seed, noise")
    twin.add_argument("--case", help="base case TOML (default: the embedded quick soil case)")
    twin.add_argument("--effect", help="a registered effect to switch on")
    twin.add_argument("--strength", type=float, help="its strength, in the effect's unit")
    twin.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                      help="instead of --effect: any case change (an effect outside the registry)")
    twin.add_argument("--seed", type=int, default=1000, help="the twin's packing seed (default 1000)")
    twin.add_argument("--noise", type=float, default=0.02, help="noise on the shear stress, x the peak (default 0.02)")
    twin.add_argument("--sigma", type=float, nargs="+", metavar="KPA", help="normal stresses (default the case's)")
    twin.add_argument("--out", required=True, help="folder for observed.toml, its CSVs and truth.json")
    twin.add_argument("--fields", action="store_true", help="also write each normal stress's end-of-shear "
                      "height profile (displacement ratio, rotation per layer)")
    twin.add_argument("--engine", choices=("tidem", "yade"), default="tidem",
                      help="the engine that makes the twin's curves (yade: YADE 2023.02a on the same sample)")
    twin.add_argument("--state", action="store_true", help="also state each specimen's void ratio and height "
                      "in the index (the diagnosis then builds the model's samples to them)")
    add_executor_arguments(twin)
    twin.set_defaults(func=_twin)
    diag = actions.add_parser("diagnose", help="where the gap lies, which effect explains it, how far it shrinks")
    diag.add_argument("--observed", required=True, help="TOML/JSON index of the observed curves")
    diag.add_argument("--case", help="base case TOML (default: the embedded quick soil case)")
    diag.add_argument("--out", required=True, help="folder for diagnosis.json, where.csv, ranking.csv, report.html")
    diag.add_argument("--cache", help="run cache (default OUT/runs)")
    diag.add_argument("--effect-seeds", type=int, default=1, metavar="K",
                      help="each effect's top run also on the next K - 1 seeds, for its size across packings in "
                           "the power table (default 1: the signature's packing alone; K - 1 more runs per effect)")
    _common(diag)
    diag.set_defaults(func=_diagnose)
    val = actions.add_parser("validate", help="twins of every effect, a null and an unregistered one, diagnosed blind")
    val.add_argument("--case", help="base case TOML (default: the embedded quick soil case)")
    val.add_argument("--out", required=True, help="folder for validation.json, confusion.csv and the twins")
    val.add_argument("--twin-seed", type=int, default=1000, help="the twins' packing seed (default 1000)")
    val.add_argument("--fields", action="store_true", help="twins with observed end-of-shear height profiles")
    val.add_argument("--engine", choices=("tidem", "yade"), default="tidem",
                     help="the engine that makes the twins (yade: YADE 2023.02a on the same samples)")
    val.add_argument("--confirm", type=int, default=2, metavar="N",
                     help="effects confirmed by a run per twin (default 2; 0: ranking only, no confirming runs)")
    val.add_argument("--state", action="store_true", help="each twin states its specimens' void ratio and "
                     "height, and the diagnosis builds the model's samples to them (no twin shares the model's runs)")
    val.add_argument("--twins", nargs="+", metavar="NAME", help="only these twins, by name (an effect's, none, "
                     "softer_grains, finer_grading, denser_sample; default all); a later whole run on OUT keeps them")
    val.add_argument("--power-check", action="store_true", help="also a twin just above each effect's "
                     "detectable strength (1.2 x it), to check the power table")
    _common(val)
    val.set_defaults(func=_validate, noise=0.02)


def _common(parser) -> None:
    from tidem.gap.diagnose import SEEDS
    parser.add_argument("--holdout-sigma", type=float, nargs="+", metavar="KPA",
                        help="observed normal stresses kept out of the diagnosis (default the largest)")
    parser.add_argument("--effects", nargs="+", metavar="NAME", help="registered effects to consider (default all)")
    parser.add_argument("--seeds", type=int, default=SEEDS,
                        help=f"packing seeds of the model's scatter, 3 to 20 (default {SEEDS})")
    parser.add_argument("--noise", type=float, default=None,
                        help="measurement noise of the shear stress, x the peak (default: the observed repeats' noise "
                             "on their mean curves, 0 without repeats; validate: 0.02)")
    parser.add_argument("--nuisance", nargs="+", metavar="SECTION.KEY=LO:HI",
                        help="ordinary parameters fitted first on the calibration stresses: 'default' (soil friction "
                             "and Young's modulus) or section.key=lo:hi ... (default: none)")
    parser.add_argument("--nuisance-evaluations", type=int, default=3, metavar="N",
                        help="the nuisance fit's evaluations (each 1 + 2 x parameters runs; default 3)")
    parser.add_argument("--no-probes", action="store_true",
                        help="skip the unregistered changes (softer grains, coarser grading, a looser and a denser "
                             "sample: one run on each seed) that a named effect is told apart from")
    add_quiet_argument(parser)
    add_executor_arguments(parser)
