"""Features of shear curves (tidem/gap/features.py) on analytic curves."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from tidem.gap.features import curve_features, features_of

A, E0 = 30e3, 0.05          # peak (Pa) and strain at peak of tau = A x exp(1 - x), x = strain / E0
D, ED, L = 4e-3, 0.05, 0.2  # dilation D tanh(strain / ED) (m), box length (m)


def analytic(peak=A, step=0.001, end=0.25) -> pd.DataFrame:
    strain = np.arange(0.0, end + step / 2, step)
    x = strain / E0
    return pd.DataFrame({"shear_strain": strain, "shear_stress": peak * x * np.exp(1 - x),
                         "normal_disp": D * np.tanh(strain / ED), "shear_disp": strain * L})


def test_features_of_an_analytic_curve():
    f = curve_features(analytic())
    # smoothing over 4 % of the end strain (0.01) biases a peak of curvature A / E0^2 by ~ A w^2 / (6 E0^2) = 0.2 %
    assert f["peak"] == pytest.approx(A, rel=5e-3)
    # the curve first reaches 95 % of its peak on the rising branch of x e^(1-x) = 0.95; it softens by
    # far more than 5 % after it, so the peak position is that strain over the end strain
    x95 = brentq(lambda x: x * math.exp(1 - x) - 0.95, 1e-6, 1.0)
    assert f["peak_position"] == pytest.approx(x95 * E0 / 0.25, abs=0.008)
    x_half = brentq(lambda x: x * math.exp(1 - x) - 0.5, 1e-6, 1.0)   # rising branch
    assert f["stiffness"] == pytest.approx(0.5 * A / (x_half * E0), rel=0.02)
    tail = np.linspace(0.225, 0.25, 1001) / E0
    residual = np.mean(A * tail * np.exp(1 - tail))
    assert f["residual"] == pytest.approx(residual, rel=0.01)
    assert f["softening"] == pytest.approx(1 - residual / A, abs=0.005)
    assert f["max_dilation"] == pytest.approx(D * math.tanh(0.25 / ED), rel=5e-3)
    # the steepest dilation is at the start: D / (ED L); smoothing lowers it by ~1 %
    assert f["dilation_rate"] == pytest.approx(D / (ED * L), rel=0.02)
    assert f["contraction"] == 0.0 and f["contraction_position"] == 0.0  # it dilates from the start


def test_a_curve_sheared_to_5_percent_has_the_features_of_the_same_shape_sheared_to_25():
    long = curve_features(analytic())
    strain = np.arange(0.0, 0.05 + 1e-7, 0.0002)  # the same curve, its strain axis shrunk 5 times
    x = strain / (E0 / 5)
    short = curve_features(pd.DataFrame({"shear_strain": strain, "shear_stress": A * x * np.exp(1 - x),
                                         "normal_disp": D * np.tanh(strain / (ED / 5)), "shear_disp": strain * L}))
    assert set(short) == set(long) and all(np.isfinite(list(short.values())))
    for name in ("peak", "residual", "softening", "peak_position", "max_dilation") + tuple(
            k for k in long if k.startswith("window_")):
        assert short[name] == pytest.approx(long[name], rel=2e-3, abs=1e-9), name
    assert short["stiffness"] == pytest.approx(5 * long["stiffness"], rel=2e-3)  # the strain is 5 times smaller


# a dense specimen's curve, sheared to 5 %: the stress rises linearly to a flat top at 2.5-2.7 %,
# falls to 0.8 of it at 3.2 % and stays; the platen goes down to a depth K SC^2 at SC, then rises
PEAK, TOP, END, K, SC = 100e3, 0.025, 0.05, 2.0, 0.01


def dense(step=1e-4) -> pd.DataFrame:
    strain = np.arange(0.0, END + step / 2, step)
    tau = np.interp(strain, [0.0, TOP, 0.027, 0.032, END], [0.0, PEAK, PEAK, 0.8 * PEAK, 0.8 * PEAK])
    return pd.DataFrame({"shear_strain": strain, "shear_stress": tau, "normal_disp": K * (strain - SC) ** 2 - K * SC ** 2,
                         "shear_disp": strain * L})


def test_softening_the_peak_position_and_the_initial_contraction_of_a_dense_specimen():
    f = curve_features(dense())
    assert f["peak"] == pytest.approx(PEAK, rel=1e-9)
    assert f["residual"] == pytest.approx(0.8 * PEAK, rel=1e-9)
    assert f["softening"] == pytest.approx(0.2, abs=1e-9)
    # 95 % of the peak on the linear rise at 0.95 TOP, further from its corner than the smoothing's half width
    # (0.1 % of strain): a running mean leaves a straight line as it is
    assert f["peak_position"] == pytest.approx(0.95 * TOP / END, abs=2e-3)
    # a running mean shifts a parabola by a constant: its lowest point and its slopes stay
    assert f["contraction_position"] == pytest.approx(SC / END, abs=2e-3)
    assert f["contraction"] == pytest.approx(K * SC ** 2, rel=0.02)
    assert f["dilation_rate_at_peak"] == pytest.approx(2 * K * (0.95 * TOP - SC) / L, rel=0.03)


def test_a_curve_without_a_peak_has_its_peak_at_the_end_whatever_its_noise():
    strain = np.arange(0.0, END + 1e-7, 1e-4)
    hardening = pd.DataFrame({"shear_strain": strain, "shear_stress": PEAK * np.tanh(strain / 0.01)})
    f = curve_features(hardening)
    assert f["softening"] == 0.0 and f["peak_position"] == 1.0
    rng = np.random.default_rng(0)
    noisy = [curve_features(hardening.assign(shear_stress=hardening["shear_stress"] + 0.02 * PEAK *
                                             rng.standard_normal(len(strain)))) for _ in range(20)]
    # 2 % noise, smoothed over 21 points, puts a maximum about 1.3 % above the residual: a tenth of a full
    # peak's softening (10 %), so the position moves a tenth of the way from the end to p95 (0.37)
    positions = [n["peak_position"] for n in noisy]
    assert min(positions) > 0.85 and np.std(positions) < 0.05
    # the dense specimen's peak (0.475) is told apart from it by far more than that scatter
    assert (np.mean(positions) - curve_features(dense())["peak_position"]) / np.std(positions) > 7


def test_a_window_mean_of_a_linear_curve_is_its_middle_value():
    strain = np.round(np.arange(0.0, 0.2501, 0.0025), 10)
    frame = pd.DataFrame({"shear_strain": strain, "shear_stress": 1e5 * strain})
    f = curve_features(frame)
    # the window 0.24-0.48 of the end strain 0.25 holds the points at 0.06, 0.0625, ..., 0.1175
    inside = (strain >= 0.06) & (strain < 0.12)
    assert f["window_0.24_0.48"] == pytest.approx(1e5 * np.mean(strain[inside]), rel=1e-9)
    inside = (strain >= 0.12) & (strain < 0.2)  # 0.48-0.8 of it (the running mean is one-sided only at the ends)
    assert f["window_0.48_0.8"] == pytest.approx(1e5 * np.mean(strain[inside]), rel=1e-9)
    assert math.isnan(f["max_dilation"])  # no normal_disp column


def test_the_envelope_of_the_peaks():
    c, phi = 5e3, 30.0
    curves = {s: analytic(peak=c + 1e3 * s * math.tan(math.radians(phi))) for s in (10.0, 20.0, 40.0)}
    f = features_of(curves)
    # each peak is read 0.2 % low alike: c and tan(phi) scale together
    assert f["friction_deg"] == pytest.approx(phi, abs=0.2)
    assert f["cohesion"] == pytest.approx(c, rel=0.01)
    assert "peak@20" in f and "residual@40" in f


def test_a_short_last_log_step_does_not_make_a_steep_slope():
    curve = analytic(end=0.1)
    last = curve.iloc[[-1]].assign(shear_strain=0.1 + 1e-5, shear_disp=(0.1 + 1e-5) * L,
                                   normal_disp=curve["normal_disp"].iloc[-1] + 1e-5)
    f = curve_features(pd.concat([curve, last], ignore_index=True))
    assert f["dilation_rate"] == pytest.approx(D / (ED * L), rel=0.02)
