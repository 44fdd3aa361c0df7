"""Unregistered changes: differences a real sample may have from the model that no
registered effect models (tidem/gap/effects/).

The probes (unregistered_changes), which the diagnosis simulates as alternatives the
observation must be told apart from (tidem/gap/evidence.py), each fitted between the
opposite of its change and all of it (probe_signature: a real sample may differ from the
model either way, so stiffer grains, a finer grading and a denser sample are read as the
mirror image of the simulated change, its first-order term):

- grain_stiffness: grains ten times softer (Young's modulus / 10);
- grading: a grading COARSER x coarser (both radius bounds scaled);
- void_ratio: a looser sample (the void ratio target raised by LOOSER: the quick cases
  reach 0.76-0.78 for their 0.4, so it asks 0.9 and reaches about that).

The withheld-effect validation's unregistered twins (unregistered_twins) are not the probes,
so that it does not test the diagnosis on the alternatives it was given: grains SOFTER x
softer (inside the stiffness probe's span), a grading FINER x finer (the other way from the
grading probe) and a denser sample (deposited without friction, a change no probe makes).
"""
from __future__ import annotations

from tidem.case import CaseError
from tidem.gap.which import Signature
from tidem.sweep.spec import RunSpec

UNREGISTERED = "(not registered)"
COARSER = 1.25       # the coarser grading's radius factor
LOOSER = 0.5         # added to the looser sample's void ratio target
SOFTER = 3.0         # the softer grains' twin: Young's modulus / SOFTER
FINER = 0.8          # the finer grading's twin: radius factor


def unregistered_changes(case) -> dict[str, dict]:
    """The changes of the module docstring as case overrides, by label ("<name> (not registered)")."""
    soil = case.soil
    return {f"grain_stiffness {UNREGISTERED}": {"soil.young_mpa": soil.young_mpa / 10},
            f"grading {UNREGISTERED}": {"soil.radius_min": soil.radius_min * COARSER,
                                        "soil.radius_max": soil.radius_max * COARSER},
            f"void_ratio {UNREGISTERED}": {"soil.void_ratio": soil.void_ratio + LOOSER}}


def probe_signature(base: dict, changed: dict) -> Signature:
    """A probe's signature over strengths -1 to 1: 0 at 0, the simulated change (changed -
    base features) at 1 and its mirror image at -1 (module docstring)."""
    change = {k: changed[k] - base[k] for k in base if k in changed}
    return Signature([-1.0, 0.0, 1.0], [{k: -v for k, v in change.items()}, dict.fromkeys(change, 0.0), change])


def probes_for(case_data: dict, base_overrides: dict, taken: set[str]) -> tuple[dict[str, dict], dict[str, str]]:
    """The probes (unregistered_changes of the case with `base_overrides`) that set none of the
    `taken` keys (nuisance parameters, a stated specimen's keys) and give a valid case, and
    those left out with the reason."""
    changes, left_out = {}, {}
    for label, overrides in unregistered_changes(RunSpec(case_data, base_overrides).case()).items():
        if set(overrides) & taken:
            left_out[label] = f"sets {sorted(set(overrides) & taken)}, fitted or stated already"
            continue
        try:
            RunSpec(case_data, {**base_overrides, **overrides}).case()
        except CaseError as err:
            left_out[label] = str(err)
            continue
        changes[label] = overrides
    return changes, left_out


def unregistered_twins(case) -> dict[str, dict]:
    """The validation's unregistered twins of the module docstring as case overrides, by label."""
    soil = case.soil
    return {f"softer_grains {UNREGISTERED}": {"soil.young_mpa": soil.young_mpa / SOFTER},
            f"finer_grading {UNREGISTERED}": {"soil.radius_min": soil.radius_min * FINER,
                                              "soil.radius_max": soil.radius_max * FINER},
            f"denser_sample {UNREGISTERED}": {"soil.preparation_friction_deg": 0.0}}
