"""The validation's twins and its scoring (tidem/gap/validate.py): the unregistered twins are
valid changes of the case outside the registry's keys, and a twin is scored right or wrong
as the module states."""
import json

import numpy as np
import pandas as pd

import pytest

from tidem.case import case_data
from tidem.gap.diagnose import NO_GAP, UNEXPLAINED
from tidem.gap.effects import effects_for
from tidem.gap.probes import (COARSER, DENSEST_PREPARATION_DEG, FINER, LOOSER, UNREGISTERED, probe_signature,
                               probes_for, unregistered_changes, unregistered_twins)
from tidem.gap.validate import NULL, POWER_MARGIN, first_in_part_when_absent, power_twins, scored
from tidem.gap.which import fit_strength
from tidem.sweep.spec import RunSpec


def test_the_probes_and_the_unregistered_twins_change_the_case_outside_the_registry():
    data = case_data(None)
    case = RunSpec(data).case()
    probes, twins = unregistered_changes(case), unregistered_twins(case)
    assert len(probes) == 3 and len(twins) == 3
    registered_keys = {key for effect in effects_for(case, None).values()
                       for key in effect.overrides(effect.span(case)[1])}
    settings = {f"{label} {k}": o for label, probe in probes.items() for k, o in enumerate(probe.settings())}
    for label, overrides in {**settings, **twins}.items():
        changed = RunSpec(data, overrides).case()  # valid within the case's ranges
        assert not set(overrides) & registered_keys, label
        assert changed != case
    # the twins are not the probes' changes, but for the denser sample: the density probe's denser side
    shared = set(map(json.dumps, settings.values())) & set(map(json.dumps, twins.values()))
    assert shared == {json.dumps({"soil.preparation_friction_deg": DENSEST_PREPARATION_DEG})}
    grading = next(p for label, p in probes.items() if label.startswith("grading"))
    assert grading.change["soil.radius_max"] == case.soil.radius_max * COARSER and grading.opposite is None
    density = next(p for label, p in probes.items() if label.startswith("void_ratio"))
    assert density.change["soil.void_ratio"] == case.soil.void_ratio + LOOSER
    # the denser side is simulated (the densest deposition), not mirrored
    assert density.opposite == {"soil.preparation_friction_deg": DENSEST_PREPARATION_DEG}
    finer = next(o for label, o in twins.items() if label.startswith("finer"))
    assert finer["soil.radius_min"] == case.soil.radius_min * FINER


def test_a_case_deposited_without_friction_has_its_density_probe_mirrored_and_no_denser_twin():
    case = RunSpec(case_data(None), {"soil.preparation_friction_deg": 0.0}).case()
    assert unregistered_changes(case)[f"void_ratio {UNREGISTERED}"].opposite is None
    assert not any(label.startswith("denser") for label in unregistered_twins(case))


def _diagnosis(verdict, gap=3.0, peak_shares=None, acts_on="peak"):
    return {"verdict": verdict, "ranking": [{"effect": "cohesion", "strength": 30.0}], "significance_threshold": 2.0,
            "gap_calibration": gap, "gap_before": 2.0, "gap_after": 1.0, "shrinkage": 0.5,
            "acts_on": {"cohesion": {"part": acts_on}, "wall_friction": {"part": "dilation"}},
            "by_part": [{"part": "peak", "sigma_kpa": None, "features": 4, "gap_index": 3.0,
                         "explained": peak_shares or {"cohesion": 0.8}},
                        {"part": "peak", "sigma_kpa": 20.0, "features": 2, "gap_index": 2.5,
                         "explained": {"cohesion": 0.7}}]}


def test_a_twin_is_scored_by_its_verdict():
    registered = ["cohesion", "wall_friction"]
    effect = {"effect": "cohesion", "strength": 20.0, "range": [0.0, 60.0]}
    row = scored("cohesion", effect, _diagnosis("cohesion"), registered, False)
    assert row["correct"] and row["strength_error_of_range"] == 10.0 / 60.0
    # the gap by part over all normal stresses is kept, the per-stress rows left to the diagnosis
    assert row["by_part"] == {"peak": {"gap_index": 3.0, "explained": {"cohesion": 0.8}}}
    assert not scored("cohesion", effect, _diagnosis(NO_GAP), registered, False)["correct"]
    # ranked first: the top of the ranking of a significant gap (confirm 0 names no effect)
    assert scored("cohesion", effect, _diagnosis(UNEXPLAINED), registered, False)["ranked_first"] == "cohesion"
    assert scored("cohesion", effect, _diagnosis(NO_GAP, gap=1.5), registered, False)["ranked_first"] is None
    assert scored(NULL, {"effect": NULL}, _diagnosis(NO_GAP), registered, False)["correct"]
    assert not scored(NULL, {"effect": NULL}, _diagnosis("cohesion"), registered, False)["correct"]
    other = {"effect": "grading (not registered)"}
    for verdict, right in ((UNEXPLAINED, True), (NO_GAP, True), ("cohesion", False),
                           ("wall_friction + cohesion", False)):
        row = scored("grading (not registered)", other, _diagnosis(verdict), registered, True)
        assert row["correct"] is right and row["expected"] == UNEXPLAINED and row["strength_error_of_range"] is None


def test_a_registered_twin_is_first_in_its_part_only_where_its_effect_explains_the_most_of_a_real_gap():
    registered = ["cohesion", "wall_friction"]
    effect = {"effect": "cohesion", "strength": 20.0, "range": [0.0, 60.0]}
    row = scored("cohesion", effect, _diagnosis(NO_GAP, peak_shares={"cohesion": 0.3, "wall_friction": 0.1}),
                 registered, False)
    assert row["acts_on"] == "peak" and row["ranked_first_in_part"] and not row["correct"]
    assert row["effects_first_in_their_part"] == ["cohesion"]  # wall friction has no part in this diagnosis
    beaten = _diagnosis(UNEXPLAINED, peak_shares={"cohesion": 0.3, "wall_friction": 0.5})
    assert scored("cohesion", effect, beaten, registered, False)["ranked_first_in_part"] is False
    # the part it acts on holds no gap above the scatter (the shares are None there): not first
    no_gap = _diagnosis(UNEXPLAINED, peak_shares={"cohesion": None, "wall_friction": None})
    assert scored("cohesion", effect, no_gap, registered, False)["ranked_first_in_part"] is False
    assert scored("cohesion", effect, _diagnosis(UNEXPLAINED, acts_on="dilation"), registered,
                  False)["ranked_first_in_part"] is False  # no dilation row at all
    null = scored(NULL, {"effect": NULL}, _diagnosis(NO_GAP), registered, False)
    assert null["ranked_first_in_part"] is None and null["effects_first_in_their_part"] == ["cohesion"]


def test_the_chance_of_coming_out_first_in_ones_part_is_counted_on_the_twins_without_the_effect():
    rows = [{"twin": "cohesion", "effects_first_in_their_part": ["cohesion", "wall_friction"]},
            {"twin": "wall_friction", "effects_first_in_their_part": ["wall_friction"]},
            {"twin": NULL, "effects_first_in_their_part": ["wall_friction"]},
            {"twin": "grading (not registered)", "effects_first_in_their_part": ["cohesion"]}]
    chance = first_in_part_when_absent(rows, ["cohesion", "wall_friction"])
    # cohesion: first on 1 of the 3 twins without it; wall friction: on 2 of its 3; pooled 3 of 6
    assert chance["per_effect"] == {"cohesion": pytest.approx(1 / 3), "wall_friction": pytest.approx(2 / 3)}
    assert chance["all"] == 0.5


def test_power_check_twins_sit_just_above_each_detectable_strength():
    case = RunSpec(case_data(None)).case()
    effects = effects_for(case, ["cohesion", "wall_friction", "box_gap"])
    spans = {n: e.span(case) for n, e in effects.items()}
    near_top = spans["box_gap"][0] + 0.9 * (spans["box_gap"][1] - spans["box_gap"][0])
    power = {"cohesion": {"detectable_strength": 10.0}, "wall_friction": {"detectable_strength": None},
             "box_gap": {"detectable_strength": near_top}}
    twins = {name: (truth, overrides) for name, truth, overrides in power_twins(effects, case, power)}
    assert set(twins) == {"cohesion", "box_gap"}  # wall friction: not detectable within its range
    off = spans["cohesion"][0]
    assert twins["cohesion"][0]["strength"] == off + POWER_MARGIN * (10.0 - off)
    assert twins["cohesion"][1] == effects["cohesion"].overrides(twins["cohesion"][0]["strength"])
    assert twins["box_gap"][0]["strength"] == spans["box_gap"][1]  # 1.2 x would pass the range's top


def test_a_probe_the_box_cannot_hold_or_that_sets_a_fitted_key_is_left_out_with_its_reason():
    from tests.gap.test_diagnose import BASE
    changes, left_out = probes_for(BASE, {}, {"soil.young_mpa"})
    assert list(changes) == [f"void_ratio {UNREGISTERED}"]
    assert "too small for the particles" in left_out[f"grading {UNREGISTERED}"]
    assert "fitted or stated already" in left_out[f"grain_stiffness {UNREGISTERED}"]


def test_a_probe_is_fitted_either_way_so_its_mirror_image_explains_the_opposite_change():
    base, softer = {"peak@10": 30e3, "stiffness@10": 5e6}, {"peak@10": 27e3, "stiffness@10": 2e6}
    signature = probe_signature([base], [softer])
    stiffer_gap = {"peak@10": 1.5e3, "stiffness@10": 1.5e6}   # half the change, the other way
    fit = fit_strength(signature, stiffer_gap, {"peak@10": 300.0, "stiffness@10": 1e5})
    assert signature.strengths == [-1.0, 0.0, 1.0] and fit["strength"] == pytest.approx(-0.5, abs=0.01)
    assert fit["explained_fraction"] == pytest.approx(1.0, abs=1e-3)


def test_a_probe_with_a_simulated_opposite_fits_a_change_the_mirror_image_would_miss():
    base = {"peak@10": 30e3, "stiffness@10": 5e6}
    looser, denser = {"peak@10": 27e3, "stiffness@10": 4e6}, {"peak@10": 36e3, "stiffness@10": 5.2e6}
    scale = {"peak@10": 300.0, "stiffness@10": 1e5}
    gap = {"peak@10": 3e3, "stiffness@10": 0.1e6}  # half the denser change: not the looser one reversed
    two_sided = fit_strength(probe_signature([base], [looser], [denser]), gap, scale)
    mirrored = fit_strength(probe_signature([base], [looser]), gap, scale)
    assert two_sided["strength"] == pytest.approx(-0.5, abs=0.01)
    assert two_sided["explained_fraction"] == pytest.approx(1.0, abs=1e-3)
    assert mirrored["explained_fraction"] < 0.5


def test_a_probe_that_redraws_the_packing_is_averaged_over_the_seeds_and_explains_its_own_change():
    """Each seed's probe run is a new packing: its features are the change plus a packing's
    scatter, independent of that seed's base run. The twin is the same change on another
    packing. Averaged over 8 seeds the signature's squared error falls 8-fold and it explains more
    of the twin than one seed's signature does, over 200 draws."""
    rng = np.random.default_rng(3)
    keys = [f"f{k}" for k in range(12)]
    change = dict(zip(keys, rng.normal(0.0, 3.0, len(keys))))   # in scatter units
    scale = dict.fromkeys(keys, 1.0)

    def packing(shift=0.0):
        return {k: shift * change[k] + rng.normal() for k in keys}

    errors, explained = {1: [], 8: []}, {1: [], 8: []}
    for _ in range(200):
        base, probed = [packing() for _ in range(8)], [packing(1.0) for _ in range(8)]
        twin = {k: change[k] + rng.normal() for k in keys}       # against the seeds' mean, ~0
        for n in (1, 8):
            signature = probe_signature(base[:n], probed[:n])
            errors[n].append(np.mean([(signature.changes[-1][k] - change[k]) ** 2 for k in keys]))
            explained[n].append(fit_strength(signature, twin, scale)["explained_fraction"])
    # a paired difference of two packings: variance 2 per feature; of two means of 8: 2 / 8
    assert np.mean(errors[1]) == pytest.approx(2.0, rel=0.15)
    assert np.mean(errors[8]) == pytest.approx(2.0 / 8, rel=0.15)
    assert np.mean(explained[8]) > np.mean(explained[1]) + 0.05


def test_a_twin_read_back_from_the_run_cache_states_its_specimens_only_when_asked(tmp_path):
    """A twin run found in the cache (a finished record) gives the observed curves; with
    `state` each curve also states the void ratio and height the run's sample reached, which
    the diagnosis then builds the model's samples to."""
    from tidem.gap.twin import tidem_twin, twin_spec
    from tidem.lab.observed import read_observed
    spec = twin_spec(case_data(None), {}, 1000)
    run = tmp_path / "runs" / spec.key() / "run"
    (run / "sigma_13.9").mkdir(parents=True)
    (run.parent / "record.json").write_text(json.dumps({"key": spec.key(), "status": "done"}))
    (run / "case.json").write_text(json.dumps({"box": {"length": 0.2, "width": 0.2}}))
    (run / "summary.json").write_text(json.dumps({"sample": {"void_ratio": 0.731, "sample_height": 0.1987}}))
    strain = np.linspace(0.0, 0.25, 11)
    pd.DataFrame({"shear_strain": strain, "shear_stress": 3e4 * np.tanh(20 * strain),
                  "normal_disp": 1e-4 * strain}).to_csv(run / "sigma_13.9" / "shear.csv", index=False)
    stated = read_observed(tidem_twin(spec, tmp_path / "runs", tmp_path / "stated", {"effect": NULL}, 0.0,
                                      state=True))
    assert stated.specimens == {13.9: {"void_ratio": 0.731, "height": 0.1987}}
    assert np.allclose(stated.curves[13.9]["shear_stress"], 3e4 * np.tanh(20 * strain))
    plain = read_observed(tidem_twin(spec, tmp_path / "runs", tmp_path / "plain", {"effect": NULL}, 0.0))
    assert plain.specimens == {} and json.loads((tmp_path / "plain" / "truth.json").read_text())["effect"] == NULL


def test_a_validation_cut_short_keeps_the_twins_it_diagnosed(tmp_path, monkeypatch):
    """The report is rewritten after each twin: when the third twin's diagnosis fails (a run
    killed, the machine's time spent), validation.json holds the two diagnosed, marked
    incomplete; a whole validation is marked complete. The twins' runs and diagnoses are
    stood in for (their own tests are tests/gap/test_diagnose.py)."""
    import tidem.gap.validate as validation
    failing = {"twin": 3, "seen": 0}  # the diagnosis of the third twin fails, then none

    def diagnosed(*args, **kwargs):
        failing["seen"] += 1
        if failing["seen"] == failing["twin"]:
            raise RuntimeError("the run was killed")
        return {**_diagnosis(UNEXPLAINED), "power": {"cohesion": {}}}
    monkeypatch.setattr(validation, "run_sweep", lambda *args, **kwargs: [])
    monkeypatch.setattr(validation, "tidem_twin", lambda spec, cache, folder, *args: folder / "observed.toml")
    monkeypatch.setattr(validation, "diagnose", diagnosed)
    with pytest.raises(RuntimeError, match="killed"):
        validation.validate(case_data(None), tmp_path / "cut", ["cohesion", "wall_friction"])
    failing["twin"] = None
    cut = json.loads((tmp_path / "cut" / "validation.json").read_text())
    assert not cut["complete"] and cut["twins_diagnosed"] == 2 and cut["twins_planned"] == 2 + 1 + 3
    assert [r["twin"] for r in cut["twins"]] == ["cohesion", "wall_friction"]
    assert sum(map(sum, cut["confusion"]["counts"])) == 2
    whole = validation.validate(case_data(None), tmp_path / "whole", ["cohesion", "wall_friction"])
    assert whole["complete"] and whole["twins_diagnosed"] == whole["twins_planned"] == len(whole["twins"])
    assert (tmp_path / "whole" / "confusion.png").exists() and not (tmp_path / "cut" / "confusion.png").exists()


def test_a_validation_of_some_twins_gives_them_the_folders_noise_and_strengths_of_the_whole_one(tmp_path, monkeypatch):
    """`only` makes and diagnoses the named twins alone, each in the folder, with the noise
    seed and the hidden strength it has in the whole validation (so a whole run on the same
    OUT finds them); an unknown name is refused, with the names allowed, before any run."""
    import tidem.gap.validate as validation
    seen = []

    def diagnosed(data, index, folder, *args, **kwargs):
        seen.append(folder.name)
        return {**_diagnosis(NO_GAP), "power": {"cohesion": {}}}
    made = {}
    monkeypatch.setattr(validation, "run_sweep", lambda specs, *args, **kwargs: made.update(count=len(specs)))
    monkeypatch.setattr(validation, "tidem_twin",
                        lambda spec, cache, folder, truth, noise, noise_seed, *args: seen.append(noise_seed) or folder)
    monkeypatch.setattr(validation, "diagnose", diagnosed)
    with pytest.raises(ValueError, match="--twins rough_walls: each one of cohesion, wall_friction, none, softer_grains"):
        validation.validate(case_data(None), tmp_path / "bad", ["cohesion", "wall_friction"], only=["rough_walls"])
    assert not (tmp_path / "bad" / "runs").exists() and made == {}
    some = validation.validate(case_data(None), tmp_path / "some", ["cohesion", "wall_friction"],
                               only=["none", "wall_friction"])
    assert made["count"] == 2
    whole = validation.validate(case_data(None), tmp_path / "whole", ["cohesion", "wall_friction"])
    assert made["count"] == len(whole["twins"]) == 6 and seen[:4] == [1, "twin_1_wall_friction", 2, "twin_2_none"]
    assert [r["twin"] for r in some["twins"]] == ["wall_friction", NULL] and some["twins_planned"] == 2
    assert some["only"] == ["wall_friction", NULL] and whole["only"] is None
    assert some["twins"][0]["true_strength"] == whole["twins"][1]["true_strength"]


def test_the_command_line_summarises_a_validation_of_the_null_twin_alone(tmp_path, monkeypatch, capsys):
    """With no registered effect's twin there is no shrinkage or ranking to report: the summary
    says so instead of failing after the twins' long runs."""
    import tidem.gap.validate as validation
    from tidem.cli import main
    monkeypatch.setattr(validation, "run_sweep", lambda *args, **kwargs: [])
    monkeypatch.setattr(validation, "tidem_twin", lambda spec, cache, folder, *args: folder / "observed.toml")
    monkeypatch.setattr(validation, "diagnose", lambda *args, **kwargs: {**_diagnosis(NO_GAP), "power": {}})
    assert main(["gap", "validate", "--effects", "cohesion", "--twins", "none", "--out", str(tmp_path)]) == 0
    assert "accuracy 100 %, median held-out shrinkage -," in capsys.readouterr().out
