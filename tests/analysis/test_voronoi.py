"""Voronoi cells in the moved split box (tidem/analysis/voronoi.py)."""
import numpy as np
import pytest

from tidem.analysis.voronoi import StepDomain, cell_volumes, particle_volumes, volumetric_strain

SHEARED = StepDomain(upper_x=(0.03, 0.23), lower_x=(-0.03, 0.17), width=0.2, floor_z=0.0, platen_z=0.21,
                     shear_plane_z=0.1)


def spheres_in(domain, n, seed=0):
    """n random centres inside the stepped domain, radii 3-6 mm."""
    rng = np.random.default_rng(seed)
    (x0, x1), (y0, y1), (z0, z1) = domain.bounds
    points = rng.uniform([x0, y0, z0], [x1, y1, z1], size=(4 * n, 3))
    upper = points[:, 2] > domain.shear_plane_z
    x = points[:, 0]
    inside = np.where(upper, (x > domain.upper_x[0]) & (x < domain.upper_x[1]),
                      (x > domain.lower_x[0]) & (x < domain.lower_x[1]))
    return points[inside][:n], rng.uniform(0.003, 0.006, n)


@pytest.mark.parametrize("domain", [SHEARED, StepDomain((0.0, 0.2), (0.0, 0.2), 0.2, 0.0, 0.2, 0.1)],
                         ids=["sheared", "unsheared"])
def test_cell_volumes_add_up_to_the_box_volume(domain):
    centres, radii = spheres_in(domain, 2000)
    volumes = cell_volumes(centres, radii, domain)
    assert np.all(volumes > 0)
    # the corners beside the two half boxes are cut away exactly: the sum is the stepped volume
    assert volumes.sum() == pytest.approx(domain.volume, rel=1e-9)


def test_a_uniform_dilation_gives_the_same_volumetric_strain_in_every_cell():
    centres, radii = spheres_in(SHEARED, 1500, seed=3)
    before = cell_volumes(centres, radii, SHEARED)
    s = 1.02
    dilated = StepDomain(tuple(s * np.array(SHEARED.upper_x)), tuple(s * np.array(SHEARED.lower_x)),
                         s * SHEARED.width, 0.0, s * SHEARED.platen_z, s * SHEARED.shear_plane_z)
    after = cell_volumes(s * centres, s * radii, dilated)
    np.testing.assert_allclose(volumetric_strain(before, after), s ** 3 - 1, rtol=1e-7)


def test_a_blocks_cell_is_the_union_of_its_members_cells():
    centres, radii = spheres_in(SHEARED, 500, seed=5)
    cells = cell_volumes(centres, radii, SHEARED)
    members = np.arange(500)
    members[10:20] = 10  # spheres 10..19 make one block
    members[20:] -= 9
    volumes = particle_volumes(cells, members, 491)
    assert volumes[10] == pytest.approx(cells[10:20].sum())
    assert volumes.sum() == pytest.approx(SHEARED.volume, rel=1e-9)
