"""The power table's chance checked on twins: one effect at one strength on several packings.

    python benchmarks/gap_power_twins.py [--case CASE] --effect wall_friction --strength 35
        --twin-seeds 1000 1001 ... [--null-seeds 1001 1002 ...] [--engine tidem|yade]
        [--effects NAME ...] [--seeds 5] [--noise 0.02] [--confirm N] [--effect-seeds K] --work DIR
        [--cache DIR] [--jobs 2] [--out FILE]

Each twin (tidem/gap/twin.py make_twin: the effect at --strength on a packing seed of
--twin-seeds, made by --engine) and each null twin (no effect, on a seed of --null-seeds) is
diagnosed without probes, with --confirm confirming runs (default the diagnosis's; the
effects' own tests do not depend on them), against one cache of the model's runs (--cache,
default DIR/runs: a validation's or benchmarks/gap_false_alarm.py's cache serves), so that
every diagnosis rests on the same seeds, signatures and power table. A twin's packing is
drawn anew for each seed, as a user's sample is: the share of twins whose effect's own test
passes is the test's power at that strength, set beside the chance the power table states
at the top of the effect's range (`test_chance_at_top`, tidem/gap/power.py; stated only for
a strength at the top; with --effect-seeds K, from the effect's size on K packings), and the
null twins' passes of any effect's test are false alarms.
Twins found in DIR are kept, and every run is in the cache, so a run that stops resumes.
Written to --out (default docs/results/twin-power-<engine>-<case>.json).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from tidem.case import case_data
from tidem.gap.diagnose import CONFIRM, diagnose
from tidem.gap.effects import effects_for
from tidem.gap.twin import NOISE, make_twin
from tidem.io.atomic import atomic_write_text
from tidem.io.stamp import measured
from tidem.sweep.spec import RunSpec


def twin_row(diagnosis: dict, effect: str, seed: int, kind: str) -> dict:
    """What one twin's diagnosis says: its verdict and gap, and each effect's own test."""
    lead = diagnosis["ranking"][0] if diagnosis["ranking"] else {}
    return {"seed": seed, "kind": kind, "verdict": diagnosis["verdict"], "gap_calibration": diagnosis["gap_calibration"],
            "threshold": diagnosis["significance_threshold"], "ranked_first": lead.get("effect"),
            "fitted_strength": lead.get("strength") if lead.get("effect") == effect else None,
            "fitted_strength_across_packings": lead.get("strength_across_packings") if lead.get("effect") == effect
            else None,
            "gap_before": diagnosis["gap_before"], "gap_after": diagnosis["gap_after"],
            "statistics": {name: t["statistic"] for name, t in diagnosis["tests"].items()},
            "passed": {name: bool(t["passed"]) for name, t in diagnosis["tests"].items()},
            "critical": diagnosis["tests"][effect]["critical"], "spread": diagnosis["tests"][effect]["spread"]}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case")
    parser.add_argument("--effect", required=True)
    parser.add_argument("--strength", type=float, required=True)
    parser.add_argument("--twin-seeds", type=int, nargs="+", required=True)
    parser.add_argument("--null-seeds", type=int, nargs="*", default=[])
    parser.add_argument("--engine", choices=["tidem", "yade"], default="tidem")
    parser.add_argument("--effects", nargs="+", help="the registered effects of the diagnosis (default all)")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--noise", type=float, default=NOISE)
    parser.add_argument("--confirm", type=int, default=CONFIRM, help="confirming runs per diagnosis")
    parser.add_argument("--effect-seeds", type=int, default=1,
                        help="each effect's top run on this many of the seeds, for its size across packings")
    parser.add_argument("--work", type=Path, required=True)
    parser.add_argument("--cache", type=Path, help="the model's run cache (default WORK/runs)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    data = case_data(args.case)
    case = RunSpec(data).case()
    effect = effects_for(case, [args.effect])[args.effect]
    off, high = effect.span(case)
    if not off <= args.strength <= high:
        parser.error(f"--strength {args.strength}: {args.effect} takes {off:g} to {high:g} {effect.unit}")
    plan = [(s, "twin", effect.overrides(args.strength)) for s in args.twin_seeds]
    plan += [(s, "null", {}) for s in args.null_seeds]
    cache = args.cache or args.work / "runs"
    rows, power = [], None
    for seed, kind, overrides in plan:
        folder = args.work / f"{kind}_{seed}"
        if not (folder / "truth.json").exists():
            truth = {"effect": args.effect, "strength": args.strength} if kind == "twin" else {"effect": None}
            make_twin(data, overrides, folder, truth, seed=seed, noise=args.noise, cache=cache,
                      jobs=args.jobs, engine=args.engine)
        diagnosis = diagnose(data, folder / "observed.toml", args.work / f"diagnosis_{kind}_{seed}", None, args.effects,
                             args.seeds, args.noise, args.jobs, None, cache, confirm=args.confirm, probes=False,
                             effect_seeds=args.effect_seeds)
        rows.append(twin_row(diagnosis, args.effect, seed, kind))
        power = diagnosis["power"][args.effect]
        print(f"{kind} on packing {seed}: {args.effect}'s test {rows[-1]['statistics'][args.effect]:.2f} against "
              f"{rows[-1]['critical']:.2f}; verdict {diagnosis['verdict']}")
    twins = [r for r in rows if r["kind"] == "twin"]
    nulls = [r for r in rows if r["kind"] == "null"]
    report = {"case": case.name, "engine": args.engine, "effect": args.effect, "strength": args.strength,
              "range": [off, high], "effects": list(rows[0]["statistics"]), "seeds": args.seeds, "noise": args.noise,
              "confirm": args.confirm, "effect_seeds": args.effect_seeds,
              "twins": rows, "power": power,
              "passed": sum(r["passed"][args.effect] for r in twins), "of": len(twins),
              "predicted_chance": power["test_chance_at_top"] if args.strength == high else None,
              "null_false_alarms": sum(any(r["passed"].values()) for r in nulls), "null_twins": len(nulls),
              "measured": measured()}
    out = args.out or Path("docs/results") / f"twin-power-{args.engine}-{case.name}.json"
    atomic_write_text(out, json.dumps(report, indent=2, default=float))
    print(f"{args.effect} at {args.strength:g}: its test passed on {report['passed']} of {report['of']} twins made "
          f"by {args.engine} (the power table's chance: {report['predicted_chance']}); null twins with a test "
          f"passed: {report['null_false_alarms']} of {len(nulls)}; written {out}")
    return report


if __name__ == "__main__":
    main()
