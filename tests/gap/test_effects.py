"""The effect registry (tidem/gap/effects/): every effect is a real, checked switch of the model."""
import pytest

from tidem.case import CaseError
from tidem.gap.effects import effects_for, registry
from tidem.case import case_data
from tidem.sweep.spec import RunSpec

from tests.geometry.test_sample import TINY_SRM

ROCK_EFFECTS = {"interface_friction", "breakable_blocks"}


def test_the_registry_has_the_effects_of_the_issue():
    assert {"rolling_resistance", "cohesion", "wall_friction", "box_gap", "loading_rate",
            "interface_friction", "breakable_blocks"} <= set(registry())


@pytest.mark.parametrize("name", sorted(registry()))
def test_each_effect_changes_its_key_within_the_case_ranges(name):
    data = TINY_SRM if name in ROCK_EFFECTS else case_data(None)
    base = RunSpec(data).case()
    effect = registry()[name]
    off, high = effect.span(base)
    assert high > off
    section, key = effect.key.split(".")
    assert getattr(getattr(base, section), key) == pytest.approx(effect.case_value(off))   # the case's own
    strong = RunSpec(data, effect.overrides(high)).case()   # parsed and range-checked like a case file
    assert getattr(getattr(strong, section), key) == pytest.approx(effect.case_value(high))


def test_breakable_blocks_weakness_is_the_inverse_crushing_strength_and_zero_never_crushes():
    effect = registry()["breakable_blocks"]
    base = RunSpec(TINY_SRM).case()
    assert effect.span(base) == (0.0, pytest.approx(1e3 / max(base.test.normal_stresses_kpa)))
    assert effect.overrides(0.0) == {"rock.crushing_strength_kpa": 0.0}   # blocks never crush
    assert effect.overrides(2.0) == {"rock.crushing_strength_kpa": 500.0}   # 1 / (2 / MPa) = 500 kPa


def test_soil_cases_have_no_rock_effects_and_unknown_names_are_refused():
    soil = RunSpec(case_data(None)).case()
    assert not ROCK_EFFECTS & set(effects_for(soil))
    with pytest.raises(CaseError, match="interface_friction"):
        effects_for(soil, ["interface_friction"])
