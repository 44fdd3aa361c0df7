"""Height profiles and the band-width criterion (tidem/analysis/bands.py)."""
import numpy as np
import pytest

from tidem.analysis.bands import band_width, height_profile


def profile_of(shape, n=20000, seed=0, noise=0.02):
    """A synthetic sample of particle heights in [0, 1] m with values shape(z) plus noise."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0, 1, n)
    return height_profile(z, shape(z) + noise * rng.standard_normal(n), 0.0, 1.0, 0.02)


@pytest.mark.parametrize("width", [0.1, 0.25, 0.4])
def test_a_band_of_known_width_is_found(width):
    centres, mean, _ = profile_of(lambda z: np.where(np.abs(z - 0.55) < width / 2, 1.0, 0.1))
    band = band_width(centres, mean)
    # within one bin (0.02 m) of the true width and edges
    assert band["width"] == pytest.approx(width, abs=0.02)
    assert band["lower"] == pytest.approx(0.55 - width / 2, abs=0.02)
    assert band["baseline"] == pytest.approx(0.1, abs=0.01)


def test_a_gaussian_band_has_its_full_width_at_half_maximum():
    sigma = 0.06
    centres, mean, _ = profile_of(lambda z: np.exp(-0.5 * ((z - 0.5) / sigma) ** 2))
    assert band_width(centres, mean)["width"] == pytest.approx(2 * np.sqrt(2 * np.log(2)) * sigma, abs=0.02)


def test_a_flat_profile_has_no_band():
    centres, mean, _ = profile_of(lambda z: np.full_like(z, 0.3), noise=0.0)
    assert np.isnan(band_width(centres, mean)["width"])


def test_empty_bins_are_counted_and_skipped():
    centres, mean, counts = height_profile(np.array([0.05, 0.06, 0.95]), np.array([1.0, 3.0, 5.0]), 0.0, 1.0, 0.1)
    assert counts.tolist() == [2, 0, 0, 0, 0, 0, 0, 0, 0, 1]
    assert mean[0] == 2.0 and np.isnan(mean[1]) and mean[9] == 5.0
