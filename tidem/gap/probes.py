"""Unregistered changes: differences a real sample may have from the model that no
registered effect models (tidem/gap/effects/).

The probes (unregistered_changes), which the diagnosis simulates as alternatives the
observation must be told apart from (tidem/gap/evidence.py), each fitted between the
opposite of its change and all of it (probe_signature: a real sample may differ from the
model either way). The opposite is simulated where the sample generator can make it, else
read as the mirror image of the change (its first-order term):

- grain_stiffness: grains ten times softer (Young's modulus / 10); stiffer: mirrored;
- grading: a grading COARSER x coarser (both radius bounds scaled); finer: mirrored;
- void_ratio: a looser sample (the void ratio target raised by LOOSER: the quick cases
  reach 0.76-0.78 for their 0.4, so it asks 0.9 and reaches about that); the opposite, a
  denser sample, simulated: deposited without friction (DENSEST_PREPARATION_DEG), the
  densest state the deposition reaches (e 0.71-0.72 on the quick soil case against
  0.76-0.78; mirrored when the case is prepared so already). A denser sample is not the
  mirror image of a looser one: the frictionless deposition's twin on the quick case was
  explained 0.19 by the mirrored looser probe and 0.80 by wall friction.

Each side of a probe changes the sample's preparation, so its run re-draws the packing: the
diagnosis runs it on every seed of the scatter and averages its change over them (a single
packing's change carries that packing's scatter, which the registered effects' changes, made
on one packing, do not: on the quick case the density probe's denser side, run on one seed,
explained 0.54 of a twin that was that very change on another packing, and wall friction 0.80).

The withheld-effect validation's unregistered twins (unregistered_twins) are not the probes'
changes, except the denser sample: grains SOFTER x softer (inside the stiffness probe's
span), a grading FINER x finer (the other way from the grading probe, so read from its
mirror image) and a denser sample deposited without friction (the density probe's denser
side on another packing).
"""
from __future__ import annotations

from typing import NamedTuple

from tidem.case import CaseError
from tidem.gap.scatter import seed_statistics
from tidem.gap.which import Signature, feature_change, fit_strength
from tidem.sweep.spec import RunSpec

UNREGISTERED = "(not registered)"
COARSER = 1.25       # the coarser grading's radius factor
LOOSER = 0.5         # added to the looser sample's void ratio target
SOFTER = 3.0         # the softer grains' twin: Young's modulus / SOFTER
FINER = 0.8          # the finer grading's twin: radius factor
DENSEST_PREPARATION_DEG = 0.0   # the density probe's denser side: deposited without friction


class Probe(NamedTuple):
    """An unregistered change as case overrides: `change` at strength 1 and, where the
    generator can make it, `opposite` at -1 (else None: the change mirrored)."""

    change: dict
    opposite: dict | None = None

    def settings(self) -> list[dict]:
        """The overrides of the runs the probe needs: the change, then the opposite if simulated."""
        return [self.change] + ([self.opposite] if self.opposite is not None else [])


def unregistered_changes(case) -> dict[str, Probe]:
    """The probes of the module docstring, by label ("<name> (not registered)")."""
    soil = case.soil
    denser = ({"soil.preparation_friction_deg": DENSEST_PREPARATION_DEG}
              if soil.preparation_friction_deg > DENSEST_PREPARATION_DEG else None)
    return {f"grain_stiffness {UNREGISTERED}": Probe({"soil.young_mpa": soil.young_mpa / 10}),
            f"grading {UNREGISTERED}": Probe({"soil.radius_min": soil.radius_min * COARSER,
                                              "soil.radius_max": soil.radius_max * COARSER}),
            f"void_ratio {UNREGISTERED}": Probe({"soil.void_ratio": soil.void_ratio + LOOSER}, denser)}


def probe_signature(base: list[dict], changed: list[dict], opposite: list[dict] | None = None) -> Signature:
    """A probe's signature over strengths -1 to 1 from the seeds' features (one dict per seed,
    in the seeds' order): 0 at 0, the mean simulated change (changed - base) at 1 and at -1
    the mean simulated opposite (opposite - base) or, without one, the change's mirror image
    (module docstring)."""
    mean_base = seed_statistics(base)[0]
    change = feature_change(seed_statistics(changed)[0], mean_base)
    below = ({k: -v for k, v in change.items()} if opposite is None
             else {k: v for k, v in feature_change(seed_statistics(opposite)[0], mean_base).items() if k in change})
    return Signature([-1.0, 0.0, 1.0], [below, dict.fromkeys(change, 0.0), change])


def probe_truth_fits(lead: Signature, base: list[dict], sides: list[list[dict]], observed_sides: list[list[dict]],
                     scale: dict) -> list[tuple[dict, dict]]:
    """The lead effect and a probe fitted to observations that are the probe itself: each
    side's run on each seed k (`observed_sides`, the features as an observation gives them,
    with its noise) against the other seeds' mean, the probe's signature made without seed k
    (`base`: the seeds' own features, `sides`: each side's noise-free features per seed, the
    layout of probe_signature). Returns (lead's fit, probe's fit) per observation
    (fit_strength), sides in order, seeds in order: how far the lead can beat the probe when
    the probe is the truth (tidem/gap/evidence.py)."""
    fits = []
    for side in observed_sides:
        for k, observed in enumerate(side):
            others = [f for j, f in enumerate(base) if j != k]
            signature = probe_signature(others, *[[f for j, f in enumerate(s) if j != k] for s in sides])
            gap = feature_change(observed, seed_statistics(others)[0])
            fits.append((fit_strength(lead, gap, scale), fit_strength(signature, gap, scale)))
    return fits


def probes_for(case_data: dict, base_overrides: dict, taken: set[str]) -> tuple[dict[str, Probe], dict[str, str]]:
    """The probes (unregistered_changes of the case with `base_overrides`) that set none of the
    `taken` keys (nuisance parameters, a stated specimen's keys) and give a valid case on both
    sides, and those left out with the reason."""
    changes, left_out = {}, {}
    for label, probe in unregistered_changes(RunSpec(case_data, base_overrides).case()).items():
        keys = {key for overrides in probe.settings() for key in overrides}
        if keys & taken:
            left_out[label] = f"sets {sorted(keys & taken)}, fitted or stated already"
            continue
        try:
            for overrides in probe.settings():
                RunSpec(case_data, {**base_overrides, **overrides}).case()
        except CaseError as err:
            left_out[label] = str(err)
            continue
        changes[label] = probe
    return changes, left_out


def unregistered_twins(case) -> dict[str, dict]:
    """The validation's unregistered twins of the module docstring as case overrides, by label
    (no denser sample for a case deposited without friction already)."""
    soil = case.soil
    twins = {f"softer_grains {UNREGISTERED}": {"soil.young_mpa": soil.young_mpa / SOFTER},
             f"finer_grading {UNREGISTERED}": {"soil.radius_min": soil.radius_min * FINER,
                                               "soil.radius_max": soil.radius_max * FINER}}
    if soil.preparation_friction_deg > DENSEST_PREPARATION_DEG:
        twins[f"denser_sample {UNREGISTERED}"] = {"soil.preparation_friction_deg": DENSEST_PREPARATION_DEG}
    return twins
