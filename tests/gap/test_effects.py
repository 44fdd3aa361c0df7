"""The effect registry (tidem/gap/effects/): every effect is a real, checked switch of the model."""
import pytest

from tidem.case import CaseError
from tidem.gap.effects import effects_for, registry
from tidem.sweep.spec import RunSpec, case_data_of

from tests.geometry.test_sample import TINY_SRM


def test_the_registry_has_the_effects_of_the_issue():
    assert {"rolling_resistance", "cohesion", "wall_friction", "box_gap", "loading_rate",
            "interface_friction"} <= set(registry())


@pytest.mark.parametrize("name", sorted(registry()))
def test_each_effect_changes_its_key_within_the_case_ranges(name):
    data = TINY_SRM if name == "interface_friction" else case_data_of(None)
    base = RunSpec(data).case()
    effect = registry()[name]
    off, high = effect.span(base)
    assert high > off
    section, key = effect.key.split(".")
    assert getattr(getattr(base, section), key) == pytest.approx(off)   # off: the case's own value
    strong = RunSpec(data, effect.overrides(high)).case()   # parsed and range-checked like a case file
    assert getattr(getattr(strong, section), key) == pytest.approx(high)


def test_soil_cases_have_no_rock_effects_and_unknown_names_are_refused():
    soil = RunSpec(case_data_of(None)).case()
    assert "interface_friction" not in effects_for(soil)
    with pytest.raises(CaseError, match="interface_friction"):
        effects_for(soil, ["interface_friction"])
