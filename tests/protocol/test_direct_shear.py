"""The direct shear protocol (tidem/protocol/direct_shear.py, runner.py) on a tiny soil sample:
what it claims, checked."""
import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from tidem.analysis import snapshot as snapshot_io
from tidem.analysis.fabric import fabric_summary
from tidem.analysis.voronoi import StepDomain, cell_volumes
from tidem.case import CaseError, load_case, parse_case
from tidem.engine import checkpoint as checkpoint_io
from tidem.gap.regions import REGION_LAYERS, region_features, run_profile
from geometry.sample import build_sample
from tidem.protocol.direct_shear import DirectShearTest, curve_summary
from tidem.protocol.runner import CHECKPOINT_VARIABLE, ENSEMBLE_CHECKPOINT, ensemble_pays, run_case

TINY = {
    "name": "tiny",
    "box": {"length": 0.1, "width": 0.1, "height": 0.1},
    "soil": {"radius_min": 0.007, "radius_max": 0.011, "cohesion_kpa": 0.0, "rolling": False},
    "test": {"normal_stresses_kpa": [20.0], "inertial_number": 2e-3, "log_every_strain": 0.005},
}


@pytest.fixture(scope="module")
def tiny_sample():
    case = parse_case(TINY)
    sample = build_sample(case)
    return case, sample, sample.report


def sheared(case, sample, sigma=20e3, tmp_path=None, strain_end=None, snapshots=None):
    if strain_end is not None:
        case = dataclasses.replace(case, test=dataclasses.replace(case.test, shear_strain_end=strain_end))
    test = DirectShearTest(case, sample, sigma)
    consolidation = test.consolidate()
    frame = test.shear(tmp_path / "shear.csv", snapshots=snapshots)
    return test, consolidation, frame


SAVE = checkpoint_io.save


def stop_after_a_checkpoint(monkeypatch, stop=lambda extra: True) -> list:
    """checkpoint_io.save patched to save, then to raise KeyboardInterrupt (as Ctrl-C right
    after it) where stop(extra) holds; returns the list of the extras it saves."""
    saved = []

    def save_then_stop(sim, path, extra=None):
        SAVE(sim, path, extra)
        saved.append(extra)
        if stop(extra):
            raise KeyboardInterrupt

    monkeypatch.setattr(checkpoint_io, "save", save_then_stop)
    return saved


def steps_asked(monkeypatch) -> list:
    """Simulation.run patched to note the steps of each call; returns the list it fills."""
    from tidem.engine import Simulation
    real_run, steps = Simulation.run, []

    def counted_run(sim, n, **kwargs):
        steps.append(n)
        real_run(sim, n, **kwargs)

    monkeypatch.setattr(Simulation, "run", counted_run)
    return steps


def inside_box(test, margin=1e-9):
    """Spheres whose centres lie in the (moved) box: lower half for z < H/2, upper above."""
    sim, box = test.sim, test.box
    x = sim.positions()
    disp = sim.wall_displacements()
    up, low = disp[sim.wall_index("platen"), 0], disp[sim.wall_index("floor"), 0]
    shift = np.where(x[:, 2] >= box.shear_plane, up, low)
    xr = x[:, 0] - shift
    return ((xr > -margin) & (xr < box.length + margin) & (x[:, 1] > 0) & (x[:, 1] < box.width)
            & (x[:, 2] > 0) & (x[:, 2] < sim.wall_displacements()[sim.wall_index("platen"), 2] + box.top))


def test_frictional_shear_reaches_the_end_strain_with_the_servo_holding_the_stress(tiny_sample, tmp_path):
    case, sample, report = tiny_sample
    assert report["spheres"] == len(sample.packing) > 150
    # with a gap between the halves just below the smallest sphere diameter
    case = dataclasses.replace(case, box=dataclasses.replace(case.box, gap=0.9 * 2 * case.soil.radius_min))
    test, consolidation, frame = sheared(case, sample, tmp_path=tmp_path, snapshots=tmp_path / "snapshots")
    s = curve_summary(frame, 20e3)
    assert consolidation["stress_error"] < case.test.consolidation_tolerance
    # a contact's mean overlap over the radius is about sigma d^2 / (kn R) = 4 sigma / E = 2e-3 (kn = E R);
    # the largest contact force of a few hundred contacts lies some 1 + ln(N) ~ 7 times the mean
    assert 2e-3 < consolidation["largest_overlap"] < 4e-2
    assert s["final_shear_strain"] >= 0.25
    # the PI servo: the mean error over the shear within 0.1 %, the worst logged point within 1 %
    # (a proportional servo alone lags the dilation by 1 to 2 %); the worst point is where a
    # contact of this ~200-sphere sample opens under the platen: below 5e-3 on one machine,
    # 6.0e-3 on another (the chaotic packing follows the floating-point code emitted for the CPU)
    assert s["servo_error_mean"] < 1e-3 and s["servo_error_max"] < 1e-2
    # both boxes report the same shear force (the sample's inertia is small)
    assert s["box_force_disagreement_mean"] < 0.03
    # the curve starts near zero (what remains is the imbalance of the lateral pressures on the
    # upper box's x walls after consolidation) and builds up with strain
    assert abs(frame["shear_stress"].iloc[0]) < 0.2 * s["peak_shear_stress"] and s["strain_at_peak"] > 0.005
    # no particle ever leaves the split box
    assert inside_box(test).all()
    written = (tmp_path / "shear.csv").read_text().splitlines()[0].split(",")
    assert written[:7] == ["step", "time", "shear_disp", "shear_strain", "shear_stress", "normal_stress", "normal_disp"]
    # snapshots every 2.5 % of strain, from the start to the end
    snaps = [snapshot_io.read(p) for p in snapshot_io.in_run(tmp_path)]
    strains = np.array([float(snap["shear_strain"]) for snap in snaps])
    np.testing.assert_allclose(strains, np.arange(11) * 0.025, atol=case.test.log_every_strain / 10)
    # after consolidation the contact forces point along the load (vertical, 90 deg from +x); the
    # shear turns them towards the compression direction of the simple shear (135 deg): the median
    # over the shear's snapshots, since one snapshot of this ~200-sphere sample swings by some 20
    # deg (measured: 130-156 deg from 2.5 to 20 % strain, back to 107-116 deg at 22.5-25 %)
    theta = [fabric_summary(s["contact_normal"], s["contact_normal_force"])["theta_f_deg"] for s in snaps]
    assert abs(theta[0] - 90) < 15 and abs(np.median(theta[1:]) - 135) < 20, theta
    # the Voronoi cells of the sheared sample fill the stepped box exactly
    end = StepDomain.of(snaps[-1])
    assert cell_volumes(snaps[-1]["position"], snaps[-1]["radius"], end).sum() == pytest.approx(end.volume, rel=1e-9)
    # each half box carries its soil: at the end the lowest sixth moved with the lower box, the
    # highest with the upper one (tidem/gap/regions.py: displacement ratio 0 and 1), and the
    # layers in between moved more the higher they lie
    layers = region_features(run_profile(tmp_path))
    ratio = np.array([layers[f"region_disp_ratio_{k}"] for k in range(REGION_LAYERS)])
    assert ratio[0] < 0.15 and ratio[-1] > 0.85 and np.all(np.diff(ratio) > -0.05), ratio


def test_frictionless_cohesionless_sample_shears_at_a_much_lower_stress_ratio(tiny_sample, tmp_path):
    case, sample, _ = tiny_sample
    smooth = dataclasses.replace(case, soil=dataclasses.replace(case.soil, friction_deg=0.0),
                                 wall=dataclasses.replace(case.wall, friction_deg=0.0))
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    _, _, rough = sheared(case, sample, tmp_path=tmp_path / "a", strain_end=0.05)
    _, _, slick = sheared(smooth, sample, tmp_path=tmp_path / "b", strain_end=0.05)
    ratio_rough = curve_summary(rough, 20e3)["peak_shear_stress"] / 20e3
    ratio_slick = curve_summary(slick, 20e3)["peak_shear_stress"] / 20e3
    assert ratio_slick < 0.6 * ratio_rough


@pytest.mark.parametrize("data, message", [
    ({"soil": {"radiusmin": 0.01}}, r"unknown key\(s\) \['radiusmin'\] in \[soil\]"),
    ({"test": {"shear_strain_end": 0.9}}, r"\[test\] shear_strain_end = 0.9 is outside the allowed range \[0.001, 0.5\]"),
    ({"soil": {"young_mpa": "40"}}, r"\[soil\] young_mpa must be a number"),
    ({"box": {"length": 0.03}}, r"\[box\] is too small for the particles"),
    ({"test": {"cohesion_stage": "later"}}, r"\[test\] cohesion_stage = 'later' must be one of"),
    ({"tests": {}}, r"unknown section\(s\) \['tests'\]"),
    ({"rock": {"content": 0.3, "sieve_sizes": [0.05, 0.04], "passing_percent": [0, 100]}},
     r"\[rock\] sieve_sizes \[0.05, 0.04\] must increase"),
    ({"rock": {"content": 0.3, "sieve_sizes": [0.01, 0.05], "passing_percent": [0, 100]}},
     r"\[rock\] the smallest block size 0.01 m must be at least 3 x radius_min"),
    ({"box": {"gap": 0.02}}, r"\[box\] gap = 0.02 m must be below the smallest sphere diameter"),
    ({"rock": {"content": 0.7}}, r"\[rock\] content = 0.7 is outside the allowed range \[0.0, 0.6\]"),
    ({"rock": {"content": 0.3, "distribution": "fuller", "size_min": 0.05, "size_max": 0.3}},
     r"\[rock\] the largest block size 0.3 m must be at most half"),
])
def test_bad_cases_are_rejected_naming_the_key(data, message):
    with pytest.raises(CaseError, match=message):
        parse_case(data)


def test_the_embedded_default_case_loads():
    case = load_case()
    assert case.name == "soil-quick" and case.test.normal_stresses_kpa == (13.9, 25.2, 32.0)
    json.dumps(dataclasses.asdict(case))


def test_the_shipped_cases_load():
    from pathlib import Path
    for path in sorted(Path(__file__).parents[2].joinpath("cases").glob("*.toml")):
        case = load_case(path)
        assert case.box.length > 0 and case.test.normal_stresses_kpa


def test_resume_after_an_interruption_reproduces_the_uninterrupted_curve(tiny_sample, tmp_path):
    """The uninterrupted shear continues from its own consolidated state; the interrupted one
    from that state's checkpoint, and is resumed from its own checkpoint by a new test object."""
    case, sample, _ = tiny_sample
    case = dataclasses.replace(case, test=dataclasses.replace(case.test, shear_strain_end=0.03))
    whole = DirectShearTest(case, sample, 20e3)
    whole.consolidate()
    checkpoint_io.save(whole.sim, tmp_path / "consolidated.npz")
    expected = whole.shear(tmp_path / "whole.csv", checkpoint=tmp_path / "whole.npz", checkpoint_every_s=0)

    def interrupt_after_three_rows(message, count=[0]):
        count[0] += 1
        if count[0] == 3:
            raise KeyboardInterrupt

    part = DirectShearTest(case, sample, 20e3)
    checkpoint_io.load(part.sim, tmp_path / "consolidated.npz")
    with pytest.raises(KeyboardInterrupt):
        part.shear(tmp_path / "part.csv", progress=interrupt_after_three_rows, checkpoint=tmp_path / "part.npz",
                   checkpoint_every_s=0)
    # a new test object, as a new process after the crash would build it
    resumed = DirectShearTest(case, sample, 20e3).shear(tmp_path / "part.csv", checkpoint=tmp_path / "part.npz",
                                                        checkpoint_every_s=0)
    assert len(expected) >= 6
    pd.testing.assert_frame_equal(resumed, expected, check_exact=True)
    assert (tmp_path / "part.csv").read_text() == (tmp_path / "whole.csv").read_text()


def test_density_scaling_lengthens_the_step_and_is_reported(tiny_sample):
    case, sample, _ = tiny_sample
    scaled = dataclasses.replace(case, test=dataclasses.replace(case.test, density_scale=100.0))
    plain, heavy = DirectShearTest(case, sample, 20e3), DirectShearTest(scaled, sample, 20e3)
    assert heavy.sim.dt == pytest.approx(10.0 * plain.sim.dt, rel=1e-12)
    assert heavy.shear_speed == plain.shear_speed  # the same real rate, 10 x fewer steps


def test_the_gap_opens_the_box_walls_at_the_shear_plane():
    from tidem.protocol.shear_box import ShearBox
    walls = {w.name: w for w in ShearBox(0.2, 0.2, 0.2, top=0.25, overhang=0.05, gap=0.004).wall_bodies(0, 0.21)}
    assert walls["lower_x0"].vertices[:, 2].max() == pytest.approx(0.098)
    assert walls["upper_x0"].vertices[:, 2].min() == pytest.approx(0.102)
    assert walls["plate_x1"].vertices[:, 2].max() == pytest.approx(0.098)
    assert walls["plate_x0"].vertices[:, 2].min() == pytest.approx(0.102)


def test_normal_stresses_run_as_an_interrupted_and_resumed_ensemble_give_the_separate_runs_curves_bitwise(
        tmp_path, monkeypatch):
    """`tidem run --ensemble` (tidem/engine/ensemble.py): two normal stresses as the members of
    one simulation, each consolidating, bonding and shearing to its own schedule (cohesion and
    rolling moments on), checkpointed after every run of the ensemble. Stopped (as by Ctrl-C)
    right after the checkpoint at which one member still consolidates and the other shears,
    resumed (asked for one simulation per stress, which the ensemble's checkpoint overrides),
    stopped again right after the resumed run's first checkpoint, where both shear and one is
    inside a log interval, and resumed again: the run continues each member where it was saved,
    runs exactly the steps left, and writes the shear.csv of the runs one after the other byte
    for byte and the same results; its checkpoint is gone once it is done. (Members of
    different time steps with clumps: tests/engine/test_ensemble.py, among the slow tests.)"""
    soil = {**TINY["soil"], "cohesion_kpa": 5.0, "rolling": True}
    # 12 kPa consolidates in one chunk of 1,000 steps, 30 kPa in two
    case = parse_case({**TINY, "soil": soil, "test": {**TINY["test"], "normal_stresses_kpa": [12.0, 30.0],
                                                      "shear_strain_end": 0.06, "consolidation_tolerance": 3e-4}})
    alone = run_case(case, tmp_path / "alone", quiet=True, ensemble=False)
    monkeypatch.setenv(CHECKPOINT_VARIABLE, "0")  # a checkpoint at every check

    def phases(extra):  # what the running members of a saved ensemble do
        return {next(key for key in member if key != "remaining") for member in extra["members"] if member}

    out = tmp_path / "ensemble"
    saved = stop_after_a_checkpoint(monkeypatch, lambda extra: phases(extra) == {"shear", "consolidation"})
    with pytest.raises(KeyboardInterrupt):
        run_case(case, out, quiet=True, ensemble=True)
    assert saved[-1]["normal_stresses_kpa"] == [12.0, 30.0]
    assert [sorted(member) for member in saved[-1]["members"]] == [["remaining", "shear"],
                                                                   ["consolidation", "remaining"]]
    saved = stop_after_a_checkpoint(monkeypatch, lambda extra: phases(extra) == {"shear"})
    with pytest.raises(KeyboardInterrupt):
        run_case(case, out, quiet=True, resume=True, ensemble=False)
    logs = [pd.read_csv(tmp_path / "alone" / sigma / "shear.csv") for sigma in ("sigma_12", "sigma_30")]
    intervals = [int(log["step"][1] - log["step"][0]) for log in logs]
    assert any(member["remaining"] < interval for member, interval in zip(saved[-1]["members"], intervals))
    with np.load(out / ENSEMBLE_CHECKPOINT) as state:
        steps_saved = int(state["clock"][0])
    monkeypatch.setattr(checkpoint_io, "save", SAVE)
    steps_run = steps_asked(monkeypatch)
    resumed = run_case(case, out, quiet=True, resume=True, ensemble=False)  # the checkpoint decides
    assert resumed["ensemble"] and not alone["ensemble"] and 0 < steps_saved
    assert alone["tests"][0]["steps"] != alone["tests"][1]["steps"]  # their own schedules
    assert sum(steps_run) == max(test["steps"] for test in alone["tests"]) - steps_saved  # from the checkpoint on
    for sigma in ("sigma_12", "sigma_30"):
        assert (out / sigma / "shear.csv").read_bytes() == (tmp_path / "alone" / sigma / "shear.csv").read_bytes()
    for one, member in zip(alone["tests"], resumed["tests"]):
        del one["wall_seconds_this_process"], member["wall_seconds_this_process"]
        assert member == one
    assert resumed["envelope"] == alone["envelope"]
    assert not (out / ENSEMBLE_CHECKPOINT).exists()


def test_a_run_stopped_in_its_consolidation_resumes_from_the_consolidations_checkpoint_to_the_same_curve(
        tiny_sample, tmp_path, monkeypatch):
    """One simulation per stress: the consolidation saves its checkpoint (sigma_<kPa>/checkpoint.npz)
    after each check that does not end it; a run stopped (as by Ctrl-C) right after the first
    resumes with --resume from it, not from the start, and writes the uninterrupted run's
    consolidation.json and shear.csv byte for byte and its result; no checkpoint is left."""
    case = parse_case({**TINY, "test": {**TINY["test"], "shear_strain_end": 0.02, "unbalanced_force_max": 0.01}})
    whole = run_case(case, tmp_path / "whole", quiet=True, ensemble=False)  # consolidated in 2 chunks
    monkeypatch.setenv(CHECKPOINT_VARIABLE, "0")  # a checkpoint at every check
    saved = stop_after_a_checkpoint(monkeypatch)
    out = tmp_path / "stopped"
    with pytest.raises(KeyboardInterrupt):
        run_case(case, out, quiet=True, ensemble=False)
    assert "consolidation" in saved[0] and not (out / "sigma_20" / "consolidation.json").exists()
    with np.load(out / "sigma_20" / "checkpoint.npz") as state:
        steps_saved = int(state["clock"][0])
    monkeypatch.setattr(checkpoint_io, "save", SAVE)
    steps_run = steps_asked(monkeypatch)
    resumed = run_case(case, out, quiet=True, resume=True)
    assert 0 < steps_saved < whole["tests"][0]["consolidation"]["steps"]
    assert sum(steps_run) == whole["tests"][0]["steps"] - steps_saved  # from the checkpoint on
    for name in ("consolidation.json", "shear.csv"):
        assert (out / "sigma_20" / name).read_bytes() == (tmp_path / "whole" / "sigma_20" / name).read_bytes()
    del whole["tests"][0]["wall_seconds_this_process"], resumed["tests"][0]["wall_seconds_this_process"]
    assert resumed["tests"] == whole["tests"] and not (out / "sigma_20" / "checkpoint.npz").exists()


def test_a_run_of_small_samples_is_an_ensemble_unless_it_has_one_stress():
    assert ensemble_pays(586, 3)  # the embedded quick case
    assert not ensemble_pays(586, 1)
    assert not ensemble_pays(4_000, 3)  # 12,000 spheres: compiling is a small share of the run


@pytest.mark.parametrize("ensemble", [False, True])
def test_a_normal_stress_that_goes_unstable_is_named_and_what_was_written_stays(tmp_path, monkeypatch, ensemble):
    """A NaN put into one sphere of the 30 kPa test once its shear has logged two rows (as a
    time step too large for the stiffness would make one) stops `run_case` with InstabilityError
    naming that stress (and in an ensemble its member); what was written stays readable: the
    12 kPa test's files, the 30 kPa test's consolidation and its log up to the NaN, and no
    result for it (nor the run's summary.json)."""
    from tidem.engine import InstabilityError, Simulation
    case = parse_case({**TINY, "test": {**TINY["test"], "normal_stresses_kpa": [12.0, 30.0],
                                        "shear_strain_end": 0.02}})
    out = tmp_path / "run"
    log = out / "sigma_30" / "shear.csv"
    real_run = Simulation.run

    def run_with_a_nan(sim, steps, **kwargs):
        if log.exists() and len(pd.read_csv(log)) >= 3:
            sim.set_velocity([sim.members[-1].first], [[np.nan, 0.0, 0.0]])
        real_run(sim, steps, **kwargs)

    monkeypatch.setattr(Simulation, "run", run_with_a_nan)
    with pytest.raises(InstabilityError) as stopped:
        run_case(case, out, quiet=True, ensemble=ensemble)
    message = str(stopped.value)
    if ensemble:
        assert message.startswith("sigma 30 kPa, run as ensemble members [1]: ensemble member 1:"), message
        assert stopped.value.members == [1]
    else:
        assert message.startswith("sigma 30 kPa: the state became NaN or infinite at step "), message
        assert stopped.value.members == [0]
        assert json.loads((out / "sigma_12" / "result.json").read_text())["peak_shear_stress"] > 0
    assert len(pd.read_csv(out / "sigma_12" / "shear.csv")) >= 2  # its start and at least one row
    assert json.loads((out / "sigma_30" / "consolidation.json").read_text())
    logged = pd.read_csv(log)
    assert len(logged) >= 3 and np.isfinite(logged.to_numpy(dtype=float)).all()
    assert not (out / "sigma_30" / "result.json").exists() and not (out / "summary.json").exists()


def test_a_bad_checkpoint_interval_is_named_before_anything_is_written(tmp_path, monkeypatch):
    monkeypatch.setenv(CHECKPOINT_VARIABLE, "soon")
    with pytest.raises(ValueError, match="TIDEM_CHECKPOINT_EVERY_S = 'soon': a number of seconds from 0 up"):
        run_case(parse_case(TINY), tmp_path / "out", quiet=True)
    assert not (tmp_path / "out").exists()
