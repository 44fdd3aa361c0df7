"""Repeated specimens (tidem/protocol/repeated.py, `run --seeds N`) and measured curves in a run's
report (`run --observed`): each seed's run is the plain run of that seed, bitwise; the
statistics are the sample mean and standard deviation; the envelope's interval is Student's
t over the seeds' envelopes; a run compared with curves it made itself differs by exactly
what the statistics say."""
import json
import math

import numpy as np
import pytest
from scipy import stats

from tidem.case import CaseError, parse_case
from tidem.lab.observed import observed_from_run, read_observed
from tidem.protocol.pipeline import report_stages
from tidem.protocol.runner import run_case
from tidem.protocol.repeated import run_seeds, seed_specs, seeds_envelope
from tidem.report.seeds import seeds_report

TINY = {
    "name": "tiny-seeds",
    "box": {"length": 0.1, "width": 0.1, "height": 0.1},
    "soil": {"radius_min": 0.007, "radius_max": 0.011, "cohesion_kpa": 0.0, "rolling": False},
    "test": {"normal_stresses_kpa": [10.0, 20.0], "inertial_number": 2e-3, "shear_strain_end": 0.03,
             "log_every_strain": 0.0025, "snapshot_every_strain": 0.015, "seed": 4},
}


@pytest.fixture(scope="module")
def seeds_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("seeds")
    summary = run_seeds(TINY, out, 2, jobs=2, render=False)
    return out, summary


@pytest.mark.slow  # the seeds' sweep of two tiny runs with their analyses and report: about 3 min here
def test_each_seed_is_the_plain_run_of_that_seed_bitwise(seeds_run, tmp_path):
    out, summary = seeds_run
    assert summary["seeds"] == [4, 5] and [r["run_dir"] for r in summary["runs"]] == ["seed_4", "seed_5"]
    case = parse_case({**TINY, "test": {**TINY["test"], "seed": 5}})
    run_case(case, tmp_path / "plain", [20.0], quiet=True)
    plain = (tmp_path / "plain" / "sigma_20" / "shear.csv").read_bytes()
    assert (out / "seed_5" / "sigma_20" / "shear.csv").read_bytes() == plain


@pytest.mark.slow  # the seeds' sweep of two tiny runs with their analyses and report: about 3 min here
def test_the_statistics_are_the_seeds_mean_and_sample_standard_deviation(seeds_run):
    out, summary = seeds_run
    for i, test in enumerate(summary["tests"]):
        for key in ("peak_shear_stress", "residual_shear_stress", "max_dilation", "strain_at_peak"):
            values = [run["tests"][i][key] for run in summary["runs"]]
            assert test[key] == test[f"{key}_mean"] == pytest.approx(np.mean(values), rel=1e-12)
            assert test[f"{key}_std"] == pytest.approx(np.std(values, ddof=1), rel=1e-12)
        assert test["analysis"]["rotation_zone_width_of"] == 2
    table = (out / "seeds.csv").read_text().splitlines()
    assert len(table) == 1 + 2 * 2
    text = (out / "report.html").read_text()
    assert "mean +- sample standard deviation" in text and text.count("data:image/png;base64") == 2


def test_the_envelopes_interval_is_students_t_over_the_seeds_envelopes():
    sigma = np.array([10e3, 20e3, 40e3])
    cohesions, slopes = np.array([1e3, 2e3, 4e3, 3e3]), np.array([0.6, 0.7, 0.5, 0.8])
    peaks = [c + s * sigma for c, s in zip(cohesions, slopes)]  # each seed exactly on its own line
    env = seeds_envelope(sigma, peaks)
    assert env["cohesion"] == pytest.approx(cohesions.mean(), rel=1e-9)
    assert math.tan(math.radians(env["friction_deg"])) == pytest.approx(slopes.mean(), rel=1e-9)
    half = stats.t.ppf(0.975, 3) / 2.0  # t(0.975, N - 1) / sqrt(N), N = 4
    assert env["cohesion_ci95"] == pytest.approx([cohesions.mean() - half * cohesions.std(ddof=1),
                                                  cohesions.mean() + half * cohesions.std(ddof=1)], rel=1e-9)
    low = math.degrees(math.atan(slopes.mean() - half * slopes.std(ddof=1)))
    assert env["friction_deg_ci95"][0] == pytest.approx(low, rel=1e-9)


@pytest.mark.slow  # the seeds' sweep of two tiny runs with their analyses and report: about 3 min here
def test_observed_curves_compare_in_units_of_the_seeds_scatter(seeds_run, tmp_path):
    out, _ = seeds_run
    index = observed_from_run(out / "seed_4", tmp_path / "observed" / "observed.toml")  # no noise
    observed = read_observed(index)
    # a single run against its own curves: no difference, and no scatter to scale it by
    single = report_stages(out / "seed_4", render=False, observed=observed)["observed"]
    assert single and all(r["difference"] == 0.0 and r["z"] is None for r in single)
    # two seeds against seed 4's curves: model - observed = (x5 - x4) / 2 and the sample
    # deviation of two values is |x5 - x4| / sqrt(2), so every z is +-1/sqrt(2)
    seeds_report(out, observed)
    rows = json.loads((out / "summary.json").read_text())["observed"]
    assert {r["quantity"] for r in rows} >= {"peak", "residual", "max_dilation", "cohesion", "friction_deg"}
    assert sum(r["z"] is not None for r in rows) >= 5
    for row in rows:  # (equal seeds: no deviation, no difference)
        assert row["difference"] == 0.0 if row["z"] is None else abs(row["z"]) == pytest.approx(1 / math.sqrt(2))
    text = (out / "report.html").read_text()
    assert "Model against the observed curves" in text


def test_bad_seed_counts_and_a_given_packing_are_refused(tmp_path):
    for count in (0, 1, 1001):
        with pytest.raises(ValueError, match=r"--seeds .* must be in \[2, 1000\]"):
            seed_specs(TINY, count)
    packing = tmp_path / "p.txt"
    packing.write_text("0.05 0.05 0.01 0.008\n")
    with pytest.raises(ValueError, match="has no other seeds"):
        seed_specs({**TINY, "sample": {"file": str(packing)}}, 2)
    with pytest.raises(CaseError, match="observed normal stresses"):
        from tidem.lab.observed import Observed, compared_to_observed
        compared_to_observed([{10.0: None}], Observed({99.0: None}, 0.1, 0.1))
