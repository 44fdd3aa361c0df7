"""The registry of candidate unmodelled effects. Each effect is one small module in this
package defining EFFECT (an Effect): a real switch of the model (a case key, plus fixed
settings it needs), the strength range it may take, and the signature it is expected to
leave (a sentence for the report; the diagnosis measures the actual signature by
simulation). Adding an effect is adding a module."""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field
from typing import Callable

from tidem.case import Case


@dataclass(frozen=True)
class Effect:
    """A switch of the model: `key` ("section.key") set to the strength, with `fixed` settings.

    span(case) -> (off, high): the strength the case has without the effect (its own value
    of `key`) and the strongest plausible one, in the effect's unit (`unit`);
    case_value(strength): the value of `key` at that strength (the strength itself, or
    for example the inverse of a crushing strength, so that 0 is "no effect")."""

    name: str
    key: str
    unit: str
    span: Callable[[Case], tuple[float, float]]
    expected_signature: str
    applies: Callable[[Case], bool] = lambda case: True
    fixed: dict = field(default_factory=dict)
    case_value: Callable[[float], float] = lambda strength: strength

    def overrides(self, strength: float) -> dict:
        """The case overrides that switch the effect on at `strength`."""
        return {**self.fixed, self.key: float(self.case_value(strength))}


def registry() -> dict[str, Effect]:
    """Every effect module's EFFECT by name, in module order."""
    effects = {}
    for module in sorted(m.name for m in pkgutil.iter_modules(__path__)):
        effect = importlib.import_module(f"{__name__}.{module}").EFFECT
        effects[effect.name] = effect
    return effects


def effects_for(case: Case, names: list[str] | None = None) -> dict[str, Effect]:
    """The registered effects that apply to `case` (all, or those named; an unknown or
    inapplicable name is an error that lists the choices)."""
    from tidem.case import CaseError
    every = registry()
    usable = {n: e for n, e in every.items() if e.applies(case)}
    if names is None:
        return usable
    bad = [n for n in names if n not in usable]
    if bad:
        raise CaseError(f"--effects {bad}: not a registered effect for this case (choices: {sorted(usable)})")
    return {n: usable[n] for n in names}
