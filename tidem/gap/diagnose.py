"""The diagnosis of measured curves against a model (docs/reference/gap-method.md).

1. Where: the model at SEEDS packing seeds gives each feature's mean and scatter; the
   observed features' gaps in scatter units, ranked (tidem/gap/where.py).
2. Which: every registered effect's signature from runs at two probe strengths (PROBES of
   its range) on the base seed; its strength fitted to the gap on the calibration
   normal stresses and the share of the gap it explains (tidem/gap/which.py); the
   CONFIRM best re-run at their fitted strengths, and their explained share recomputed
   from those runs (the model with the effect = the seed mean plus the change the effect
   made on the base seed); each confirmation run joins its effect's signature, the
   strength is fitted again and, if it moved by more than 5 % of the range, run again
   (REFINE times); the run with the smaller calibration gap counts.
3. How far: the gap index on the held-out normal stress(es) before and after adding the
   confirmed effect.
4. By part: each effect's share of the gap in each part of the curve and normal stress at
   its strength (tidem/gap/parts.py), and the verdict's sentence read from it for the
   leading effect ("<effect> explains the peak gap (0.8); the pre-peak gap stays unexplained");
   and where each effect acts (`acts_on`): the part its own signature moves most.
5. Pairs: when no single effect explains MIN_EXPLAINED, the two candidates (candidates_of:
   below the overall threshold, only effects that passed their own tests) with the largest
   predicted shares are fitted jointly and confirmed by one run with both on; the verdict names the
   pair ("a + b") when it explains MIN_EXPLAINED.
6. Power: per effect, the smallest strength this case and seed count tells from the packing
   scatter, from its signature (tidem/gap/power.py); with effect_seeds K > 1, each effect's
   top run is also made on the next K - 1 seeds, and its size and spread over those packings
   enter the chance its test passes; the ranking then also gives the strength fitted with the
   signature scaled to that mean size (`strength_across_packings`).
Before all of it, optionally, nuisance parameters (tidem/gap/nuisance.py) are fitted on the
calibration normal stresses and every model run uses them; where the observed index states a
specimen's void ratio (or dry density) and height, every model run of that normal stress
builds its sample to them (tidem/lab/specimen.py), and `specimens` sets the stated state beside
the one the model's samples reached.

Verdict: "no significant gap" when the calibration gap index is below the significance
threshold (SIGNIFICANT_GAP or the largest null gap of the model's own seeds, whichever is
larger, each seed taken as the observation against the others, tidem/gap/scatter.py), the
gap index over the shape features alone is below its own threshold, made alike
(tidem/gap/shape.py: a model without a peak against specimens that soften is a gap), and
no effect passes its own matched test (tidem/gap/evidence.py: the gap along its signature's
part that a change of the soil's friction does not make, NUISANCE_CHANGE, one more run on the
base seed, over the seeds' own spread there, against Student's t at a stated false-alarm rate);
else the confirmed effect explaining the largest share, if that share is at least
MIN_EXPLAINED (below the overall threshold only effects that passed their test are
confirmed); else "unexplained" (or a pair, step 5). A named effect that the observation does not
tell from another registered effect or an unregistered change of the sample (each side a
run on every seed, its change averaged over them: the change re-draws the packing,
tidem/gap/probes.py; each of those runs is also taken as an observation of that change, to
see how far the effect beats the probe when the probe is the truth), or whose gap passed its
own test while the overall gap index stays inside the packing scatter, or whose gap passed
the overall threshold but not its own test, reads "consistent with <effect>, not separable
from <alternatives>" (the packing scatter among them): a confident name needs both tests;
`separation` gives each alternative's loss difference and flags a fit at its range's edge.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.case import RANGES, CaseError
from tidem.gap.effects import effects_for
from tidem.gap.evidence import (SEPARATION, consistent_verdict, matched_tests, needed_difference, null_exceedances,
                                separation, statistic, when_true_differences)
from tidem.gap.features import features_of
from tidem.gap.model import ModelRuns
from tidem.gap.nuisance import EVALUATIONS, fit_nuisance, nuisance_bounds
from tidem.gap.parts import acting_parts, by_part, verdict_sentence
from tidem.gap.power import across_packings, power_table
from tidem.gap.probes import probe_signature, probe_truth_fits, probes_for
from tidem.gap.scatter import (mean_and_scale, noisy_seed_features, seed_null_gaps, seed_null_residuals,
                               seed_statistics)
from tidem.gap.shape import shape_gap, shape_null_gaps, shape_sentences
from tidem.gap.where import SIGNIFICANT_GAP, gap_index, gap_table, where_summary, z_scores
from tidem.gap.which import feature_change, fit_pair, fit_strength, signature_of
from tidem.io.atomic import atomic_write_text
from tidem.lab.observed import check_same_box, read_observed
from tidem.lab.repeats import repeat_noise, repeat_scatter
from tidem.lab.specimen import reachable_specimens, specimen_overrides, state_rows
from tidem.sweep.spec import RunSpec

SEEDS = 5
PROBES = (0.3, 1.0)       # probe strengths, as fractions of the effect's range above its off strength
CONFIRM = 2
REFINE = 1
MIN_EXPLAINED = 0.5
NUISANCE_CHANGE = ("soil.friction_deg", 1.1)   # the matched test's nuisance change: this key x this factor
NO_GAP, UNEXPLAINED = "no significant gap", "unexplained"


def _shifted(mean: dict, change: dict) -> dict:
    return {k: mean[k] + change.get(k, np.nan) for k in mean}


def candidates_of(ranking: list[dict], any_gap: bool) -> list[dict]:
    """The ranking's rows that may be confirmed, named or paired: a positive predicted share
    and, when the overall gap index is below its threshold, a passed matched test."""
    return [r for r in ranking if r["predicted_explained_fraction"] > 0 and (any_gap or r["test_passed"])]


def nuisance_change(case) -> dict:
    """The override of the matched test's nuisance change (NUISANCE_CHANGE, tidem/gap/evidence.py):
    the soil's friction raised by a tenth, within its range."""
    key, factor = NUISANCE_CHANGE
    section, name = key.split(".")
    return {key: min(factor * getattr(getattr(case, section), name), RANGES[section][name][1])}


def unresolved_alternatives(separated: dict | None, any_gap: bool, gap: float, threshold: float,
                            test: dict | None = None) -> list[str]:
    """What the leading effect is not told apart from: the alternatives its separation could
    not exclude and the packing scatter, when the overall gap index is below its threshold
    (the effect's own test alone gives no confident name) or when the effect's own matched
    test (`test`, tidem/gap/evidence.py) does not pass (the seeds' packings move the curves
    along its signature as far: a gap it explains gives no confident name either)."""
    scatter = [] if any_gap else [f"the packing scatter (overall gap index {gap:.2f} below {threshold:.2f})"]
    if test is not None and not test["passed"]:
        scatter.append(f"the packing scatter (its own test {test['statistic']:.2f} below {test['critical']:.2f})")
    return (separated["not_separable_from"] if separated else []) + scatter


def _confirm(model: ModelRuns, effects: dict, strengths: dict, signatures: dict, seed: int, gap: dict,
             cal: dict, base_cal: dict, calibration: list) -> dict:
    """Run each effect at its strength on the base seed; each run joins the effect's signature
    and, while the refitted strength moves by more than 5 % of the range, it is run again
    (REFINE times at most). Per effect: the strength, curves and calibration gap index of
    its best run (gap = observed - seed mean, per feature), and how many runs it took."""
    results, current = {}, dict(strengths)
    for _ in range(1 + REFINE):
        if not current:
            break
        names = list(current)
        following = {}
        for name, c in zip(names, model.curves([(effects[n].overrides(current[n]), seed) for n in names])):
            change = feature_change(model.features(c, calibration), base_cal)
            d = gap_index(z_scores(gap, change, cal["scale"]))
            runs = results[name]["runs"] + 1 if name in results else 1
            if name not in results or d < results[name]["gap"]:
                results[name] = {"strength": current[name], "curves": c, "gap": d}
            results[name]["runs"] = runs
            signatures[name] = signatures[name].with_point(current[name], change)
            refit = fit_strength(signatures[name], gap, cal["scale"])["strength"]
            if abs(refit - current[name]) > 0.05 * (signatures[name].strengths[-1] - signatures[name].strengths[0]):
                following[name] = refit
        current = following
    return results


def _pair(model: ModelRuns, effects: dict, signatures: dict, candidates: list, gap: dict, cal: dict, base_cal: dict,
          before: float, calibration: list, seed: int) -> dict | None:
    """The first two candidates (candidates_of, largest predicted share first) fitted
    jointly (tidem/gap/which.py: fit_pair) and confirmed by one run with both switched on;
    None with fewer than two candidates or when both set the same case key."""
    names = [r["effect"] for r in candidates][:2]
    if len(names) < 2:
        return None
    first, second = (effects[n] for n in names)
    fit = fit_pair(signatures[names[0]], signatures[names[1]], gap, cal["scale"])
    overrides = [first.overrides(fit["strengths"][0]), second.overrides(fit["strengths"][1])]
    if set(overrides[0]) & set(overrides[1]):
        return None
    curves = model.curves([({**overrides[0], **overrides[1]}, seed)])[0]
    after = gap_index(z_scores(gap, feature_change(model.features(curves, calibration), base_cal), cal["scale"]))
    return {"effects": names, "strengths": fit["strengths"], "units": [first.unit, second.unit],
            "predicted_explained_fraction": fit["explained_fraction"], "gap_after_calibration": after,
            "explained_fraction": 1.0 - after ** 2 / before ** 2 if before else 0.0, "curves": curves}


def _name_alternatives(signatures: dict, probe_signatures: dict, truths: dict, seeds: list[dict], scale: dict) -> dict:
    """Per effect, what a confident name must tell it from (tidem/gap/power.py): every other
    registered effect at SEPARATION and every probe beyond what its own runs give."""
    return {name: {**{other: (signatures[other], SEPARATION) for other in signatures if other != name},
                   **{label: (sig, needed_difference(when_true_differences(truths[name][label], seeds, scale)))
                      for label, sig in probe_signatures.items()}}
            for name in signatures}


def diagnose(case_data: dict, observed_path: str | Path, out: str | Path, holdout_kpa=None,
             effect_names: list[str] | None = None, seeds: int = SEEDS, noise: float | None = None,
             jobs: int | None = None, scheduler: str | None = None, cache: str | Path | None = None,
             confirm: int = CONFIRM, progress=None, nuisance: list[str] | None = None,
             nuisance_evaluations: int = EVALUATIONS, probes: bool = True, effect_seeds: int = 1) -> dict:
    """Diagnose the observed curves (observed index, tidem/sweep/calibrate.py) against the
    case; writes OUT/diagnosis.json, OUT/where.csv, OUT/ranking.csv and the report
    (tidem/gap/report.py); returns the diagnosis. Runs are cached in `cache` (default
    OUT/runs). noise: the measurement noise the user states, a fraction of each curve's
    peak shear stress; None: the observed repeats' noise on their mean curves where the index
    has repeats (tidem/lab/repeats.py), else 0. holdout_kpa: default the largest observed normal stress. nuisance:
    ordinary parameters fitted first on the calibration normal stresses ("default" or
    section.key=lo:hi ...; tidem/gap/nuisance.py), the diagnosis then run on the fitted model.
    probes: simulate the unregistered changes (tidem/gap/probes.py) that the leading effect
    must be told apart from (each side on every seed; those that set a nuisance key or
    a stated specimen's key, or that the case's box cannot hold, are left out: `probes_left_out`).
    effect_seeds: the packings (the base seed and the next ones, at most `seeds`) each effect's
    top-strength run is made on, for its size across packings in the power table."""
    out = Path(out)
    observed = read_observed(observed_path)
    repeats_noise = repeat_noise(observed.repeats)
    noise = (repeats_noise or 0.0) if noise is None else noise
    fields = any(frame.attrs.get("profile") is not None for frame in observed.curves.values())
    cache = Path(cache or out / "runs")
    specimens = reachable_specimens(case_data, specimen_overrides(RunSpec(case_data).case(), observed))
    plain = ModelRuns(case_data, sorted(observed.curves), cache, jobs, scheduler, progress=progress, fields=fields,
                      specimens=specimens)
    check_same_box(plain.case, observed)
    sigmas = sorted(observed.curves)
    if len(sigmas) < 2:
        raise CaseError("the diagnosis needs observed curves at two or more normal stresses (one is held out)")
    holdout = sorted(float(s) for s in (holdout_kpa or [sigmas[-1]]))
    unknown = [s for s in holdout if s not in observed.curves]
    if unknown:
        raise CaseError(f"--holdout-sigma {unknown}: no observed curve there (observed: {sigmas})")
    calibration = [s for s in sigmas if s not in holdout]
    if not calibration:
        raise CaseError("every observed normal stress is held out: nothing to diagnose on")
    if not 3 <= seeds <= 20:
        raise CaseError(f"--seeds {seeds}: the scatter and its null gaps need 3 to 20 packing seeds")
    if not 1 <= effect_seeds <= seeds:
        raise CaseError(f"--effect-seeds {effect_seeds}: 1 to the {seeds} packing seeds of the scatter")
    if not 0.0 <= noise < 1.0:
        raise CaseError(f"--noise {noise}: a fraction of the peak in [0, 1)")
    effects = effects_for(plain.case, effect_names)
    bounds = nuisance_bounds(plain.case, nuisance)
    clash = [e.key for e in effects.values() if e.key in bounds]
    if clash:
        raise CaseError(f"--nuisance {clash}: an effect's own key cannot also be a nuisance parameter")
    fitted = (fit_nuisance(case_data, observed, bounds, calibration, cache, jobs, scheduler, progress,
                           nuisance_evaluations) if bounds else None)
    model = plain if fitted is None else ModelRuns(case_data, sigmas, cache, jobs, scheduler, progress=progress,
                                                   fields=fields, base_overrides=fitted["values"], specimens=specimens)
    spans = {n: e.span(model.case) for n, e in effects.items()}
    roomless = [n for n, (off, high) in spans.items() if not high > off]
    if roomless:
        raise CaseError(f"effects {roomless}: the case is already at the top of their range {spans}")
    seed0 = model.case.test.seed
    seed_list = [seed0 + k for k in range(seeds)]
    probe_strengths = {n: [min(off + p * (high - off), high) for p in PROBES] for n, (off, high) in spans.items()}
    taken = set(bounds) | {key for state in specimens.values() for key in state}
    changes, left_out = probes_for(case_data, model.base_overrides, taken) if probes else ({}, {})

    # 1. scatter, signatures and the unregistered changes: one batch of runs
    signature_runs = [(effects[n].overrides(x), seed0) for n in effects for x in probe_strengths[n]]
    signature_runs.append((nuisance_change(model.case), seed0))
    top_runs = [(effects[n].overrides(probe_strengths[n][-1]), s) for n in effects for s in seed_list[1:effect_seeds]]
    change_runs = [(o, s) for probe in changes.values() for o in probe.settings() for s in seed_list]
    curves = model.curves([({}, s) for s in seed_list] + signature_runs + top_runs + change_runs)
    per_seed, probe_curves = curves[:seeds], curves[seeds:seeds + len(signature_runs)]
    top_curves = iter(curves[seeds + len(signature_runs):seeds + len(signature_runs) + len(top_runs)])
    change_curves = iter(curves[seeds + len(signature_runs) + len(top_runs):])
    states = state_rows(observed, {s: [run[s].attrs["sample"] for run in per_seed] for s in sigmas})
    sets = {"calibration": calibration, "holdout": holdout}
    length = model.case.box.length
    obs = {part: features_of({s: observed.curves[s] for s in ss}, length) for part, ss in sets.items()}
    table = gap_table(features_of(observed.curves, length), *mean_and_scale(per_seed, sigmas, noise, length))
    stats = {}
    for part, ss in sets.items():  # scatter pooled over all normal stresses
        mean, scale = mean_and_scale(per_seed, ss, noise, length)
        stats[part] = {"mean": mean, "scale": scale}

    cal = stats["calibration"]
    before_cal = gap_index(z_scores(obs["calibration"], cal["mean"], cal["scale"]))
    noisy = noisy_seed_features(per_seed, calibration, noise, length)
    nulls = seed_null_residuals(per_seed, calibration, noise, length, noisy)
    null_gaps = seed_null_gaps(nulls)
    threshold = max(SIGNIFICANT_GAP, *null_gaps)
    shape_cal, shape_nulls = shape_gap(z_scores(obs["calibration"], cal["mean"], cal["scale"])), shape_null_gaps(nulls)
    shape_threshold = max(SIGNIFICANT_GAP, *shape_nulls)
    any_gap = before_cal >= threshold or shape_cal >= shape_threshold

    # 2. which effect: fitted on the calibration stresses from the signatures
    base_cal = model.features(per_seed[0], calibration)
    gap_cal = feature_change(obs["calibration"], cal["mean"])
    ranking, signatures, k = [], {}, 0
    for name in effects:
        probe_features = [model.features(probe_curves[k + j], calibration) for j in range(len(PROBES))]
        k += len(PROBES)
        signatures[name] = signature_of([spans[name][0], *probe_strengths[name]], [base_cal, *probe_features])
        fit = fit_strength(signatures[name], gap_cal, cal["scale"])
        ranking.append({"effect": name, "strength": fit["strength"], "unit": effects[name].unit,
                        "off_strength": spans[name][0], "range": list(spans[name]),
                        "predicted_explained_fraction": fit["explained_fraction"],
                        "explained_fraction": fit["explained_fraction"], "confirmed": False})
    ranking.sort(key=lambda r: -r["predicted_explained_fraction"])
    against = [feature_change(model.features(probe_curves[-1], calibration), base_cal)]
    tests = matched_tests(signatures, gap_cal, cal["scale"], noisy, nulls, against=against)
    if effect_seeds > 1:
        for name in effects:  # the effect's change on each packing, along its own test
            own = [signatures[name].changes[-1]] + [
                feature_change(model.features(next(top_curves), calibration), model.features(per_seed[k], calibration))
                for k in range(1, effect_seeds)]
            tests[name]["across_packings"] = across_packings(
                [statistic(signatures[name], change, cal["scale"], noisy, against)["statistic"] for change in own])
        for r in ranking:  # the strength fitted with the effect at its mean size over those packings
            scaled = signatures[r["effect"]].scaled(tests[r["effect"]]["across_packings"]["ratio"])
            r["strength_across_packings"] = fit_strength(scaled, gap_cal, cal["scale"])["strength"]
    significant = any_gap or any(t["passed"] for t in tests.values())
    for r in ranking:
        r["test_passed"] = tests[r["effect"]]["passed"]

    # 2b. confirmation and 3. how far, by simulation at the fitted strengths: below the overall
    # threshold only effects that passed their own test are candidates
    candidates = candidates_of(ranking, any_gap)
    chosen = candidates[:confirm] if significant else []
    runs = _confirm(model, effects, {r["effect"]: r["strength"] for r in chosen}, signatures, seed0, gap_cal,
                    cal, base_cal, calibration)
    hold = stats["holdout"]
    base_hold = model.features(per_seed[0], holdout)
    before_hold = z_scores(obs["holdout"], hold["mean"], hold["scale"])
    for r in chosen:
        run = runs[r["effect"]]
        after_hold = _shifted(hold["mean"], feature_change(model.features(run["curves"], holdout), base_hold))
        r.update(confirmed=True, strength=run["strength"], gap_after_calibration=run["gap"],
                 explained_fraction=1.0 - run["gap"] ** 2 / before_cal ** 2 if before_cal else 0.0,
                 confirmation_runs=run["runs"], holdout_z_after=z_scores(obs["holdout"], after_hold, hold["scale"]))
    ranking.sort(key=lambda r: (-r["confirmed"], -r["explained_fraction"]))
    best = ranking[0] if ranking and ranking[0]["confirmed"] else None
    if not significant:
        verdict = NO_GAP
    elif best is not None and best["explained_fraction"] >= MIN_EXPLAINED:
        verdict = best["effect"]  # hedged below unless its own test passed
    else:
        verdict = UNEXPLAINED
    # a pair only when no single effect explains half, from the candidates only: below the
    # overall threshold, effects that passed their tests
    pair = (_pair(model, effects, signatures, candidates, gap_cal, cal, base_cal, before_cal, calibration, seed0)
            if verdict == UNEXPLAINED and confirm > 0 else None)  # confirm 0: a ranking, no confirming runs
    if pair is not None:
        pair["holdout_z_after"] = z_scores(obs["holdout"], _shifted(hold["mean"], feature_change(
            model.features(pair["curves"], holdout), base_hold)), hold["scale"])
        if pair["explained_fraction"] >= MIN_EXPLAINED:
            verdict = " + ".join(pair["effects"])
    parts = by_part(gap_cal, cal["scale"], obs["calibration"], signatures, {r["effect"]: r["strength"] for r in ranking})
    lead = None if not significant or not ranking else ranking[0]["effect"]
    sentence = verdict_sentence(lead, parts, MIN_EXPLAINED) if significant else "no significant gap"
    fits = {name: {**fit_strength(signatures[name], gap_cal, cal["scale"]), "range": list(spans[name])}
            for name in effects}
    seed_features = [model.features(c, calibration) for c in per_seed]
    probe_signatures, truths = {}, {name: {} for name in effects}
    for label, probe in changes.items():  # a probe re-draws the packing: its change averaged over the seeds
        side_curves = [[next(change_curves) for _ in seed_list] for _ in probe.settings()]
        sides = [[model.features(c, calibration) for c in side] for side in side_curves]
        probe_signatures[label] = probe_signature(seed_features, *sides)
        fits[label] = {**fit_strength(probe_signatures[label], gap_cal, cal["scale"]), "range": [-1.0, 1.0]}
        # each side's run on each seed observed, as the probe's own truth, against every effect
        observed_sides = [noisy_seed_features(side, calibration, noise, length, seed=1 + j)
                          for j, side in enumerate(side_curves)]
        for name in effects:
            truths[name][label] = probe_truth_fits(signatures[name], seed_features, sides, observed_sides,
                                                   cal["scale"])
    kinds = {name: "registered" if name in effects else "unregistered" for name in fits}
    separated = separation(lead, fits, kinds, noisy, cal["scale"], truths[lead]) if lead is not None else None
    unresolved = unresolved_alternatives(separated, any_gap, before_cal, threshold,
                                         tests[lead] if lead is not None else None)
    if verdict in effects and unresolved:
        verdict = consistent_verdict(verdict, unresolved)
    if lead is not None and unresolved:
        sentence = f"{consistent_verdict(lead, unresolved)}; {sentence}"
    if separated is not None and separated["at_edge"]:
        sentence += f"; {lead}'s fit sits at the top of its range, so its strength is a lower bound"
    gap_before = gap_index(before_hold)
    after_z = (pair["holdout_z_after"] if pair is not None and verdict == " + ".join(pair["effects"])
               else ranking[0]["holdout_z_after"] if ranking and "holdout_z_after" in ranking[0]
               and verdict not in (NO_GAP, UNEXPLAINED) else before_hold)
    gap_after = gap_index(after_z)
    diagnosis = {
        "verdict": verdict, "verdict_text": sentence, "by_part": parts,
        "acts_on": acting_parts(signatures, cal["scale"], obs["calibration"]), "nuisance": fitted, "specimens": states,
        "pair": None if pair is None else {k: v for k, v in pair.items() if k not in ("curves", "holdout_z_after")},
        "power": power_table(signatures, cal["scale"], threshold, tests,
                             _name_alternatives(signatures, probe_signatures, truths, noisy, cal["scale"]), noisy),
        "tests": tests, "test_nuisance_change": nuisance_change(model.case), "null_exceedances": null_exceedances(tests),
        "separation": separated,
        "probes": {label: probe._asdict() for label, probe in changes.items()}, "probes_left_out": left_out,
        "ranking": [{k: v for k, v in r.items() if k != "holdout_z_after"} for r in ranking],
        "gap_before": gap_before, "gap_after": gap_after,
        "shrinkage": 1.0 - gap_after / gap_before if gap_before > 0 else 0.0,
        "gap_calibration": before_cal, "significant_gap": SIGNIFICANT_GAP, "seed_null_gaps": null_gaps,
        "significance_threshold": threshold, "shape_gap_calibration": shape_cal, "shape_seed_null_gaps": shape_nulls,
        "shape_significance_threshold": shape_threshold,
        "shape": shape_sentences(features_of(observed.curves, length),
                                 seed_statistics([features_of(c, length) for c in per_seed])[0]), "min_explained": MIN_EXPLAINED,
        "calibration_sigmas_kpa": calibration, "holdout_sigmas_kpa": holdout, "seeds": seed_list,
        "noise": noise, "repeats_noise": repeats_noise,
        "observed_repeats": {f"{s:g}": r for s, r in repeat_scatter(observed.repeats).items()}, "observed_fields": fields, "holdout_features": [{"feature": f, "z_before": before_hold[f], "z_after": after_z.get(f)}
                                             for f in before_hold],
        "where": {**where_summary(table), "top": table.head(10).to_dict("records")},
        "simulations": model.simulations + (fitted["runs"] if fitted else 0), "runs_cache": str(model.cache),
        "definition": "gaps in units of the model's seed scatter (and stated noise); gap index = root mean "
                      "Huber loss of z over the features; gap_before/gap_after on the held-out normal "
                      "stresses, after = seed mean plus the effect's change on the base seed at its fitted strength",
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "where.csv", table.to_csv(index=False))
    atomic_write_text(out / "ranking.csv", pd.DataFrame(diagnosis["ranking"]).to_csv(index=False))
    atomic_write_text(out / "diagnosis.json", json.dumps(diagnosis, indent=2, default=float))
    from tidem.gap.report import write_diagnosis_report
    write_diagnosis_report(out, diagnosis, table, observed.curves, per_seed,
                           {name: run["curves"] for name, run in runs.items()})
    return diagnosis
