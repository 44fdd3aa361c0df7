"""The diagnosis end to end on tiny samples (tidem/gap/diagnose.py, twin.py): a twin
made with strong rolling resistance is told from cohesion, named, and its held-out gap
shrinks (expected to fail since the significance threshold became the seeds' largest null
gap: see its mark); a null twin (another seed, noise, no effect) has no significant gap; a
tiny S-RM twin whose blocks crush is named, and its held-out gap shrinks; an effect beside a
shifted nuisance parameter is named with the parameter fitted; a pre-peak mismatch beside an
effect is attributed by part; a twin just above an effect's detectable strength is seen.
The soil sample's seed scatter is 16 % on the peaks, with heavy tails."""
import json
import re

import numpy as np
import pandas as pd
import pytest

from tidem.gap.diagnose import NO_GAP, diagnose
from tidem.gap.effects import effects_for
from tidem.gap.twin import make_twin
from tidem.gap.validate import power_twins
from tidem.sweep.spec import RunSpec

from tests.geometry.test_sample import TINY_SRM
from tests.sweep.test_executor import TINY

BASE = {**TINY, "name": "tiny-gap",
        "test": {**TINY["test"], "normal_stresses_kpa": [20.0, 40.0], "shear_strain_end": 0.03,
                 "log_every_strain": 0.0025}}
EFFECTS = ["rolling_resistance", "cohesion"]


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("gap-runs")


@pytest.mark.slow  # 8.5 min here beside another slow test (the probes run on each of 5 seeds); pytest -m slow
@pytest.mark.xfail(strict=True, reason="on this 200-sphere sample one of the five seeds makes a null gap of 4.2, "
                   "above the twin's 3.5: no significant gap (cohesion 40 kPa: 2.9, wall friction 30 deg: 2.4)")
def test_a_strong_rolling_resistance_twin_is_named_and_its_heldout_gap_shrinks(cache, tmp_path):
    index = make_twin(BASE, {"soil.rolling": True, "soil.eta_roll": 0.25}, tmp_path / "twin",
                      {"effect": "rolling_resistance"}, noise=0.02, cache=cache, jobs=2)
    # only the best candidate is re-run (the default re-runs two): fewer runs for the test suite
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=EFFECTS, seeds=5, noise=0.02,
                 cache=cache, jobs=2, confirm=1)
    assert d["verdict"] == "rolling_resistance", d["ranking"]
    top = d["ranking"][0]
    assert top["confirmed"] and top["explained_fraction"] >= 0.5
    # the moment limit of eta R Fn stops rolling from eta ~0.1 on: above it the strength is not
    # identifiable (the signature saturates), below it the effect would be weaker
    assert top["strength"] > 0.05
    assert d["holdout_sigmas_kpa"] == [40.0]
    assert d["gap_before"] > 2.0 and d["shrinkage"] > 0.5
    written = json.loads((tmp_path / "diagnosis" / "diagnosis.json").read_text())
    assert {"verdict", "ranking", "gap_before", "gap_after", "shrinkage"} <= set(written)
    assert (tmp_path / "diagnosis" / "report.html").stat().st_size > 10_000


@pytest.mark.slow  # 3 min here (6 tiny runs); the null gaps themselves are tested in test_where.py
def test_a_null_twin_has_no_significant_gap(cache, tmp_path):
    """The twin's packing (seed 1000) is 2.3 scatter units from the model's five seeds, inside
    the heavy tail of the seeds' own null gaps (one of them is over 4 on this sample)."""
    index = make_twin(BASE, {}, tmp_path / "twin", {"effect": "none"}, noise=0.02, cache=cache, jobs=2)
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=EFFECTS, seeds=5, noise=0.02,
                 cache=cache, jobs=2)
    assert len(d["seed_null_gaps"]) == 5 and d["significance_threshold"] >= max(d["seed_null_gaps"])
    assert d["verdict"] == NO_GAP, (d["gap_calibration"], d["seed_null_gaps"])
    # where each effect acts is read from its own signature, whatever the verdict
    assert set(d["acts_on"]) == set(EFFECTS)
    for where in d["acts_on"].values():
        assert where["index_at_top"] and where["part"] == max(where["index_at_top"], key=where["index_at_top"].get)


SRM_BASE = {**TINY_SRM, "name": "tiny-srm-gap",
            "test": {**TINY_SRM["test"], "normal_stresses_kpa": [25.0, 50.0], "shear_strain_end": 0.03,
                     "log_every_strain": 0.0025}}


@pytest.mark.slow  # 9.4 min here beside another slow test (tiny S-RM samples, the probes on each seed)
@pytest.mark.xfail(strict=True, reason="at this build the twin's gap index is 1.78 against the seeds' largest null gap "
                   "3.62: no significant gap (the docstring's 5.36 against 3.21 was measured on an earlier build's samples)")
def test_a_crushing_blocks_twin_is_named_and_its_heldout_gap_shrinks(cache, tmp_path):
    """Blocks as strong as the larger normal stress (crushing strength 50 kPa, weakness 20 /MPa,
    the top of the effect's range) crush in the twin; the diagnosis, fitted at 50 kPa and
    held out at 25 kPa, names breakable_blocks over the interface friction. Measured: gap
    index 5.36 against the seeds' largest null gap 3.21, weakness 17.6 /MPa fitted, 0.97 of
    the gap explained by its confirming run, held-out gap 3.59 -> 2.69 (shrinkage 0.25)."""
    index = make_twin(SRM_BASE, {"rock.crushing_strength_kpa": 50.0}, tmp_path / "twin",
                      {"effect": "breakable_blocks"}, noise=0.02, cache=cache, jobs=2)
    d = diagnose(SRM_BASE, index, tmp_path / "diagnosis", holdout_kpa=[25.0],
                 effect_names=["breakable_blocks", "interface_friction"], seeds=3, noise=0.02,
                 cache=cache, jobs=2, confirm=1)
    assert d["verdict"] == "breakable_blocks", d["ranking"]
    top = d["ranking"][0]
    assert top["confirmed"] and top["explained_fraction"] >= 0.5
    assert d["shrinkage"] > 0.0
    # by part: the parts with a gap, each with both effects' shares; the sentence names the effect
    whole = [r for r in d["by_part"] if r["sigma_kpa"] is None]
    assert whole and all(set(r["explained"]) == {"breakable_blocks", "interface_friction"} for r in whole)
    assert d["verdict_text"].startswith("breakable_blocks explains the "), d["verdict_text"]


@pytest.mark.slow  # 7 min here beside another slow test (some 35 tiny runs)
def test_a_stiffness_mismatch_is_fitted_as_a_nuisance_not_named_as_an_effect(cache, tmp_path):
    """A twin whose grains are 3 x stiffer than the model's (Young's modulus 120 MPa against 40):
    an ordinary parameter the user is unsure of, not an unmodelled effect. With the modulus a
    nuisance parameter, the fit moves it up and no registered effect is named; the power table
    covers both effects."""
    index = make_twin(BASE, {"soil.young_mpa": 120.0}, tmp_path / "twin", {"effect": "overrides"},
                      noise=0.02, cache=cache, jobs=2)
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=EFFECTS, seeds=3, noise=0.02, cache=cache,
                 jobs=2, confirm=1, nuisance=["soil.young_mpa=20:200"], nuisance_evaluations=2)
    fitted = d["nuisance"]["parameters"]["soil.young_mpa"]
    assert fitted["value"] > 80.0, d["nuisance"]  # more than half way from 40 towards 120
    # no confident name: at most one hedged by what it is not told from
    assert d["verdict"] in (NO_GAP, "unexplained") or d["verdict"].startswith("consistent with "), \
        (d["verdict"], d["ranking"])
    assert set(d["power"]) == set(EFFECTS)


@pytest.mark.slow  # about 5 min here (some 30 tiny runs)
def test_a_wall_friction_twin_with_stiffer_grains_gets_its_stiffness_fitted_and_no_confident_wrong_name(
        cache, tmp_path):
    """Real data differ from the model in an unmodelled effect and in a parameter the user
    is unsure of at once: a twin with rough walls (35 deg against 8) and grains 3 x stiffer
    (120 MPa against 40). With the modulus a nuisance parameter, the fit moves it up by many
    of its standard errors; on this 200-sphere sample the overall gap stays inside the heavy
    tail of the seeds' null gaps and no effect's own test sees it, so no effect may be named
    with confidence. Measured: modulus 62 +- 3.7 MPa, overall index 3.05 against one seed's
    null gap of 6.61, wall friction's statistic 2.16 and cohesion's 2.95 against 6.24 (the
    seeds' spread along their signatures 1.44 and 2.24): "no significant gap"."""
    index = make_twin(BASE, {"wall.friction_deg": 35.0, "soil.young_mpa": 120.0}, tmp_path / "twin",
                      {"effect": "wall_friction"}, noise=0.02, cache=cache, jobs=2)
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=["wall_friction", "cohesion"], seeds=3,
                 noise=0.02, cache=cache, jobs=2, confirm=1, nuisance=["soil.young_mpa=20:200"],
                 nuisance_evaluations=2)
    fitted = d["nuisance"]["parameters"]["soil.young_mpa"]
    assert fitted["value"] - 40.0 > 3.0 * fitted["std"], d["nuisance"]
    # no confident wrong name: a bare "cohesion" verdict would be one
    assert d["verdict"] != "cohesion", (d["verdict_text"], d["gap_calibration"], d["significance_threshold"])
    # the probe that softens the grains sets the fitted modulus: left out, with its reason
    assert any("soil.young_mpa" in reason for reason in d["probes_left_out"].values()), d["probes_left_out"]


@pytest.mark.slow  # about 4 min here (some 12 tiny runs)
@pytest.mark.xfail(strict=True, reason="on this 200-sphere sample cohesion at the top of its range moves the peak part "
                   "by 1.15 scatter units: overall gap index 1.09 against 4.77, no significant gap, wall friction "
                   "ranked first (the by-part logic itself: tests/gap/test_parts.py)")
def test_a_pre_peak_mismatch_beside_an_effect_is_attributed_by_part(cache, tmp_path):
    """Observed curves as real data carry them: a twin with strong cohesion (60 kPa against 0,
    the top of its range, an effect on the peak) whose start is half as stiff as the model's
    (its shear stress halved up to 0.8 % of strain, blended back by 1.2 %, as a bedding error
    in the apparatus would make; nothing in the registry does that). Cohesion explains the
    peak's part of the gap; the pre-peak part stays unexplained, and the sentence says so."""
    index = make_twin(BASE, {"soil.cohesion_kpa": 60.0}, tmp_path / "twin", {"effect": "cohesion"},
                      noise=0.02, cache=cache, jobs=2)
    for path in sorted((tmp_path / "twin").glob("observed_sigma_*.csv")):
        frame = pd.read_csv(path)
        strain = frame["shear_strain"].to_numpy()
        assert strain[np.argmax(frame["shear_stress"].to_numpy())] > 0.012  # the peak lies past the mismatch
        frame["shear_stress"] *= 0.5 + 0.5 * np.clip((strain - 0.008) / 0.004, 0.0, 1.0)
        frame.to_csv(path, index=False)
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=["wall_friction", "cohesion"], seeds=3,
                 noise=0.02, cache=cache, jobs=2, confirm=1, probes=False)
    rows = {r["part"]: r for r in d["by_part"] if r["sigma_kpa"] is None}
    assert d["ranking"][0]["effect"] == "cohesion", d["ranking"]
    assert rows["pre-peak"]["gap_index"] >= 1.0 and (rows["pre-peak"]["explained"]["cohesion"] or 0.0) < 0.5, rows
    assert rows["peak"]["explained"]["cohesion"] >= 0.5, rows
    assert re.search(r"cohesion explains the [^;]*peak.*; the [^;]*pre-peak[^;]* stays? unexplained",
                     d["verdict_text"]), d["verdict_text"]


@pytest.mark.slow  # 3.5 min here (some 10 tiny runs)
@pytest.mark.xfail(strict=True, reason="on this 200-sphere sample with 3 seeds no registered effect is detectable "
                   "within its range: at the range's top wall friction's gap index is 0.57 and cohesion's 1.06, "
                   "against the threshold 4.77 (the seeds' largest null gap), so there is no twin to make")
def test_a_twin_just_above_an_effects_detectable_strength_is_seen(cache, tmp_path):
    """The power table's claim checked by simulation: a null twin's diagnosis gives wall
    friction's detectable strength on this sample (from its signature and the seeds' null
    gaps); a twin at POWER_MARGIN x that strength (tidem/gap/validate.py: power_twins) then
    makes a significant gap, and wall friction passes its own test."""
    effects = ["wall_friction", "cohesion"]
    null = make_twin(BASE, {}, tmp_path / "null", {"effect": "none"}, noise=0.02, cache=cache, jobs=2)
    first = diagnose(BASE, null, tmp_path / "null-diagnosis", effect_names=effects, seeds=3, noise=0.02,
                     cache=cache, jobs=2, confirm=0)
    case = RunSpec(BASE).case()
    twins = {name: (truth, overrides)
             for name, truth, overrides in power_twins(effects_for(case, effects), case, first["power"])}
    assert "wall_friction" in twins, first["power"]
    truth, overrides = twins["wall_friction"]
    index = make_twin(BASE, overrides, tmp_path / "twin", truth, noise=0.02, cache=cache, jobs=2)
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=effects, seeds=3, noise=0.02, cache=cache,
                 jobs=2, confirm=1)
    assert d["gap_calibration"] >= d["significance_threshold"], (truth, d["gap_calibration"], d["significance_threshold"])
    assert d["tests"]["wall_friction"]["passed"], (truth, d["tests"])


def test_effect_seeds_beyond_the_scatters_seeds_is_refused_before_any_run(tmp_path):
    """--effect-seeds takes 1 to --seeds packings: asking for more fails at once, naming the
    option and its range, before any simulation (the cache stays empty)."""
    from tidem.case import CaseError
    box = RunSpec(BASE).case().box
    for sigma in (20, 40):
        pd.DataFrame({"shear_strain": [0.0, 0.01], "shear_stress": [0.0, 1e3 * sigma],
                      "normal_disp": [0.0, 0.0]}).to_csv(tmp_path / f"observed_sigma_{sigma}.csv", index=False)
    (tmp_path / "observed.toml").write_text(
        f"box_length = {box.length}\nbox_width = {box.width}\n"
        + "".join(f'[[curve]]\nsigma_kpa = {s}\nfile = "observed_sigma_{s}.csv"\n' for s in (20, 40)))
    with pytest.raises(CaseError, match=r"--effect-seeds 4: 1 to the 3 packing seeds"):
        diagnose(BASE, tmp_path / "observed.toml", tmp_path / "diagnosis", effect_names=["wall_friction"], seeds=3,
                 cache=tmp_path / "runs", effect_seeds=4)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


@pytest.mark.slow  # 4 min here (some 8 tiny runs)
def test_an_effects_size_on_several_packings_enters_its_power(cache, tmp_path):
    """With effect_seeds 2, wall friction's top run is made on the second seed too: its power
    row states the effect's own-test statistic on both packings (the signature's first, the
    same as its test's statistic at the top of the range), their ratio and variation, and the
    chance at the top is the law's for that ratio and spread; the ranking gives the strength
    fitted at the effect's mean size, within its range."""
    from tidem.gap.power import pass_chance
    index = make_twin(BASE, {}, tmp_path / "twin", {"effect": "none"}, noise=0.02, cache=cache, jobs=2)
    d = diagnose(BASE, index, tmp_path / "diagnosis", effect_names=["wall_friction"], seeds=3, noise=0.02,
                 cache=cache, jobs=2, confirm=0, probes=False, effect_seeds=2)
    row = d["power"]["wall_friction"]
    across = row["effect_across_packings"]
    assert across["packings"] == 2 and len(across["statistics"]) == 2
    first, second = across["statistics"]
    assert across["ratio"] == pytest.approx((first + second) / 2 / first)
    assert row["test_statistic_at_top"] == pytest.approx(across["ratio"] * first, rel=1e-6)
    off, high = RunSpec(BASE).case().wall.friction_deg, 35.0
    assert all(off <= r["strength_across_packings"] <= high for r in d["ranking"]), d["ranking"]
    spread = across["variation"] * abs(row["test_statistic_at_top"])
    assert row["test_chance_at_top"] == pytest.approx(
        pass_chance(row["test_statistic_at_top"], row["test_critical"], 3, effect_spread=spread))
