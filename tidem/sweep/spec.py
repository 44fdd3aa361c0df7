"""Run specifications of a sweep: a case plus overrides of its keys ("section.key",
e.g. "soil.friction_deg"), checked like a case file, and a key that names the
resolved inputs (a hash), so that a finished run is never redone."""
from __future__ import annotations

import hashlib
import itertools
import json
import sys
from dataclasses import asdict, dataclass, field

from tidem.case import Case, CaseError, check_normal_stresses, parse_case

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

RUN_FORMAT = 2  # bump when a change of the code changes what a run gives


@dataclass(frozen=True)
class RunSpec:
    """One run: the case's TOML data, overrides {"section.key": value} and the normal stresses (kPa)."""

    case_data: dict
    overrides: dict = field(default_factory=dict)
    normal_stresses_kpa: tuple = ()

    def resolved_data(self) -> dict:
        """A copy of the case's data with the overrides written in (CaseError for an override
        that is not section.key)."""
        data = json.loads(json.dumps(self.case_data))
        for dotted, value in self.overrides.items():
            section, _, key = dotted.partition(".")
            if not key:
                raise CaseError(f"override {dotted!r}: write it as section.key, e.g. soil.friction_deg")
            data.setdefault(section, {})[key] = value
        return data

    def case(self) -> Case:
        """The case with the overrides applied, checked (CaseError names a bad key)."""
        data = self.resolved_data()
        return parse_case(data, str(data.get("name", "case")))

    def sigmas(self) -> tuple:
        return tuple(self.normal_stresses_kpa) or tuple(self.case().test.normal_stresses_kpa)

    def key(self) -> str:
        """16 hex digits of a hash of the resolved case and the normal stresses."""
        text = json.dumps({"format": RUN_FORMAT, "case": asdict(self.case()), "sigmas": self.sigmas()},
                          sort_keys=True, default=list)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def parse_value(text: str):
    """A --set value: TOML's reading of it (numbers, true/false), else the string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_settings(texts: list[str] | None) -> dict:
    """--set SECTION.KEY=VALUE ... as overrides {"section.key": value}; CaseError for a text
    without "="."""
    overrides = {}
    for text in texts or []:
        key, sep, value = text.partition("=")
        if not sep:
            raise CaseError(f"--set {text!r}: write it as section.key=value")
        overrides[key.strip()] = parse_value(value.strip())
    return overrides


def grid(case_data: dict, settings: list[str], normal_stresses_kpa=()) -> list[RunSpec]:
    """The runs of every combination of `settings` ("section.key=v1,v2,..." each); each is
    checked before anything runs."""
    axes = []
    for setting in settings:
        name, sep, values = setting.partition("=")
        if not sep or not values:
            raise CaseError(f"--set {setting!r}: write it as section.key=v1,v2,...")
        axes.append([(name.strip(), parse_value(v.strip())) for v in values.split(",")])
    specs = [RunSpec(case_data, dict(combo), tuple(normal_stresses_kpa)) for combo in itertools.product(*axes)]
    for spec in specs:
        spec.case()
    check_normal_stresses(normal_stresses_kpa)
    return specs
