"""The observed specimens' state (tidem/lab/observed.py, tidem/lab/specimen.py): read from the index
and checked, converted to the case's void ratio (analytic, with and without rock), the runs
grouped by state, a stated state denser than the preparation's densest reached by lowering
its friction, and a twin's stated state built by the model's runs on a tiny sample."""
import json

import pytest

from tidem.case import CaseError
from tidem.gap.model import ModelRuns
from tidem.gap.twin import make_twin
from tidem.lab.observed import Observed, read_observed
from tidem.lab.specimen import (PREPARATION_AIM, case_void_ratio, reachable_specimens, specimen_overrides,
                            specimen_specs, state_rows)
from tidem.sweep.spec import RunSpec

from tests.geometry.test_sample import TINY_SRM
from tests.sweep.test_executor import TINY


def _index(tmp_path, extra: str):
    (tmp_path / "obs.csv").write_text("shear_strain,shear_stress\n0.0,0.0\n0.01,1000.0\n")
    (tmp_path / "obs.toml").write_text(f'box_length = 0.1\nbox_width = 0.1\n[[curve]]\nsigma_kpa = 20\n'
                                       f'file = "obs.csv"\n{extra}\n')
    return tmp_path / "obs.toml"


def test_the_index_states_a_specimen_and_bad_states_are_refused(tmp_path):
    observed = read_observed(_index(tmp_path, "void_ratio = 0.8\nheight = 0.12"))
    assert observed.specimens == {20.0: {"void_ratio": 0.8, "height": 0.12}}
    assert read_observed(_index(tmp_path, "")).specimens == {}
    with pytest.raises(CaseError, match=r"sigma_kpa = 20: give void_ratio or dry_density, not both"):
        read_observed(_index(tmp_path, "void_ratio = 0.8\ndry_density = 1500"))
    with pytest.raises(CaseError, match=r"sigma_kpa = 20: height = -0.1 must be a number > 0"):
        read_observed(_index(tmp_path, "height = -0.1"))


def test_a_stated_state_becomes_the_cases_void_ratio_exactly():
    soil = RunSpec(TINY).case()
    rho = soil.soil.density
    assert case_void_ratio(soil, {"void_ratio": 0.83}) == pytest.approx(0.83, rel=1e-14)
    assert case_void_ratio(soil, {"dry_density": rho / 1.83}) == pytest.approx(0.83, rel=1e-14)
    # S-RM: a soil matrix at e_m = 0.5 around 30 % rock, stated as the whole specimen's void
    # ratio and as its dry density, comes back as the case's (matrix) void ratio 0.5
    srm = RunSpec(TINY_SRM, {"rock.content": 0.3}).case()
    soil_fraction = 0.7 / 1.5
    whole = 1.0 / (soil_fraction + 0.3) - 1.0
    dry = srm.soil.density * soil_fraction + srm.rock.density * 0.3
    assert case_void_ratio(srm, {"void_ratio": whole}) == pytest.approx(0.5, rel=1e-12)
    assert case_void_ratio(srm, {"dry_density": dry}) == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(CaseError, match=r"the soil solids would fill"):
        case_void_ratio(srm, {"void_ratio": 3.0})  # the blocks alone are denser than that


def test_a_state_outside_the_cases_range_names_the_curve_and_the_range():
    observed = Observed({20.0: None}, 0.1, 0.1, {20.0: {"height": 20.0}})
    with pytest.raises(CaseError, match=r"specimen at 20 kPa: .* box.height = 20, outside the allowed range \[0.01, 10.0\]"):
        specimen_overrides(RunSpec(TINY).case(), observed)


def test_runs_are_grouped_by_specimen_state():
    plain = specimen_specs(TINY, {"soil.friction_deg": 20.0}, (40.0, 20.0), {})
    assert len(plain) == 1 and plain[0].key() == RunSpec(TINY, {"soil.friction_deg": 20.0}, (20.0, 40.0)).key()
    same = specimen_specs(TINY, {}, (20.0, 40.0), {20.0: {"box.height": 0.12}, 40.0: {"box.height": 0.12}})
    assert [(s.overrides, s.normal_stresses_kpa) for s in same] == [({"box.height": 0.12}, (20.0, 40.0))]
    apart = specimen_specs(TINY, {}, (20.0, 40.0, 60.0), {20.0: {"soil.void_ratio": 0.9}})
    assert [(s.overrides, s.normal_stresses_kpa) for s in apart] == [({"soil.void_ratio": 0.9}, (20.0,)),
                                                                     ({}, (40.0, 60.0))]


@pytest.mark.slow  # two sample builds and four shear runs: 2 min on one thread
def test_a_looser_twins_stated_state_is_what_the_models_sample_reaches(tmp_path):
    """The twin is built looser than the case (e 0.9 asked, above the densest state this
    preparation reaches on the tiny sample) and states its void ratio and height; the model's
    run of another seed, built to that state, reaches it within the sample build's own
    tolerance (0.02), and the state rows set the two side by side."""
    index = make_twin(TINY, {"soil.void_ratio": 0.9}, tmp_path / "twin", {"effect": "looser"}, noise=0.0,
                      cache=tmp_path / "runs", jobs=1, state=True)
    observed = read_observed(index)
    stated = observed.specimens[20.0]
    assert abs(stated["void_ratio"] - 0.9) <= 0.02 and stated["height"] == pytest.approx(0.1, rel=0.02)
    model = ModelRuns(TINY, [20.0], tmp_path / "runs", jobs=1,
                      specimens=specimen_overrides(RunSpec(TINY).case(), observed))
    curves = model.curves([({}, 7)])[0]
    reached = curves[20.0].attrs["sample"]
    assert abs(reached["void_ratio"] - stated["void_ratio"]) <= 0.02
    rows = state_rows(observed, {20.0: [reached]})
    assert rows[0]["stated_void_ratio"] == stated["void_ratio"] and rows[0]["model_void_ratio"] == reached["void_ratio"]
    assert json.loads(json.dumps(rows))  # diagnosis.json keeps them


def _stand_in_builds(monkeypatch, law) -> list:
    """Sample builds replaced by `law(target, friction) -> void ratio reached`, aimed within
    0.005; returns the list of the frictions built, in order."""
    import tidem.lab.specimen as specimen
    builds = []

    def reached(case_data, state, friction_deg):
        friction = RunSpec(case_data).case().soil.preparation_friction_deg if friction_deg is None else friction_deg
        builds.append(friction)
        return law(state["soil.void_ratio"], friction)

    monkeypatch.setattr(specimen, "_reached", reached)
    monkeypatch.setattr(specimen, "PREPARATION_AIM", 0.005)
    return builds


def test_the_preparation_friction_is_bisected_to_the_largest_that_builds_a_denser_state(monkeypatch):
    """A preparation whose densest void ratio is 0.70 + 0.01 / deg of friction (the case's 5 deg:
    0.75), each build reaching max(target, densest): a stated 0.723 is built exactly from 2.3 deg
    down and within 0.005 up to 2.8 deg; four bisection steps after the case's build and the
    frictionless one try 2.5 (0.725), 3.75, 3.125 and 2.8125 (0.728125, just outside), so 2.5 deg
    is taken; 0.60 is past the frictionless 0.70 (0 deg, as dense as it goes); 0.80 needs no
    change; two stresses of one state share one search."""
    builds = _stand_in_builds(monkeypatch, lambda target, friction: max(target, 0.70 + 0.01 * friction))
    denser, past, looser = ({"soil.void_ratio": e} for e in (0.723, 0.60, 0.80))
    built = reachable_specimens(TINY, {20.0: denser, 30.0: dict(denser), 40.0: past, 50.0: looser,
                                       60.0: {"box.height": 0.12}})
    assert built[20.0] == built[30.0] == {**denser, "soil.preparation_friction_deg": 2.5}
    assert builds[:6] == [5.0, 0.0, 2.5, 3.75, 3.125, 2.8125] and len(builds) == 6 + 2 + 1
    assert built[40.0] == {**past, "soil.preparation_friction_deg": 0.0}
    assert built[50.0] == looser and built[60.0] == {"box.height": 0.12}


def test_when_no_build_comes_within_the_aim_the_nearest_with_the_largest_friction_is_taken(monkeypatch):
    """A preparation that jumps from 0.70 (below 3 deg) to 0.75: a stated 0.72 is missed by
    0.02 below and 0.03 above, so of the builds at 0, 2.5 and 2.8125 deg (all 0.70) the largest
    friction is taken; a stated 0.752 is within the aim of the case's own build: no change."""
    builds = _stand_in_builds(monkeypatch, lambda target, friction: 0.70 if friction < 3.0 else 0.75)
    built = reachable_specimens(TINY, {20.0: {"soil.void_ratio": 0.72}, 30.0: {"soil.void_ratio": 0.752}})
    assert built[20.0]["soil.preparation_friction_deg"] == 2.8125 and len(builds) == 6 + 1
    assert built[30.0] == {"soil.void_ratio": 0.752}


@pytest.mark.slow  # up to seven builds of a tiny sample: about 4 min on one thread
def test_a_stated_void_ratio_denser_than_the_preparation_reaches_is_built_with_less_preparation_friction():
    """The tiny sample prepared with 30 deg of friction stops at its densest state e30, a
    frictionless preparation at e0 < e30. A state halfway between is reached by lowering the
    preparation friction (bisected), within the search's aim (PREPARATION_AIM)."""
    from geometry.sample import cached_sample
    from tidem.engine import backend
    backend.init("cpu")
    rough = {**TINY, "soil": {**TINY["soil"], "preparation_friction_deg": 30.0}}

    def reached(overrides):
        return cached_sample(RunSpec(rough, overrides).case())[0].report["soil_matrix_void_ratio"]

    e30, e0 = reached({}), reached({"soil.preparation_friction_deg": 0.0})
    assert e0 < e30 - 0.04, (e0, e30)
    middle = {"soil.void_ratio": 0.5 * (e0 + e30)}
    built = reachable_specimens(rough, {20.0: middle})[20.0]
    assert 0.0 < built["soil.preparation_friction_deg"] < 30.0
    assert abs(reached(built) - middle["soil.void_ratio"]) <= PREPARATION_AIM
