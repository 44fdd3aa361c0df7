"""Contact-force fabric (tidem/analysis/fabric.py): known distributions and packings."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from geometry.cloud import random_cloud

from tidem.analysis.fabric import anisotropy, fabric_summary, rose


def directions_xz(a, theta0_deg, n, seed=0):
    """n unit normals in the x-z plane drawn from E(theta) ~ 1 + a cos 2(theta - theta0)."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, np.pi, 4 * n)
    keep = rng.uniform(0, 1 + a, 4 * n) < 1 + a * np.cos(2 * (theta - np.radians(theta0_deg)))
    theta = theta[keep][:n]
    return np.stack([np.cos(theta), np.zeros(n), np.sin(theta)], axis=1)


@pytest.mark.parametrize("a,theta0", [(0.5, 90.0), (0.3, 135.0), (0.8, 20.0)])
def test_a_known_anisotropy_and_direction_are_recovered(a, theta0):
    n = 20000
    found, direction = anisotropy(directions_xz(a, theta0, n))
    # the estimator's standard error is about sqrt(2 / n) (0.01 here): 4 of them
    assert found == pytest.approx(a, abs=4 * np.sqrt(2 / n))
    assert abs((direction - theta0 + 90) % 180 - 90) < 2.0


def contacts_of(centres, radii):
    """Normals of the touching pairs (|x2 - x1| < r1 + r2) and their overlaps as forces."""
    pairs = cKDTree(centres).query_pairs(2 * radii.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    branch = centres[j] - centres[i]
    gap = np.linalg.norm(branch, axis=1)
    overlap = radii[i] + radii[j] - gap
    touching = overlap > 0
    return branch[touching] / gap[touching, None], overlap[touching]


def test_an_isotropic_packing_has_near_zero_anisotropy_and_a_compressed_one_points_along_the_load():
    # random sequential addition is isotropic; radii grown 20 % make its near neighbours touch
    cloud = random_cloud(np.zeros(3), np.full(3, 0.3), (0.008, 0.012), count=1500, seed=2)
    radii = 1.2 * cloud.radii
    normal, force = contacts_of(cloud.centers, radii)
    iso = fabric_summary(normal, force)
    tolerance = 4 * np.sqrt(2 / iso["contacts"])  # 4 standard errors of the estimator
    assert iso["contacts"] > 1500
    assert iso["a_c"] < tolerance and iso["a_f"] < tolerance
    # compressed 6 % along z: the contacts along the load carry more force
    normal, force = contacts_of(cloud.centers * np.array([1.0, 1.0, 0.94]), radii)
    loaded = fabric_summary(normal, force)
    assert loaded["a_f"] > tolerance and abs(loaded["theta_f_deg"] - 90) < 10


def test_rose_shares_sum_to_one_and_peak_along_the_major_direction():
    normal = directions_xz(0.6, 45.0, 20000, seed=4)
    table = rose(normal, np.ones(len(normal)))
    assert table["contact_share"].sum() == pytest.approx(1.0)
    assert table["angle_deg"].iloc[int(table["contact_share"].argmax())] == pytest.approx(45.0, abs=10.0)
    assert np.allclose(table["mean_normal_force"], 1.0)
