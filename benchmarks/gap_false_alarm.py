"""The matched test's false-alarm rate and power, measured by resampling packings.

    python benchmarks/gap_false_alarm.py [--case CASE] --cache DIR --packings 1 2 ... 1000
        [--seeds 3 4 5 8] [--effects wall_friction cohesion] [--twin wall_friction=27.4 ...]
        [--twin-seeds 1000 1001 ...] [--subsets 40] [--noise 0.02] [--along-signature] [--critical student|cantelli]
        [--out docs/results/false-alarm-<case>.json]

Each packing (the case at that packing seed, no effect) is taken in turn as the observation
against `--subsets` random sets of n of the other packings (n from --seeds): the rate at
which each effect's test (tidem/gap/evidence.py) passes is its false-alarm rate with n seeds,
against the rate its critical value states. Each twin (the effect at that strength on each
packing seed of --twin-seeds, by default 1000, the validation's twin seed) is taken against
sets of the packings other than its own: the rate is the test's power with n seeds at that
strength on that packing, beside the chance the power table predicts for it (tidem/gap/power.py
pass_chance of the statistic the signature at that strength would give against the same
seeds, averaged over the sets). A twin whose packing is also among --packings gets the
statistic of the effect's change on its own packing (twin less that packing's gap-free run):
where it falls short of the signature's, the effect acts less on that packing than on the
case's seed; the rest of the twin's shortfall is its packing's scatter. From the other such
twins' packings each twin also gets the chance predicted with the effect's mean size and
spread over packings (chances_from_other_packings, tidem/gap/power.py pass_chance's
effect_spread). Over several twin packings the twin's own packing scatter is drawn too, as
it is for a user's sample. The signatures are
those of a diagnosis: the effect at PROBES of its range on the case's own seed. Noise of
`--noise` x each curve's peak is added to every observation and seed, a fresh draw for each
of three repeats. Runs come from the sweep cache `--cache` (a validation's OUT/runs), run there
if missing.

The test is the diagnosis's own: along each signature's part orthogonal to the nuisance
change (tidem/gap/diagnose.py NUISANCE_CHANGE, one run on the case's seed) against Student's
t. --along-signature measures the test along the whole signature instead, and --critical
cantelli against Cantelli's bound: both together are the previous test, for comparison.
"""
from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from tidem.case import case_data
from tidem.gap.diagnose import PROBES, nuisance_change
from tidem.gap.effects import effects_for
from tidem.gap.evidence import FALSE_ALARM, cantelli_critical, matched_critical, statistic
from tidem.gap.features import features_of
from tidem.gap.model import ModelRuns
from tidem.gap.power import pass_chance
from tidem.gap.scatter import mean_and_scale
from tidem.gap.twin import TWIN_SEED
from tidem.gap.which import feature_change, signature_of
from tidem.io.atomic import atomic_write_text
from tidem.lab.observed import with_noise
from tidem.io.stamp import measured
from tidem.sweep.spec import RunSpec

REPEATS = 3


def critical_of(law: str, tests: int, seeds: int) -> float:
    """The critical value: the diagnosis's Student's t for `seeds`, or Cantelli's bound."""
    return cantelli_critical(FALSE_ALARM, tests) if law == "cantelli" else matched_critical(FALSE_ALARM, tests, seeds)


def summary_row(rows: list[dict], seeds: int, name: str, critical: float) -> dict:
    """One effect's rates at one seed count: passes on the gap-free observations (and of any
    effect's test: the family's rate), on each twin with the chance predicted for it, the
    largest gap-free statistic; each twin's median statistic, the median the signature
    predicts (expected) and, for a twin whose packing is among the gap-free ones, the median
    statistic of the effect's change on that packing alone (the twin less its packing's
    gap-free run, no noise) with the chance that statistic predicts, and the chance predicted
    from the other twins' packings (chances_from_other_packings)."""
    null = [r for r in rows if r["seeds"] == seeds and r["kind"] == "null"]
    twins = [r for r in rows if r["seeds"] == seeds and r["kind"] == "twin"]
    count = sum(r["subsets"] for r in null)
    family = sum(int(np.any(np.array(list(r["statistics"].values())) > critical, axis=0).sum()) for r in null)
    return {"seeds": seeds, "effect": name, "critical": critical,
            "false_alarm": sum(int(np.sum(np.array(r["statistics"][name]) > critical)) for r in null) / count,
            "family_false_alarm": family / count,
            "power": {r["observation"]: float(np.mean(np.array(r["statistics"][name]) > critical)) for r in twins},
            "predicted": {r["observation"]: float(np.mean([pass_chance(e, critical, seeds) for e in r["expected"][name]]))
                          for r in twins},
            "largest_null": max(max(r["statistics"][name]) for r in null),
            "twin_median": {r["observation"]: float(np.median(r["statistics"][name])) for r in twins},
            "expected_median": {r["observation"]: float(np.median(r["expected"][name])) for r in twins},
            "own_packing_median": {r["observation"]: float(np.median(r["own_packing"][name]))
                                   for r in twins if "own_packing" in r},
            "predicted_own_packing": {r["observation"]: float(np.mean([pass_chance(e, critical, seeds)
                                                                       for e in r["own_packing"][name]]))
                                      for r in twins if "own_packing" in r},
            "predicted_across_packings": chances_from_other_packings(twins, name, critical, seeds)}


def chances_from_other_packings(twins: list[dict], name: str, critical: float, seeds: int) -> dict:
    """Per twin of effect `name`, the chance its test passes predicted from the other twins'
    packings (two or more with their own packing's change, the twin's own left out): the
    signature's statistic scaled by their mean own-packing statistic over their mean expected
    one, with the spread of their own-packing statistics as the effect's spread (pass_chance).
    Only the twins' own effect: another effect's statistic on them is near 0, and a ratio of
    near-zero means says nothing."""
    twins = [r for r in twins if r["observation"].split("=")[0] == name]
    own = {r["observation"]: (np.median(r["own_packing"][name]), np.median(r["expected"][name]))
           for r in twins if "own_packing" in r}
    chances = {}
    for r in twins:
        others = [v for k, v in own.items() if k != r["observation"]]
        if len(others) < 2:
            continue
        ratio = np.mean([o for o, _ in others]) / np.mean([e for _, e in others])
        spread = float(np.std([o for o, _ in others], ddof=1))
        chances[r["observation"]] = float(np.mean([pass_chance(ratio * e, critical, seeds, spread)
                                                   for e in r["expected"][name]]))
    return chances


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case")
    parser.add_argument("--cache", type=Path, required=True)
    parser.add_argument("--packings", type=int, nargs="+", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[3, 4, 5])
    parser.add_argument("--effects", nargs="+", default=["wall_friction", "cohesion"])
    parser.add_argument("--twin", nargs="*", default=[], help="EFFECT=STRENGTH, on each of --twin-seeds")
    parser.add_argument("--twin-seeds", type=int, nargs="+", default=[TWIN_SEED],
                        help="the twins' packing seeds (default the validation's, 1000)")
    parser.add_argument("--subsets", type=int, default=40)
    parser.add_argument("--noise", type=float, default=0.02)
    parser.add_argument("--along-signature", action="store_true",
                        help="the test along the whole signature (no nuisance change left out)")
    parser.add_argument("--critical", choices=["student", "cantelli"], default="student",
                        help="the critical value's law (default the diagnosis's, Student's t)")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    data = case_data(args.case)
    sigmas = sorted(RunSpec(data).case().test.normal_stresses_kpa)
    calibration = sigmas[:-1]
    model = ModelRuns(data, sigmas, args.cache, jobs=2)
    length = model.case.box.length
    effects = effects_for(model.case, args.effects)
    seed0 = model.case.test.seed
    twins = [(t.split("=")[0], float(t.split("=")[1])) for t in args.twin]
    unknown = [name for name, _ in twins if name not in effects]
    if unknown:
        parser.error(f"--twin {unknown}: not among --effects {sorted(effects)}")
    if min(args.seeds) < 3 or max(args.seeds) >= len(args.packings):
        parser.error(f"--seeds {args.seeds}: 3 or more, below the {len(args.packings)} packings")

    spans = {n: e.span(model.case) for n, e in effects.items()}
    strengths = {n: [min(off + p * (high - off), high) for p in PROBES] for n, (off, high) in spans.items()}
    nuisance_runs = [] if args.along_signature else [(nuisance_change(model.case), seed0)]
    runs = model.curves([({}, s) for s in args.packings] + [(effects[n].overrides(x), seed0) for n in effects
                                                           for x in strengths[n]]
                        + [(effects[n].overrides(x), seed) for n, x in twins for seed in args.twin_seeds]
                        + nuisance_runs)
    packs = dict(zip(args.packings, runs))
    probes = iter(runs[len(args.packings):])
    base = model.features(model.curves([({}, seed0)])[0], calibration)
    signatures = {n: signature_of([spans[n][0], *strengths[n]],
                                  [base, *[model.features(next(probes), calibration) for _ in strengths[n]]])
                  for n in effects}
    twin_of = {f"{n}={x:g}@{seed}": (n, x, seed) for n, x in twins for seed in args.twin_seeds}
    observations = {**{str(s): packs[s] for s in args.packings}, **{label: next(probes) for label in twin_of}}
    against = [feature_change(model.features(next(probes), calibration), base) for _ in nuisance_runs]
    own_change = {label: feature_change(model.features(observations[label], calibration),
                                        model.features(packs[seed], calibration))
                  for label, (_, _, seed) in twin_of.items() if seed in packs}

    rng = np.random.default_rng(0)
    noisy = {(label, r): features_of({s: with_noise(c[s], args.noise, rng) for s in calibration}, length)
             for label, c in observations.items() for r in range(REPEATS)}
    scales, rows = {}, []
    for n in args.seeds:
        for label in observations:
            is_null = label not in twin_of
            pool = [s for s in args.packings if str(s) != label and (is_null or s != twin_of[label][2])]
            subsets = list(itertools.combinations(pool, n))
            if len(subsets) > args.subsets:
                subsets = [subsets[i] for i in rng.choice(len(subsets), args.subsets, replace=False)]
            values, expected, own = ({name: [] for name in effects} for _ in range(3))
            for j, subset in enumerate(subsets):
                if subset not in scales:
                    scales[subset] = mean_and_scale([packs[s] for s in subset], calibration, args.noise, length)
                mean, scale = scales[subset]
                r = j % REPEATS
                gap = {f: noisy[label, r][f] - mean[f] for f in mean if f in noisy[label, r]}
                seeds = [noisy[str(s), r] for s in subset]
                truth = {} if is_null else dict(zip(gap, signatures[twin_of[label][0]].at(twin_of[label][1], list(gap))))
                for name, signature in signatures.items():
                    values[name].append(statistic(signature, gap, scale, seeds, against)["statistic"])
                    if truth:
                        expected[name].append(statistic(signature, truth, scale, seeds, against)["statistic"])
                    if label in own_change:
                        change = {f: own_change[label][f] for f in gap if f in own_change[label]}
                        own[name].append(statistic(signature, change, scale, seeds, against)["statistic"])
            rows.append({"seeds": n, "observation": label, "kind": "null" if is_null else "twin",
                         "subsets": len(subsets), "statistics": values, "expected": expected,
                         **({"own_packing": own} if label in own_change else {})})
    summary = [summary_row(rows, n, name, critical_of(args.critical, len(effects), n)) for n in args.seeds
               for name in effects]
    for row in summary:
        print(f"{row['seeds']} seeds, {row['effect']}: passes on {100 * row['false_alarm']:.1f} % of gap-free "
              f"observations (stated at most {100 * FALSE_ALARM / len(effects):.1f} %; any effect: "
              f"{100 * row['family_false_alarm']:.1f} %, stated {100 * FALSE_ALARM:.0f} %); on the twins "
              + ", ".join(f"{k} {100 * v:.0f} % (predicted {100 * row['predicted'][k]:.0f} %)"
                          for k, v in row["power"].items())
              + f"; largest gap-free statistic {row['largest_null']:.2f} against {row['critical']:.2f}"
              + "".join(f"; {k}: median {row['twin_median'][k]:.2f}, expected {e:.2f} from the signature, "
                        f"{row['own_packing_median'][k]:.2f} from its own packing's change (predicted "
                        f"{100 * row['predicted_own_packing'][k]:.0f} %)"
                        + (f", from the other packings' changes {100 * row['predicted_across_packings'][k]:.0f} %"
                           if k in row["predicted_across_packings"] else "")
                        for k, e in row["expected_median"].items() if k in row["own_packing_median"]))
    test = ("along the signature" if args.along_signature else "orthogonal to the nuisance change") \
        + (", Cantelli's bound" if args.critical == "cantelli" else ", Student's t")
    report = {"case": model.case.name, "packings": args.packings, "twin_seeds": args.twin_seeds,
              "effects": list(effects), "test": test,
              "nuisance_change": None if args.along_signature else nuisance_runs[0][0],
              "stated_rate_per_test": FALSE_ALARM / len(effects), "noise": args.noise, "summary": summary,
              "rows": rows, "measured": measured()}
    out = args.out or Path("docs/results") / f"false-alarm-{model.case.name}.json"
    atomic_write_text(out, json.dumps(report, indent=2))
    print(f"written {out}")
    return report


if __name__ == "__main__":
    main()
