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
    # smoothing over 0.011 of strain biases a peak of curvature A / E0^2 by ~ A w^2 / (6 E0^2) = 0.2 %
    assert f["peak"] == pytest.approx(A, rel=5e-3)
    # the strain at peak: the curve first reaches 95 % of its peak (rising branch of x e^(1-x) = 0.95)
    x95 = brentq(lambda x: x * math.exp(1 - x) - 0.95, 1e-6, 1.0)
    assert f["strain_at_peak"] == pytest.approx(x95 * E0, abs=0.002)
    x_half = brentq(lambda x: x * math.exp(1 - x) - 0.5, 1e-6, 1.0)   # rising branch
    assert f["stiffness"] == pytest.approx(0.5 * A / (x_half * E0), rel=0.02)
    tail = np.linspace(0.225, 0.25, 1001) / E0
    assert f["residual"] == pytest.approx(np.mean(A * tail * np.exp(1 - tail)), rel=0.01)
    assert f["max_dilation"] == pytest.approx(D * math.tanh(0.25 / ED), rel=5e-3)
    # the steepest dilation is at the start: D / (ED L); smoothing lowers it by ~1 %
    assert f["dilation_rate"] == pytest.approx(D / (ED * L), rel=0.02)


def test_a_window_mean_of_a_linear_curve_is_its_middle_value():
    strain = np.arange(0.0, 0.2501, 0.0025)
    frame = pd.DataFrame({"shear_strain": strain, "shear_stress": 1e5 * strain})
    f = curve_features(frame)
    # points at 0.06, 0.0625, ..., 0.1175: their mean strain is 0.08875
    assert f["window_0.06_0.12"] == pytest.approx(1e5 * np.mean(strain[(strain >= 0.06) & (strain < 0.12)]), rel=1e-9)
    assert math.isnan(f["max_dilation"])  # no normal_disp column


def test_a_window_the_curve_does_not_reach_is_nan():
    f = curve_features(analytic(end=0.15))
    assert math.isnan(f["window_0.12_0.2"]) and not math.isnan(f["window_0.06_0.12"])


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
