"""The shear surface height map (tidem/analysis/shear_surface.py) on synthetic motion."""
import numpy as np
import pytest

from tidem.analysis.shear_surface import roughness, separating_height, shear_surface


def moved_about(surface, n=20000, seed=0):
    """Particles in a 0.2 m cube: above surface(x, y) displaced +5 mm, below -5 mm (plus noise)."""
    rng = np.random.default_rng(seed)
    position = rng.uniform(0, 0.2, size=(n, 3))
    above = position[:, 2] > surface(position[:, 0], position[:, 1])
    dx = np.where(above, 0.005, -0.005) + 0.001 * rng.standard_normal(n)
    return shear_surface(position, dx, 0.005, -0.005, (0.0, 0.2), (0.0, 0.2), cell=0.02)


def test_a_flat_surface_is_found_flat():
    table = moved_about(lambda x, y: np.full_like(x, 0.1))
    r = roughness(table)
    assert r["columns"] == 100
    assert r["mean_z"] == pytest.approx(0.1, abs=1e-3) and r["std_z"] < 1e-3


def test_an_undulating_surface_is_followed():
    def wave(x, y):
        return 0.1 + 0.02 * np.sin(2 * np.pi * x / 0.2)
    table = moved_about(wave)
    # each column's height within the wave's variation over a column (0.02 m wide) plus a particle spacing
    assert np.max(np.abs(table["z_surface"] - wave(table["x"], table["y"]))) < 0.008
    assert roughness(table)["std_z"] == pytest.approx(0.02 / np.sqrt(2), rel=0.15)


def test_the_separating_height_misclassifies_the_fewest():
    z = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert separating_height(z, np.array([False, False, True, True, True])) == 1.5
    assert separating_height(z, np.array([False, True, False, True, True])) in (0.5, 2.5)
