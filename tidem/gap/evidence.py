"""The evidence for naming an effect: a matched test of each effect against the packing
scatter, and how well the observation tells the leading effect from its alternatives.

Matched test. The overall gap index averages over some 40 features, so an effect that moves
a few of them is diluted by the many it does not touch. Each effect is therefore tested
along its own signature. With z = g / scale the calibration gap in scatter units, u the
unit vector of the effect's signature at the top of its range in the same units
(tidem/gap/which.py: a fixed direction, not fitted to the observation) with its part along
the nuisance change removed (below), and psi the Huber clip of the gap index
(tidem/gap/where.py: no feature counts beyond Z_CAP), the gap along the signature is

    p = psi(z) . u,

and the statistic is p over its spread under no gap, t = p / max(1, S). S is measured, not
assumed: the seeds' own features (noise added as in an observation) give p_k = psi(z_k) . u
of each seed's deviation from the seeds' mean, and S = sqrt(sum p_k^2 / (n - 1)) sqrt(1 +
1/n), so t is the prediction statistic of one more draw against n. The features of one
packing are correlated (a strong packing raises every peak and window at once), so along a
signature that raises them all S is about 2, where independent features would give 1: the
585-sphere soil case's nine packings measure 1.8-2.0; the loss-drop statistic with a
chi-square value, which takes the features as independent, fired on 12-18 % of the gap-free
observations at 3-5 seeds where it stated 2.5 %. The floor 1 keeps three seeds that happen
to agree along u (S 0.1 has been measured) from making a packing's p look large: no
direction is taken as known better than the per-feature scale. The clip bounds p by Z_CAP
sqrt(m) for an effect that moves m features, so it can pass only where Z_CAP sqrt(m) exceeds
the critical value times max(1, S): with five effects, from m = 1 at 5 seeds (critical
3.75) and from m = 4 at 3 seeds (6.96).

The nuisance change n (tidem/gap/diagnose.py: the base seed's run with the soil's friction
raised by a tenth, against the base seed's own) is what a strong packing looks like: the
packing scatter has heavy tails (two of those nine packings are 3-4 standard deviations
strong in peak strength), and they lie along n (the strongest packing's deviation makes
cos 0.74 with it), while the friction is in any case a parameter a user is unsure of. Along
u's part orthogonal to n the tails drop out: resampled on those nine packings with the five
soil effects (docs/validation/gap-diagnosis.md), wall friction's largest gap-free statistic fell from
9.6 to 5.0 at 3 seeds and from 8.5 to 4.3 at 5, while its twin's median statistic stayed at
6.8-7.0 (6.3-7.0 along u). So the critical value is Student's t with n - 1 degrees of freedom at a =
FALSE_ALARM / (number of effects tested) (Bonferroni), the law of t for a Gaussian scatter:
measured the same way, the family of tests then fired on 0.3-3.6 % of the gap-free
observations at 3-8 seeds, against the stated FALSE_ALARM; along u itself it fired on 5-17 %.
An effect whose signature lies along n (kept 0) has no test: it is not told from a change
of the soil's friction. Each seed taken as the observation against the others gives a null
statistic; how many of them exceed the critical value for the n - 1 seeds each rests on is
reported: the rate the packing scatter actually gives.

Separation. An unregistered change of the sample (tidem/gap/probes.py: softer grains, a
coarser grading, a looser or denser sample) may leave nearly the signature of a registered effect.
For the leading effect e every alternative a (the other registered effects and the
probes, each fitted alone to the same gap) gives the Huber loss difference L_a - L_e at
their best strengths (tidem/gap/which.py). With independent unit-scatter features that
difference is about |d_e - d_a|^2, the two fitted changes' distance squared, and the
chi-square rule asks for a distance of 1.96 scatter units; but one packing moves its
features together, so along the direction w = (d_e - d_a) / |d_e - d_a| the seeds spread by
S_w (measured as S above, at least 1), and the difference counts as (L_a - L_e) / S_w^2.
Below SEPARATION (the chi-square value of one degree of freedom at 5 %) the observation does
not tell e from a, and the verdict reads "consistent with e, not separable from a".

A probe's runs on every seed also show how far e beats a when a is the truth: each run taken
as the observation against the other seeds, with a's signature made without that seed and
the observation's noise (tidem/gap/probes.py probe_truth_fits), gives a scaled difference
d_k; e is told from a only beyond truth_critical, the mean of the d_k plus Cantelli's k for
one test at FALSE_ALARM (4.36) times their standard deviation, and at least their largest.
A probe re-draws the packing, and one packing's change can lie along e's signature: on the
585-sphere quick case, 4 seeds, the denser sample's twin gave 9.1 against the density probe
while that probe's own eight runs gave up to 38.8 (critical 80.4). Made from one seed fewer,
the probe's signature in d_k is noisier than in the observation's fit, so the rule errs
towards "not separable". A fit
within EDGE of its range's top is flagged: the truth may lie beyond the range, and the
strength is then a lower bound.
"""
from __future__ import annotations

import numpy as np
from scipy import stats

from tidem.gap.where import Z_CAP
from tidem.gap.which import Signature

FALSE_ALARM = 0.05
SEPARATION = float(stats.chi2.isf(0.05, 1))   # 3.84
EDGE = 0.02                                    # of the range, from its top


def cantelli_critical(false_alarm: float, tests: int) -> float:
    """k with 1 / (1 + k^2) = false_alarm / tests (the one-sided bound for any law)."""
    return float(np.sqrt(max(tests, 1) / false_alarm - 1.0))


def matched_critical(false_alarm: float, tests: int, seeds: int) -> float:
    """The matched test's critical value (module docstring): Student's t with seeds - 1
    degrees of freedom, one-sided at false_alarm / tests."""
    if seeds < 2:
        raise ValueError(f"the matched test needs 2 or more seeds, not {seeds}")
    return float(stats.t.isf(false_alarm / max(tests, 1), seeds - 1))


def along(z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """p = psi(z) . u of the module docstring: z (..., features) in scatter units, u a unit
    direction over the same features."""
    return np.clip(z, -Z_CAP, Z_CAP) @ u


def spread_along(u: np.ndarray, keys: list[str], seeds: list[dict], scale: dict) -> float:
    """S of the module docstring: the spread of the seeds' features (their deviations from
    the seeds' mean, in scatter units) along the unit direction u over `keys`, widened by
    sqrt(1 + 1/n) for the mean's own uncertainty."""
    n = len(seeds)
    deviations = np.array([[s[k] for k in keys] for s in seeds])
    deviations = (deviations - deviations.mean(axis=0)) / np.array([scale[k] for k in keys])
    seed_along = along(deviations, u)
    return float(np.sqrt(np.sum(seed_along ** 2) / (n - 1) * (1 + 1 / n)))


def signature_direction(change: dict, keys: list[str], scale: dict, against: list[dict] = ()) -> tuple:
    """The unit direction of `change` over `keys` in scatter units with its parts along the
    nuisance changes `against` (each a feature change, tidem/gap/diagnose.py) removed, and
    the fraction of the signature's length that remains (0: it lies along them)."""
    u = np.array([change[k] / scale[k] for k in keys])
    length = float(np.linalg.norm(u))
    nuisance = np.array([[c[k] / scale[k] for k in keys] for c in against]).reshape(len(against), len(keys))
    nuisance = nuisance[np.linalg.norm(nuisance, axis=1) > 0]
    if len(nuisance):
        q = np.linalg.qr(nuisance.T)[0]
        u = u - q @ (q.T @ u)
    norm = float(np.linalg.norm(u))
    if length == 0.0 or norm <= 1e-9 * length:
        return np.zeros(len(keys)), 0.0
    return u / norm, norm / length


def statistic(signature: Signature, gap: dict, scale: dict, seeds: list[dict], against: list[dict] = ()) -> dict:
    """t of the module docstring for one gap (observed - model mean, per feature), its scale
    and the seeds' features the mean was taken over (noise added as in an observation),
    along the signature's part orthogonal to the nuisance changes `against`: the statistic,
    the gap along that direction p, its spread S, the features used, the direction (per
    feature) and the fraction of the signature's length it keeps."""
    top = signature.changes[-1]
    keys = [k for k in gap if np.isfinite(gap[k]) and np.isfinite(top.get(k, np.nan))
            and all(np.isfinite(s.get(k, np.nan)) for s in seeds)
            and all(np.isfinite(c.get(k, np.nan)) for c in against)]
    u, kept = signature_direction(top, keys, scale, against)
    if kept == 0.0:
        return {"statistic": 0.0, "along": 0.0, "spread": 0.0, "features_used": len(keys), "direction": {},
                "kept": 0.0}
    observed = float(along(np.array([gap[k] / scale[k] for k in keys]), u))
    spread = spread_along(u, keys, seeds, scale)
    return {"statistic": observed / max(1.0, spread), "along": observed, "spread": spread,
            "features_used": len(keys), "direction": dict(zip(keys, u.tolist())), "kept": kept}


def matched_tests(signatures: dict[str, Signature], gap: dict, scale: dict, seeds: list[dict],
                  nulls: list[tuple[dict, dict]], false_alarm: float = FALSE_ALARM,
                  against: list[dict] = ()) -> dict[str, dict]:
    """Per effect: its statistic on the observed gap (with the seeds' features `seeds`; along
    the signature's part orthogonal to the nuisance changes `against`), the statistic of each
    seed's null residual (`nulls`: (gap, scale) of seed k against the others,
    tidem/gap/scatter.py), the critical value, and whether it passed; the seeds it rests on;
    and the null statistics' own critical value, for the one seed fewer each rests on."""
    critical = matched_critical(false_alarm, len(signatures), len(seeds))
    null_critical = matched_critical(false_alarm, len(signatures), len(seeds) - 1)
    tests = {}
    for name, signature in signatures.items():
        observed = statistic(signature, gap, scale, seeds, against)
        null = [statistic(signature, g, s, seeds[:k] + seeds[k + 1:], against)["statistic"]
                for k, (g, s) in enumerate(nulls)]
        tests[name] = {**observed, "null_statistics": null, "null_critical": null_critical, "critical": critical,
                       "passed": observed["statistic"] > critical, "seeds": len(seeds), "false_alarm": false_alarm}
    return tests


def null_exceedances(tests: dict[str, dict]) -> dict:
    """How many of the seeds' null statistics (over all effects) exceed their critical value
    (for the n - 1 seeds each rests on), of how many, against the rate it states per test."""
    null = [(t["null_statistics"], t["null_critical"]) for t in tests.values()]
    over = sum(value > critical for values, critical in null for value in values)
    count = sum(len(values) for values, _ in null)
    stated = next(iter(tests.values()))["false_alarm"] / len(tests) if tests else 0.0
    return {"exceeding": over, "of": count, "stated_rate_per_test": stated}


def difference_spread(lead_change: dict, other_change: dict, seeds: list[dict], scale: dict) -> float:
    """The seeds' spread S along the direction that tells two fitted changes apart (their
    difference in scatter units; spread_along), at least 1; 1 when they do not differ."""
    keys = [k for k in lead_change if np.isfinite(lead_change[k]) and np.isfinite(other_change.get(k, np.nan))
            and np.isfinite(scale.get(k, np.nan)) and all(np.isfinite(s.get(k, np.nan)) for s in seeds)]
    w = np.array([(lead_change[k] - other_change[k]) / scale[k] for k in keys])
    norm = float(np.linalg.norm(w))
    return 1.0 if norm == 0.0 or len(seeds) < 2 else max(1.0, spread_along(w / norm, keys, seeds, scale))


def scaled_difference(lead_fit: dict, other_fit: dict, seeds: list[dict] | None, scale: dict | None) -> tuple:
    """(loss difference L_a - L_e, S_w, the difference over S_w^2) of two fits to one gap."""
    difference = other_fit["loss_after"] - lead_fit["loss_after"]
    spread = (difference_spread(lead_fit["change"], other_fit["change"], seeds, scale)
              if seeds is not None and scale is not None else 1.0)
    return difference, spread, difference / spread ** 2


def truth_critical(differences: list[float], false_alarm: float = FALSE_ALARM) -> float:
    """The scaled loss difference the lead must beat for an alternative whose own runs gave
    `differences` when it was the truth: their mean plus Cantelli's k (one test) times their
    standard deviation (ddof 1), at least their largest; -inf without two of them."""
    if len(differences) < 2:
        return -np.inf
    d = np.asarray(differences, float)
    return float(max(d.max(), d.mean() + cantelli_critical(false_alarm, 1) * d.std(ddof=1)))


def needed_difference(when_true: list[float]) -> float:
    """The scaled loss difference at or above which the lead is told from an alternative:
    SEPARATION, and beyond truth_critical of the differences on observations that are the
    alternative itself (empty: none simulated, a registered effect)."""
    return max(SEPARATION, truth_critical(when_true))


def when_true_differences(truths: list[tuple[dict, dict]], seeds: list[dict] | None, scale: dict | None) -> list:
    """The scaled loss differences of (lead's fit, alternative's fit) pairs on observations
    that are the alternative itself (tidem/gap/probes.py probe_truth_fits)."""
    return [scaled_difference(e, a, seeds, scale)[2] for e, a in truths]


def separation(lead: str, fits: dict[str, dict], kinds: dict[str, str], seeds: list[dict] | None = None,
               scale: dict | None = None, truths: dict[str, list[tuple[dict, dict]]] | None = None) -> dict:
    """How well the observation tells `lead` from every other fitted alternative. fits: per
    name, fit_strength's result (its `change` at the fitted strength) and its "range" [off,
    high]; kinds: "registered" or "unregistered" per name; with the seeds' features `seeds`
    and `scale`, each loss difference is divided by S^2, the seeds' spread squared along the
    direction that tells the two apart (difference_spread): a packing's features move
    together, so two fits differ by less, in units of that packing scatter, than the
    independent features' loss difference says. truths: per alternative, (lead's fit, its
    fit) on observations that are that alternative itself (tidem/gap/probes.py
    probe_truth_fits): the lead is separable from it only beyond truth_critical of their
    scaled differences. Returns the alternatives (largest scaled loss difference last), the
    names not separable from the lead, and whether the lead's fit sits at its range's edge."""
    own, truths = fits[lead], truths or {}
    rows = []
    for name, fit in fits.items():
        if name == lead:
            continue
        difference, spread, scaled = scaled_difference(own, fit, seeds, scale)
        row = {"alternative": name, "kind": kinds[name], "strength": fit["strength"],
               "explained_fraction": fit["explained_fraction"], "loss_difference": difference,
               "spread": spread, "scaled_loss_difference": scaled}
        when_true = when_true_differences(truths.get(name, []), seeds, scale)
        if name in truths:
            row.update(when_true=when_true, when_true_critical=truth_critical(when_true))
        rows.append({**row, "separable": scaled >= needed_difference(when_true)})
    rows.sort(key=lambda r: r["scaled_loss_difference"])
    off, high = own["range"]
    return {"effect": lead, "alternatives": rows, "not_separable_from": [r["alternative"] for r in rows
                                                                           if not r["separable"]],
            "at_edge": own["strength"] >= high - EDGE * (high - off), "separation": SEPARATION}


def consistent_verdict(effect: str, not_separable: list[str]) -> str:
    """The verdict when the evidence does not single the effect out."""
    return f"consistent with {effect}, not separable from {', '.join(not_separable)}"
