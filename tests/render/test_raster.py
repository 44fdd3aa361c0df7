"""The sphere renderer (tidem/render/raster.py) against analytic pictures of one sphere."""
import numpy as np
import pytest

from tidem.render.camera import Camera
from tidem.render.raster import SphereRaster

SIZE, HALF = 200, 0.5  # 200 x 200 pixels over 1 m x 1 m (orthographic): 100 pixels per half-metre


@pytest.fixture(scope="module")
def raster():
    return SphereRaster(SIZE, SIZE, capacity=2)


def looking_along_y(**kw):
    return Camera(eye=(0.0, -2.0, 0.0), target=(0.0, 0.0, 0.0), width=SIZE, height=SIZE, **kw)


def disk_pixels(radius_m):
    """Pixels whose centres lie within radius_m of the image centre (orthographic, 1 m view)."""
    u = (np.arange(SIZE) + 0.5 - SIZE / 2) / (SIZE / 2) * HALF
    return (u[None, :] ** 2 + u[:, None] ** 2) < radius_m ** 2


def test_a_sphere_covers_its_disk_at_its_depth(raster):
    r = 0.2
    rgb, depth = raster.render(looking_along_y(fov_deg=0.0, half_height=HALF), np.zeros((1, 3)), [r],
                               [[1.0, 0.0, 0.0]])
    covered = np.isfinite(depth)
    assert np.array_equal(covered, disk_pixels(r))
    # depth: the eye is 2 m from the centre, the front of the sphere r nearer; deeper off-centre as a sphere is
    u = (np.arange(SIZE) + 0.5 - SIZE / 2) / (SIZE / 2) * HALF
    expected = 2.0 - np.sqrt(np.maximum(r ** 2 - u[None, :] ** 2 - u[:, None] ** 2, 0))
    np.testing.assert_allclose(depth[covered], expected[covered], atol=1e-9)
    # red, shaded, on a white background
    assert np.all(rgb[~covered] == 255) and np.all(rgb[covered][:, 1:] == 0) and rgb[covered][:, 0].max() > 200


def test_a_clipping_plane_cuts_the_sphere_to_its_disk(raster):
    r, a = 0.2, 0.12
    camera = looking_along_y(fov_deg=0.0, half_height=HALF)
    # keep y >= a: the near cap is cut away, the cut face is a disk of radius sqrt(r^2 - a^2) at depth 2 + a
    rgb, depth = raster.render(camera, np.zeros((1, 3)), [r], [[0.0, 0.0, 1.0]], clip=((0, -1, 0), -a),
                               section=True)
    covered = np.isfinite(depth)
    assert np.array_equal(covered, disk_pixels(np.sqrt(r ** 2 - a ** 2)))
    np.testing.assert_allclose(depth[covered], 2.0 + a, atol=1e-12)
    # the cut face is flat: one shade over the whole disk
    assert len(np.unique(rgb[covered], axis=0)) == 1
    # a cut-away (not a section): keep x <= 0, seen along y: the left half of the silhouette remains
    _, depth = raster.render(camera, np.zeros((1, 3)), [r], [[0.0, 0.0, 1.0]], clip=((1, 0, 0), 0.0))
    u = (np.arange(SIZE) + 0.5 - SIZE / 2) / (SIZE / 2) * HALF
    assert np.array_equal(np.isfinite(depth), disk_pixels(r) & (u[None, :] < 0))


def test_the_nearer_sphere_hides_the_farther_in_perspective(raster):
    camera = looking_along_y(fov_deg=30.0)
    centres = np.array([[0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])  # the second is nearer the eye
    rgb, depth = raster.render(camera, centres, [0.1, 0.1], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    middle = rgb[SIZE // 2, SIZE // 2]
    assert middle[1] > 0 and middle[0] == 0
    assert depth[SIZE // 2, SIZE // 2] == pytest.approx(1.9, abs=1e-4)
    # a sphere's apparent radius in perspective: r / sqrt(d^2 - r^2) over tan(fov / 2), in half-heights
    radius_px = 0.1 / np.sqrt(2.0 ** 2 - 0.1 ** 2) / np.tan(np.radians(15)) * SIZE / 2
    assert np.isfinite(depth[SIZE // 2]).sum() == pytest.approx(2 * radius_px, abs=2)
    with pytest.raises(ValueError, match="at most 2"):
        raster.render(camera, np.zeros((3, 3)), [0.1] * 3, np.ones((3, 3)))
