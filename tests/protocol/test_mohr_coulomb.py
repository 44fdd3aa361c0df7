"""The Mohr-Coulomb fit (tidem/protocol/mohr_coulomb.py): exact on a line, least squares off it."""
import numpy as np
import pytest

from tidem.protocol.mohr_coulomb import mohr_coulomb


def test_mohr_coulomb_fit_recovers_a_line():
    sigma = np.array([10e3, 20e3, 40e3])
    tau = 5e3 + sigma * np.tan(np.radians(30))
    env = mohr_coulomb(sigma, tau)
    assert env["cohesion"] == pytest.approx(5e3) and env["friction_deg"] == pytest.approx(30.0)
    assert env["r2"] == pytest.approx(1.0) and env["rms_residual"] == pytest.approx(0.0, abs=1e-9)


def test_mohr_coulomb_residual_of_three_points_off_a_line():
    """tau = 0, 2, 1 kPa at sigma = 0, 1, 2 kPa, in closed form: slope Sxy / Sxx = 1 / 2,
    intercept 1 - 0.5 = 0.5 kPa, residuals -0.5, 1, -0.5 kPa (rms sqrt(0.5) kPa), r2 = 1 - 1.5 / 2."""
    env = mohr_coulomb(np.array([0.0, 1e3, 2e3]), np.array([0.0, 2e3, 1e3]))
    assert env["friction_deg"] == pytest.approx(np.degrees(np.arctan(0.5)))
    assert env["cohesion"] == pytest.approx(500.0)
    assert env["rms_residual"] == pytest.approx(1e3 * np.sqrt(0.5))
    assert env["r2"] == pytest.approx(0.25)
