"""The power to see an effect: for each registered effect, the smallest strength whose
simulated signature, taken as the gap, stands above the significance threshold of this
case, its normal stresses and its seed count (tidem/gap/diagnose.py: 2 or the seeds'
largest null gap). With d(s) the effect's change of the calibration features at strength
s (the signature, piecewise linear between its simulated strengths) and `scale` the seeds'
scatter, the gap an observation with only that effect would show is D(s) = gap index of
d(s) / scale; the detectable strength is the smallest s on a fine grid of the effect's
range with D(s) >= threshold (None: not within the range, the effect is too weak for this
sample size and seed count to be told from the packing scatter).

An effect is also named by its own matched test (tidem/gap/evidence.py) when the overall index
misses it: its test-detectable strength is the smallest s whose signature, taken as the gap,
gives the test's statistic psi(d(s) / scale) . u / max(1, S) at or above the critical value,
with u the direction the test measured along (the signature's part orthogonal to the
nuisance change) and S the seeds' spread that the diagnosis measured along it.

At that strength the test passes on about half the observations: an observation's own
packing moves its gap along u as far as a seed's does. With a Gaussian scatter of spread
sigma along u (sqrt(1 + 1/n) included, as in S), an observation carrying the effect has p
~ N(mu, sigma^2), the seeds' (n - 1) S^2 / sigma^2 is chi-square with n - 1 degrees of
freedom, and t = p / S follows the noncentral Student's t with n - 1 degrees of freedom and
noncentrality mu / sigma, for which the table's expected statistic stands in. So the chance
that the test passes, given the expected statistic, is that law's tail beyond the critical
value (pass_chance), and the effect is seen by its own test with the chance POWER from
the smallest strength whose expected statistic reaches the noncentrality that gives it. The
floor max(1, S) and the clip at Z_CAP only lower t, so the chance is an upper bound there.

The signature is measured on one packing, and an effect acts more on some packings than on
others: on the mid-size soil case wall friction's change on six other packings was 0.71
of the signature's (docs/validation/gap-diagnosis.md). Measured on K packings (the effect's top
run on K - 1 of the seeds as well, `gap diagnose --effect-seeds K`), the test's expected
statistic is the signature's times the ratio of their mean statistic to the signature's (so at
the top of the range it is their mean; the gap index's detectable strength and the nameable
strength stay the signature's packing's, an upper bound where the ratio is below 1), and their
spread over that mean (the variation v) enters the law: an observation's gap along u has
sigma_tot = sigma sqrt(1 + (v mu / sigma)^2), which S does not see, so t / r with r =
sigma_tot / sigma follows the noncentral t with noncentrality mu / sigma_tot (pass_chance's
effect_spread). Then the chance no longer grows to 1 with the strength: where the effect
varies by v, it stays below the chance that a noncentral t of noncentrality 1 / v is
positive.

A confident name needs more (tidem/gap/diagnose.py): the overall index at the threshold,
the matched test passed and the observation told from every alternative (tidem/gap/evidence.py
separation: the other registered effects and the probes, each probe weighed by its own runs
taken as observations). The nameable strength is the smallest s, tried at every NAME_STEP-th
strength of the grid, where the signature d(s), taken as the gap, meets all three; the
alternatives not told from it at the range's top are listed (None: no confident name within
the range, whatever the effect's strength there).

It is read from the signatures and probes the diagnosis simulated anyway: no extra runs. A twin at
that strength (`gap twin --strength`) checks it; the scatter falls with the sphere count
as the features average over more contacts, so the same effect needs a smaller strength
in a larger sample.
"""
from __future__ import annotations

import numpy as np
from scipy import optimize, stats

from tidem.gap.evidence import along, scaled_difference
from tidem.gap.where import gap_index
from tidem.gap.which import Signature, fit_strength

GRID_POINTS = 401
NAME_STEP = 10   # every tenth strength of the grid is tried for a confident name
POWER = 0.8      # the chance of passing at which an effect counts as seen by its own test


def pass_chance(expected: float, critical: float, seeds: int, effect_spread: float = 0.0) -> float:
    """The chance that an effect's own test passes on an observation whose statistic would
    be `expected` without the packing scatter (module docstring): the noncentral Student's t
    with seeds - 1 degrees of freedom and noncentrality `expected`, beyond `critical`.

    effect_spread: how far the effect's own change along the test's direction varies from
    packing to packing, in the statistic's units (the effect acts more on some packings than
    on others; 0: as on the signature's packing). With r = sqrt(1 + effect_spread^2) the
    gap along it has r times the seeds' spread, which S does not see: t / r follows the
    noncentral t with noncentrality expected / r."""
    return float(_chances(expected, critical, seeds, effect_spread))


def _chances(expected, critical: float, seeds: int, effect_spread=0.0) -> np.ndarray:
    """pass_chance of each expected statistic and spread (numbers or arrays)."""
    ratio = np.hypot(1.0, effect_spread)
    return stats.nct.sf(critical / ratio, seeds - 1, np.asarray(expected, dtype=float) / ratio)


def across_packings(statistics: list[float]) -> dict:
    """The effect's size on several packings (its own test's statistic of its change on each,
    the signature's packing first): the ratio of their mean to the signature's, and their
    spread over that mean (0 with one packing), for detectable_strength."""
    values = np.asarray(statistics, dtype=float)
    mean = float(values.mean())
    spread = float(values.std(ddof=1)) if len(values) > 1 else 0.0
    return {"packings": len(values), "statistics": values.tolist(),
            "ratio": mean / values[0] if values[0] else 1.0, "variation": spread / abs(mean) if mean else 0.0}


def statistic_for_chance(chance: float, critical: float, seeds: int) -> float:
    """The expected statistic at which the test passes with `chance` (0 < chance < 1)."""
    return float(optimize.brentq(lambda d: pass_chance(d, critical, seeds) - chance,
                                 -50.0, critical + 50.0, xtol=1e-9))


def _first_above(grid: np.ndarray, values: np.ndarray, level: float) -> float | None:
    above = np.flatnonzero(values >= level)
    return float(grid[above[0]]) if len(above) else None


def _blocking(signature: Signature, change: dict, scale: dict, alternatives: dict[str, tuple[Signature, float]],
              seeds: list[dict] | None) -> list[dict]:
    """The alternatives (name: (signature, scaled loss difference needed)) not told from
    the effect when `change` (per feature) is the gap."""
    own = fit_strength(signature, change, scale)
    rows = []
    for name, (other, needed) in alternatives.items():
        scaled = scaled_difference(own, fit_strength(other, change, scale), seeds, scale)[2]
        if scaled < needed:
            rows.append({"alternative": name, "scaled_loss_difference": scaled, "needed": needed})
    return rows


def _nameable(grid: np.ndarray, z: np.ndarray, keys: list[str], passes: np.ndarray, signature: Signature,
              scale: dict, alternatives: dict, seeds: list[dict] | None) -> dict:
    """The nameable strength of the module docstring, its fraction of the range, and what
    blocks a name at the range's top."""
    s = np.array([scale[k] for k in keys])
    off, high = grid[0], grid[-1]
    named = None
    for i in list(range(0, len(grid) - 1, NAME_STEP)) + [len(grid) - 1]:
        if passes[i] and not _blocking(signature, dict(zip(keys, z[i] * s)), scale, alternatives, seeds):
            named = float(grid[i])
            break
    return {"nameable_strength": named, "nameable_fraction_of_range": None if named is None else
            (named - off) / (high - off),
            "not_separable_at_top": _blocking(signature, dict(zip(keys, z[-1] * s)), scale, alternatives, seeds)}


def test_direction(test: dict, keys: list[str], top: np.ndarray) -> np.ndarray:
    """The unit direction the matched test measured along over `keys` (its "direction" per
    feature: the signature's part orthogonal to the nuisance change); the signature's own top
    `top` (scatter units) for a test that states none; zero where it kept none."""
    if "direction" not in test:
        return top / np.linalg.norm(top)
    v = np.array([test["direction"].get(k, 0.0) for k in keys])
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 0 else v


def detectable_strength(signature: Signature, scale: dict, threshold: float, test: dict | None = None,
                        alternatives: dict[str, tuple[Signature, float]] | None = None,
                        seeds: list[dict] | None = None) -> dict:
    """The detectable strength (module docstring), its fraction of the range above the off
    strength and the gap index the effect makes at the top of its range; with the effect's
    matched test (its "spread", "critical" and "seeds"), also the test-detectable strength, the
    chance its test passes at the range's top and the strength from which it passes with the
    chance POWER (with the test's "across_packings", the effect's size on several packings:
    the signature's statistic times their ratio, their variation as the effect's spread at
    each strength; the gap index and the name stay the signature's own); with the
    alternatives (name: (signature, scaled loss difference needed), the seeds' noisy
    features for the spread along each difference), also the nameable strength."""
    keys = [k for k in scale if np.isfinite(scale[k]) and all(np.isfinite(c.get(k, np.nan)) for c in signature.changes)]
    s = np.array([scale[k] for k in keys])
    off, high = signature.strengths[0], signature.strengths[-1]
    grid = np.linspace(off, high, GRID_POINTS)
    z = signature.on_grid(grid, keys) / s
    index = np.array([gap_index(dict(zip(keys, row))) for row in z])
    strength = _first_above(grid, index, threshold)
    row = {"detectable_strength": strength,
           "fraction_of_range": None if strength is None else (strength - off) / (high - off),
           "gap_index_at_top": float(index[-1]), "threshold": threshold}
    if test is not None and np.linalg.norm(z[-1]) > 0:
        across = test.get("across_packings") or {"ratio": 1.0, "variation": 0.0}
        statistic = across["ratio"] * along(z, test_direction(test, keys, z[-1])) / max(1.0, test["spread"])
        chance = _chances(statistic, test["critical"], test["seeds"], across["variation"] * np.abs(statistic))
        seen = _first_above(grid, statistic, test["critical"])
        sure = _first_above(grid, chance, POWER)
        row.update(test_detectable_strength=seen,
                   test_fraction_of_range=None if seen is None else (seen - off) / (high - off),
                   test_statistic_at_top=float(statistic[-1]), test_critical=test["critical"],
                   test_chance_at_top=float(chance[-1]), power=POWER, test_strength_for_power=sure,
                   test_fraction_for_power=None if sure is None else (sure - off) / (high - off),
                   **({"effect_across_packings": across} if "across_packings" in test else {}))
    if alternatives is not None and np.linalg.norm(z[-1]) > 0:
        passes = index >= threshold
        if test is not None:
            passes &= statistic >= test["critical"]
        row.update(_nameable(grid, z, keys, passes, signature, scale, alternatives, seeds))
    return row


def power_table(signatures: dict[str, Signature], scale: dict, threshold: float,
                tests: dict[str, dict] | None = None, alternatives: dict[str, dict] | None = None,
                seeds: list[dict] | None = None) -> dict[str, dict]:
    """detectable_strength for every effect's signature (and its matched test, when given;
    with alternatives, per effect {name: (signature, needed difference)}, the nameable strength)."""
    return {name: detectable_strength(signature, scale, threshold, (tests or {}).get(name),
                                      None if alternatives is None else alternatives[name], seeds)
            for name, signature in signatures.items()}


def blocking_text(rows: list[dict]) -> str:
    """The alternatives of `not_separable_at_top` as "name (reached < needed), ..."."""
    return ", ".join(f"{b['alternative']} ({b['scaled_loss_difference']:.1f} < {b['needed']:.1f})" for b in rows)


def nameable_text(row: dict) -> str:
    """A power row's nameable strength in words, with what blocks a name at the range's top."""
    if row["nameable_strength"] is not None:
        return f"from {row['nameable_strength']:.4g} ({100 * row['nameable_fraction_of_range']:.0f} % of its range)"
    blocked = blocking_text(row["not_separable_at_top"])
    return "not within its range" + (f"; at the range's top not told from {blocked}" if blocked else "")


def power_text(row: dict) -> str:
    """A power row's strength from which the effect's own test passes with the chance POWER,
    in words, with the chance at the range's top (and the effect's size across packings, where
    measured)."""
    at_top = f"the chance at the range's top {100 * row['test_chance_at_top']:.0f} %"
    across = row.get("effect_across_packings")
    if across:
        at_top += (f"; from its change on {across['packings']} packings, {across['ratio']:.2f} x the signature's "
                   f"on average, varying by {100 * across['variation']:.0f} %")
    if row["test_strength_for_power"] is None:
        return f"not within its range ({at_top})"
    return (f"from {row['test_strength_for_power']:.4g} ({100 * row['test_fraction_for_power']:.0f} % of its "
            f"range; {at_top})")
