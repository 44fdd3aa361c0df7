"""The evidence for naming an effect: a matched test of each effect against the packing
scatter, and how well the observation tells the leading effect from its alternatives.

Matched test. The overall gap index averages over some 40 features, so an effect that moves
a few of them is diluted by the many it does not touch. Each effect is therefore tested
along its own signature: with g the calibration gap in scatter units and d(s) the
effect's signature (tidem/gap/which.py), the statistic is the drop of the Huber loss when
the effect is fitted,

    T = L(g) - min_s L(g - d(s)),      L = sum over the features of rho(z)

(a likelihood ratio: for Gaussian z and a signature linear in s it is chi-square with one
degree of freedom, and half the time 0 since s is kept at or above the off strength). The
effect passes when T exceeds its critical value, the larger of

- the chi-square value at the false-alarm rate FALSE_ALARM / (number of effects tested):
  P(T > c) = P(chi2_1 > c) / 2 under no gap, Bonferroni over the effects, so that the
  family of tests gives a false alarm in at most FALSE_ALARM of gap-free observations; and
- the largest T of the same effect on the seeds' null residuals (each packing seed taken as
  the observation against the others, tidem/gap/scatter.py), which guards against the heavy
  tails of a few seeds' scatter: a null residual exceeds the largest of n others with
  probability 1 / (n + 1).

How many of the seeds' null statistics exceed the chi-square value alone is reported: the
false-alarm rate the packing scatter actually gives that value.

Separation. An unregistered change of the sample (tidem/gap/probes.py: softer grains, a
coarser grading, a looser sample) may leave nearly the signature of a registered effect.
For the leading effect e every alternative a (the other registered effects and the
probes, each fitted alone to the same gap) gives the loss difference L_a - L_e at their
best strengths, in the units of T: below SEPARATION (the chi-square value of one degree of
freedom at 5 %) the observation does not tell e from a, and the verdict reads "consistent
with e, not separable from a". A fit within EDGE of its range's top is flagged: the truth
may lie beyond the range, and the strength is then a lower bound.
"""
from __future__ import annotations

from scipy import stats

from tidem.gap.which import Signature, fit_strength

FALSE_ALARM = 0.05
SEPARATION = float(stats.chi2.isf(0.05, 1))   # 3.84
EDGE = 0.02                                    # of the range, from its top


def chi2_critical(false_alarm: float, tests: int) -> float:
    """c with P(chi2_1 > c) / 2 = false_alarm / tests (the one-sided matched test's value)."""
    return float(stats.chi2.isf(2.0 * false_alarm / max(tests, 1), 1))


def statistic(signature: Signature, gap: dict, scale: dict) -> float:
    """T of the module docstring for one gap (observed - model per feature) and scale."""
    fit = fit_strength(signature, gap, scale)
    return fit["loss_before"] - fit["loss_after"]


def matched_tests(signatures: dict[str, Signature], gap: dict, scale: dict, nulls: list[tuple[dict, dict]],
                  false_alarm: float = FALSE_ALARM) -> dict[str, dict]:
    """Per effect: its statistic T on the observed gap, T on each seed's null residual
    ((gap, scale) pairs), the chi-square value, the critical value, the p-value of T from the
    chi-square law, and whether it passed; the seeds the nulls rest on."""
    chi2 = chi2_critical(false_alarm, len(signatures))
    tests = {}
    for name, signature in signatures.items():
        observed = statistic(signature, gap, scale)
        null = [statistic(signature, g, s) for g, s in nulls]
        critical = max([chi2, *null])
        tests[name] = {"statistic": observed, "null_statistics": null, "chi2_critical": chi2, "critical": critical,
                       "p_value": float(0.5 * stats.chi2.sf(observed, 1)) if observed > 0 else 1.0,
                       "passed": observed > critical, "seeds": len(nulls), "false_alarm": false_alarm}
    return tests


def null_exceedances(tests: dict[str, dict]) -> dict:
    """How many of the seeds' null statistics (over all effects) exceed the chi-square value
    alone, of how many, against the rate that value states."""
    null = [(t["null_statistics"], t["chi2_critical"]) for t in tests.values()]
    over = sum(value > chi2 for values, chi2 in null for value in values)
    count = sum(len(values) for values, _ in null)
    stated = next(iter(tests.values()))["false_alarm"] / len(tests) if tests else 0.0
    return {"exceeding": over, "of": count, "stated_rate_per_test": stated}


def separation(lead: str, fits: dict[str, dict], kinds: dict[str, str]) -> dict:
    """How well the observation tells `lead` from every other fitted alternative. fits: per
    name, fit_strength's result and its "range" [off, high]; kinds: "registered" or
    "unregistered" per name. Returns the alternatives (largest loss difference last), the
    names not separable from the lead, and whether the lead's fit sits at its range's edge."""
    own = fits[lead]
    rows = []
    for name, fit in fits.items():
        if name == lead:
            continue
        difference = fit["loss_after"] - own["loss_after"]
        rows.append({"alternative": name, "kind": kinds[name], "strength": fit["strength"],
                     "explained_fraction": fit["explained_fraction"], "loss_difference": difference,
                     "separable": difference >= SEPARATION})
    rows.sort(key=lambda r: r["loss_difference"])
    off, high = own["range"]
    return {"effect": lead, "alternatives": rows, "not_separable_from": [r["alternative"] for r in rows
                                                                           if not r["separable"]],
            "at_edge": own["strength"] >= high - EDGE * (high - off), "separation": SEPARATION}


def consistent_verdict(effect: str, not_separable: list[str]) -> str:
    """The verdict when the evidence does not single the effect out."""
    return f"consistent with {effect}, not separable from {', '.join(not_separable)}"
