"""Withheld-effect validation of the diagnosis: twins of the case for every registered
effect (at a hidden strength drawn in HIDDEN_FRACTIONS of its range), a null twin (no
effect) and twins whose difference is not in the registry (tidem/gap/probes.py: softer
grains, a finer grading, a denser sample; the first two not the diagnosis's own probes), each from
another packing seed with measurement noise, diagnosed blind. Scores: the confusion matrix (true effect x verdict;
the null twin is right with "no significant gap", an unregistered one with any verdict but
a registered effect's name: "unexplained" or, if its gap is inside the scatter, "no
significant gap"), for each registered twin whether its effect explains the largest share
of the gap in the part of the curve it acts on (`ranked_first_in_part`: the part its own
signature moves most, tidem/gap/parts.py; false when that part has no gap above the
scatter) and, as the rate at which that happens by chance, how often an effect comes out
first in its part on the twins that do not carry it (the null twin, the unregistered ones and
the other effects' twins: `first_in_part_when_absent` per effect, `chance_first_in_part` over
all), the strength errors (a fraction of the effect's range) and the held-out shrinkage. All
runs share one cache, so the model's seed and signature runs are
done once for all twins. With engine "yade" the twins are made by YADE (tidem/gap/twin.py),
one after another, so that the diagnosis is validated on curves the model did not make.
With `confirm` 0 the diagnoses rank the effects by their predicted shares and confirm
none (no confirming runs): no verdict names an effect, and `ranked_first` (the top of a
significant gap's ranking) is what to read; the registered twins ranked first are
`ranked_first_fraction`. The power check (`power_check`) makes one more twin per effect that the power table says is
detectable within its range, just above that strength (power_twins), and says whether the
diagnosis names it."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from tidem.gap.diagnose import CONFIRM, NO_GAP, NUISANCE_CHANGE, SEEDS, UNEXPLAINED, diagnose
from tidem.gap.effects import effects_for
from tidem.gap.nuisance import EVALUATIONS
from tidem.gap.probes import unregistered_twins
from tidem.gap.twin import ENGINES, NOISE, TWIN_SEED, make_yade_twin, tidem_twin, twin_spec
from tidem.io.atomic import atomic_write_text
from tidem.io.stamp import measured
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

HIDDEN_FRACTIONS = (0.4, 0.9)
NULL = "none"
POWER_MARGIN = 1.2  # a power-check twin's strength above the off strength, x the detectable one's


def twin_name(label: str) -> str:
    """A twin's name in folders and `--twins`: its label's first word ("softer_grains" of
    "softer_grains (not registered)")."""
    return label.split()[0]


def power_twins(effects: dict, case, power: dict) -> list[tuple[str, dict, dict]]:
    """(effect, truth, overrides) of a twin just above each effect's detectable strength
    (POWER_MARGIN x its distance from the off strength, at most the range's top), for the
    effects detectable within their range (tidem/gap/power.py)."""
    twins = []
    for name, effect in effects.items():
        detectable = (power.get(name) or {}).get("detectable_strength")
        if detectable is None:
            continue
        off, high = effect.span(case)
        strength = min(high, off + POWER_MARGIN * (detectable - off))
        twins.append((name, {"effect": name, "strength": strength, "range": [off, high],
                             "detectable_strength": detectable}, effect.overrides(strength)))
    return twins


def scored(label: str, truth: dict, diagnosis: dict, registered: list[str], unregistered: bool) -> dict:
    """One twin's row: its expected verdict (the null twin: no significant gap; an
    unregistered one: unexplained, though any verdict naming no registered effect is right,
    "consistent with <effect>, not separable from ..." included; else the effect), the
    verdict, the effect it is consistent with when not separable, whether it is right, the
    strength error as a fraction of the effect's range, the gaps and the gap by part of the curve."""
    verdict = diagnosis["verdict"]
    expected = NO_GAP if label == NULL else UNEXPLAINED if unregistered else label
    named = set(verdict.split(" + ")) & set(registered)  # a pair names two
    fitted = next((r for r in diagnosis["ranking"] if r["effect"] == truth["effect"]), None)
    error = (abs(fitted["strength"] - truth["strength"]) / (truth["range"][1] - truth["range"][0])
             if fitted is not None and "strength" in truth else None)
    significant = verdict != NO_GAP
    consistent = verdict.removeprefix("consistent with ").split(",")[0] if verdict.startswith("consistent with ") \
        else None
    firsts = [e for e in registered if first_in_part(e, diagnosis["acts_on"][e]["part"], diagnosis)]
    part = None if unregistered or label == NULL else diagnosis["acts_on"][label]["part"]
    return {"twin": label, "expected": expected, "verdict": verdict, "consistent_with": consistent,
            "correct": not named if unregistered else verdict == expected,
            "ranked_first": diagnosis["ranking"][0]["effect"] if significant and diagnosis["ranking"] else None,
            "acts_on": part, "ranked_first_in_part": None if part is None else label in firsts,
            "effects_first_in_their_part": firsts,
            "true_strength": truth.get("strength"), "fitted_strength": fitted["strength"] if fitted is not None else None,
            "strength_error_of_range": error, "gap_calibration": diagnosis["gap_calibration"],
            "gap_before": diagnosis["gap_before"], "gap_after": diagnosis["gap_after"],
            "shrinkage": diagnosis["shrinkage"], "by_part": whole_curve_parts(diagnosis)}


def first_in_part(effect: str, part: str, diagnosis: dict) -> bool:
    """True when `effect` explains the largest share of the gap in `part` over all normal
    stresses, among the registered effects (false when that part has no gap)."""
    shares = (whole_curve_parts(diagnosis).get(part) or {"explained": {}})["explained"]
    share = shares.get(effect)
    return share is not None and all(share >= v for v in shares.values() if v is not None)


def first_in_part_when_absent(rows: list[dict], effects: list[str]) -> dict:
    """How often each effect comes out first in its part on the twins that do not carry it
    ("per_effect": {effect: share of those twins}; "all": the share over every such pair of
    twin and effect; None without such twins)."""
    absent = {e: [e in r["effects_first_in_their_part"] for r in rows if r["twin"] != e] for e in effects}
    pooled = [hit for hits in absent.values() for hit in hits]
    return {"per_effect": {e: float(np.mean(hits)) if hits else None for e, hits in absent.items()},
            "all": float(np.mean(pooled)) if pooled else None}


def whole_curve_parts(diagnosis: dict) -> dict:
    """The diagnosis's by-part rows over all normal stresses (tidem/gap/parts.py):
    {part: {"gap_index": ..., "explained": {effect: share of the part's gap, None: no gap}}}."""
    return {r["part"]: {"gap_index": r["gap_index"], "explained": r["explained"]}
            for r in diagnosis["by_part"] if r["sigma_kpa"] is None}


def validate(case_data: dict, out: str | Path, effect_names: list[str] | None = None, seeds: int = SEEDS,
             noise: float = NOISE, twin_seed: int = TWIN_SEED, hidden_seed: int = 0, holdout_kpa=None,
             jobs: int | None = None, scheduler: str | None = None, progress=None, fields: bool = False,
             nuisance: list[str] | None = None, nuisance_evaluations: int = EVALUATIONS,
             engine: str = "tidem", power_check: bool = False, confirm: int = CONFIRM,
             probes: bool = True, state: bool = False, only: list[str] | None = None) -> dict:
    """Make the twins (with `fields`: with their end-of-shear profiles, tidem/gap/regions.py),
    diagnose each blind, score; writes OUT/validation.json,
    OUT/validation.csv, OUT/confusion.csv, OUT/confusion.png and each twin's diagnosis in
    OUT/<twin>/; with `power_check`, also a twin just above each effect's detectable strength
    (power_twins; "power_check" in the report, outside the confusion matrix); `probes`: the
    diagnoses simulate the unregistered changes they tell a named effect from
    (tidem/gap/diagnose.py); `state`: each twin states its specimens' void ratio and height,
    which the diagnosis builds the model's samples to (tidem/lab/specimen.py: no twin then shares
    the model's runs with another); `only`: the twins to make and diagnose, by the first word
    of their label (an effect's name, "none", "softer_grains", ...), each with the hidden
    strength, noise and folder it has in the whole validation, so that the whole one run later
    on the same OUT finds them (a YADE twin takes 10-50 min at 2,000 spheres); the report is
    rewritten after each twin ("complete" false until the last), so a validation cut short
    keeps the twins it diagnosed; returns the validation report."""
    started = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache = out / "runs"
    case = RunSpec(case_data).case()
    effects = effects_for(case, effect_names)
    rng = np.random.default_rng(hidden_seed)
    twins = {}
    for name, effect in effects.items():
        off, high = effect.span(case)
        strength = off + rng.uniform(*HIDDEN_FRACTIONS) * (high - off)
        twins[name] = ({"effect": name, "strength": strength, "range": [off, high]}, effect.overrides(strength))
    twins[NULL] = ({"effect": NULL}, {})
    unregistered = unregistered_twins(case)
    twins.update({label: ({"effect": label}, overrides) for label, overrides in unregistered.items()})
    number = {label: k for k, label in enumerate(twins)}  # a twin's folder and noise seed, whichever are made
    if only is not None:
        names = {twin_name(label): label for label in twins}
        unknown = [name for name in only if name not in names]
        if unknown or not only:
            raise ValueError(f"--twins {' '.join(unknown)}: each one of {', '.join(names)}")
        twins = {names[name]: twins[names[name]] for name in names if name in only}
    if engine not in ENGINES or (engine == "yade" and fields):
        raise ValueError(f"--engine {engine!r}: one of {', '.join(ENGINES)} (yade twins have no --fields)")
    specs = {label: twin_spec(case_data, overrides, twin_seed, fields=fields) for label, (_, overrides) in twins.items()}
    if engine == "tidem":
        run_sweep(list(specs.values()), cache, jobs, scheduler, progress=progress)  # every twin, in parallel

    def diagnosed(k: int, label: str, truth: dict, spec: RunSpec) -> dict:
        """Twin k's observed data (made by the engine, noise seed k) diagnosed blind."""
        folder = out / f"twin_{k}_{twin_name(label)}"
        if engine == "yade":
            index = make_yade_twin(spec, folder, truth, noise, noise_seed=k, state=state)
        else:  # found in the cache unless a power-check twin
            index = tidem_twin(spec, cache, folder, truth, noise, k, jobs, scheduler, state)
        return diagnose(case_data, index, folder, holdout_kpa, effect_names, seeds, noise, jobs, scheduler, cache,
                        confirm=confirm, progress=progress, nuisance=nuisance,
                        nuisance_evaluations=nuisance_evaluations, probes=probes)

    def write_report(rows: list[dict], checks: list[dict], power: dict | None, complete: bool) -> dict:
        """The report of the twins diagnosed so far, written atomically (`complete` false
        while twins are left: a validation cut short keeps what it had; the same command
        continues from the cache)."""
        table = pd.DataFrame(rows)
        labels_true = list(twins)
        labels_verdict = list(effects) + [NO_GAP, UNEXPLAINED]
        confusion = pd.crosstab(pd.Categorical(table["twin"], labels_true),
                                pd.Categorical(table["verdict"], labels_verdict),
                                dropna=False, rownames=["twin"], colnames=["verdict"])
        named = table[table["twin"].isin(list(effects))]
        ranked = float((named["ranked_first"] == named["twin"]).mean()) if len(named) else None
        in_part = float(named["ranked_first_in_part"].astype(bool).mean()) if len(named) else None
        named_or_in_part = int((named["correct"] | named["ranked_first_in_part"].astype(bool)).sum())
        absent = first_in_part_when_absent(rows, list(effects))
        report = {"case": case.name, "engine": engine, "complete": complete, "twins_diagnosed": len(rows),
                  "twins_planned": len(twins), "twins": rows, "accuracy": float(table["correct"].mean()),
                  "power": power,
                  "median_holdout_shrinkage": float(named["shrinkage"].median()) if len(named) else None,
                  "median_strength_error_of_range": float(named["strength_error_of_range"].median())
                  if len(named) else None,
                  "confusion": {"rows": labels_true, "columns": labels_verdict,
                                "counts": confusion.to_numpy().tolist()},
                  "ranked_first_fraction": ranked, "ranked_first_in_part_fraction": in_part,
                  "named_or_first_in_part": named_or_in_part, "registered_twins": len(named),
                  "first_in_part_when_absent": absent["per_effect"], "chance_first_in_part": absent["all"],
                  "confirm": confirm, "power_check": checks, "noise": noise, "seeds": seeds, "twin_seed": twin_seed,
                  "observed_fields": fields, "stated_state": state, "probes": probes,
                  "only": None if only is None else [twin_name(label) for label in twins],
                  "matched_test_orthogonal_to": dict([NUISANCE_CHANGE]), "wall_seconds": time.perf_counter() - started,
                  "measured": measured()}
        atomic_write_text(out / "validation.csv", table.to_csv(index=False))
        atomic_write_text(out / "confusion.csv", confusion.to_csv())
        atomic_write_text(out / "validation.json", json.dumps(report, indent=2, default=float))
        if complete:
            _confusion_figure(confusion, out / "confusion.png")
        return report

    rows, power = [], None
    for label, (truth, _) in twins.items():
        d = diagnosed(number[label], label, truth, specs[label])
        power = power or d["power"]  # the same signatures and threshold for every twin
        rows.append(scored(label, truth, d, list(effects), label in unregistered))
        write_report(rows, [], power, complete=False)
    checks = []
    for k, (name, truth, overrides) in enumerate(power_twins(effects, case, power) if power_check else []):
        d = diagnosed(len(number) + k, f"{name}_power", truth, twin_spec(case_data, overrides, twin_seed, fields=fields))
        checks.append(scored(name, truth, d, list(effects), False))
        write_report(rows, checks, power, complete=False)
    report = write_report(rows, checks, power, complete=True)
    return report


def _confusion_figure(confusion: pd.DataFrame, path: Path) -> None:
    import matplotlib.pyplot as plt

    from tidem.report.plots import save_figure
    fig, ax = plt.subplots(figsize=(1.0 + 0.8 * confusion.shape[1], 1.0 + 0.5 * confusion.shape[0]))
    ax.imshow(confusion.to_numpy(), cmap="Greens", vmin=0, vmax=max(1, confusion.to_numpy().max()))
    ax.set_xticks(range(confusion.shape[1]), confusion.columns, rotation=40, ha="right")
    ax.set_yticks(range(confusion.shape[0]), confusion.index)
    for (i, j), v in np.ndenumerate(confusion.to_numpy()):
        ax.text(j, i, str(v), ha="center", va="center")
    ax.set_xlabel("verdict")
    ax.set_ylabel("twin (true effect)")
    save_figure(fig, path)
    plt.close(fig)
