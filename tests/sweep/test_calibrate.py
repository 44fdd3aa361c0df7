"""Calibration (tidem/sweep/calibrate.py): the loss, the observed-data reader, and a twin
calibration that recovers a known friction angle."""
import numpy as np
import pandas as pd
import pytest

from tidem.case import CaseError
from tidem.lab.observed import observed_from_run, read_observed
from tidem.sweep.calibrate import calibrate, curve_residuals, parse_bounds
from tidem.sweep.executor import run_sweep
from tidem.sweep.spec import RunSpec

from tests.sweep.test_executor import TINY


def test_identical_curves_have_zero_residuals_and_a_shift_shows_in_them():
    strain = np.linspace(0, 0.1, 21)
    frame = pd.DataFrame({"shear_strain": strain, "shear_stress": 1e4 * np.tanh(strain / 0.02),
                          "normal_disp": 1e-3 * strain})
    assert np.all(curve_residuals(frame, frame) == 0)
    shifted = frame.assign(shear_stress=frame["shear_stress"] * 1.1)
    r = curve_residuals(shifted, frame)
    # 10 % of each stress over the peak, weighted by 1 / sqrt(21); the displacement part is zero
    np.testing.assert_allclose(r[:21], 0.1 * frame["shear_stress"] / frame["shear_stress"].max() / np.sqrt(21))
    assert np.all(r[21:] == 0)


def test_a_run_that_stops_short_gives_as_many_residuals_at_a_fixed_reach():
    strain = np.linspace(0, 0.1, 21)
    observed = pd.DataFrame({"shear_strain": strain, "shear_stress": 1e4 * np.tanh(strain / 0.02)})
    short = observed.iloc[:-1]  # half a log step short of the end strain
    assert len(curve_residuals(short, observed)) == 20  # as far as the model goes
    r = curve_residuals(short, observed, reach=0.1)
    assert len(r) == 21 and r[-1] == pytest.approx((short["shear_stress"].iloc[-1] - observed["shear_stress"].iloc[-1])
                                                   / observed["shear_stress"].max() / np.sqrt(21))


def test_bounds_are_parsed_and_checked():
    assert parse_bounds(["soil.friction_deg=10:30", "soil.cohesion_kpa=0:5"]) == {
        "soil.friction_deg": (10.0, 30.0), "soil.cohesion_kpa": (0.0, 5.0)}
    with pytest.raises(CaseError, match="lo < hi"):
        parse_bounds(["soil.friction_deg=30:10"])


@pytest.mark.slow
def test_a_twin_calibration_recovers_the_friction_angle(tmp_path):
    """Twin data: tidem at friction 24 deg (two normal stresses) with 2 % noise; the fit on
    20 kPa starts at 15 deg within 10:40 and must land within 2 deg of 24; 40 kPa is held
    out and predicted within 10 % of its peak."""
    true = RunSpec(TINY, {"soil.friction_deg": 24.0, "test.shear_strain_end": 0.05}, (20.0, 40.0))
    run_sweep([true], tmp_path / "truth", jobs=1)
    index = observed_from_run(tmp_path / "truth" / true.key() / "run", tmp_path / "observed" / "observed.toml",
                              noise=0.02)
    assert sorted(read_observed(index).curves) == [20.0, 40.0]
    data = {**TINY, "test": {**TINY["test"], "shear_strain_end": 0.05}}
    report = calibrate(data, index, {"soil.friction_deg": (10.0, 40.0)}, tmp_path / "fit", holdout_kpa=[40.0],
                       jobs=2, max_evaluations=6, start={"soil.friction_deg": 15.0})
    fitted = report["parameters"]["soil.friction_deg"]
    assert abs(fitted["value"] - 24.0) < 2.0
    assert abs(report["holdout"]["40"]["peak_relative_error"]) < 0.10


def test_a_value_at_a_bound_is_flagged_and_a_value_inside_is_not():
    from tidem.sweep.calibrate import at_bound
    assert at_bound(10.0, (10.0, 40.0)) == "low" and at_bound(39.99, (10.0, 40.0)) == "high"
    assert at_bound(25.0, (10.0, 40.0)) is None


def test_a_fit_at_its_bound_has_no_error_bar_and_the_fitted_case_runs_as_a_case(tmp_path):
    """Observed curves (two specimens at 20 kPa, peaks 0.70 and 0.77 x the stress) far stronger
    than the model at 1-3 deg of friction can shear: the fit sits at 3 deg, is reported at its
    upper bound without a standard error, the repeats' spread is reported, and fitted.toml is a
    case with the fitted friction."""
    from tidem.case import case_data, parse_case
    strain = np.linspace(0, 0.02, 9)
    for name, scale in (("a", 0.70), ("b", 0.77)):
        pd.DataFrame({"shear_strain": strain, "shear_stress": 20e3 * scale * np.tanh(strain / 0.004)}).to_csv(
            tmp_path / f"{name}.csv", index=False)
    (tmp_path / "obs.toml").write_text("box_length = 0.1\nbox_width = 0.1\n" + "".join(
        f'[[curve]]\nsigma_kpa = 20\nfile = "{name}.csv"\n' for name in "ab"))
    report = calibrate(TINY, tmp_path / "obs.toml", {"soil.friction_deg": (1.0, 3.0)}, tmp_path / "fit", jobs=2,
                       max_evaluations=1, start={"soil.friction_deg": 3.0})
    fitted = report["parameters"]["soil.friction_deg"]
    assert fitted["at_bound"] == "high" and fitted["std"] is None and fitted["value"] == pytest.approx(3.0)
    assert report["observed_repeats"]["20"]["peak_spread"] == pytest.approx(0.07 / 0.735, rel=1e-3)
    case = parse_case(case_data(tmp_path / "fit" / "fitted.toml"))
    assert case.soil.friction_deg == pytest.approx(3.0) and case.name == "tiny-sweep-fitted"


def test_the_loss_parts_are_weighed_as_asked():
    from tidem.sweep.calibrate import WEIGHTS, parse_weights
    assert parse_weights(None) == WEIGHTS
    assert parse_weights(["peak=1,curve=0"]) == {"curve": 0.0, "dilation": 1.0, "peak": 1.0}
    for bad, said in ((["peek=1"], "part one of curve, dilation, peak"), (["peak=-1"], "weight >= 0"),
                      (["curve=0", "dilation=0"], "every part weighs 0")):
        with pytest.raises(CaseError, match=said):
            parse_weights(bad)
    strain = np.linspace(0, 0.05, 51)
    observed = pd.DataFrame({"shear_strain": strain, "shear_stress": 1e4 * np.tanh(strain / 0.01)})
    model = observed.assign(shear_stress=1.1 * observed["shear_stress"])
    # the peak alone: one residual, the model's peak over the observed, minus 1
    r = curve_residuals(model, observed, weights={"curve": 0.0, "dilation": 0.0, "peak": 2.0})
    assert r == pytest.approx([2.0 * 0.1])
    assert len(curve_residuals(model, observed)) == 51  # the default: the curve, no displacement observed


def test_the_packing_scatter_is_the_spread_of_each_seeds_own_least_squares_fit():
    """A linear model r_k(u) = A u - b_k per seed: the stacked fit is the mean of the seeds' own
    fits, and one Gauss-Newton step from it on a seed's residuals lands on that seed's fit."""
    from scipy.optimize import least_squares

    from tidem.sweep.calibrate import packing_scatter
    rng = np.random.default_rng(2)
    a = rng.normal(size=(12, 2))
    b = [rng.normal(size=12) for _ in range(4)]
    n = len(b)
    fit = least_squares(lambda u: np.concatenate([a @ u - bk for bk in b]) / np.sqrt(n), np.zeros(2))
    own = np.array([np.linalg.lstsq(a, bk, rcond=None)[0] for bk in b])
    assert fit.x == pytest.approx(own.mean(axis=0), abs=1e-8)
    scatter = packing_scatter(fit.jac, [a @ fit.x - bk for bk in b])
    assert scatter == pytest.approx(np.std(own - fit.x, axis=0, ddof=1), rel=1e-6)
