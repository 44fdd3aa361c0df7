"""Colour maps of fields and materials (tidem/render/colour.py)."""
import matplotlib
import numpy as np

from tidem.render.colour import ROCK_COLOUR, SOIL_COLOUR, block_colours, field_colours, material_colours


def test_known_values_map_to_the_colour_maps_ends_and_middle():
    colours, limits = field_colours(np.array([-2.0, 0.0, 2.0, 5.0]), "coolwarm", limits=(-2.0, 2.0))
    cmap = matplotlib.colormaps["coolwarm"]
    np.testing.assert_allclose(colours[0], cmap(0.0)[:3])
    np.testing.assert_allclose(colours[1], cmap(0.5)[:3])
    np.testing.assert_allclose(colours[2], cmap(1.0)[:3])
    np.testing.assert_allclose(colours[3], cmap(1.0)[:3])  # beyond the limits: clamped
    assert limits == (-2.0, 2.0)


def test_symmetric_limits_centre_zero():
    _, limits = field_colours(np.linspace(-1, 3, 101), symmetric=True)
    assert limits[0] == -limits[1] and 2.8 < limits[1] <= 3.0


def test_materials_and_blocks():
    clump = np.array([-1, 0, 0, 1, -1])
    np.testing.assert_allclose(material_colours(clump), [SOIL_COLOUR, ROCK_COLOUR, ROCK_COLOUR, ROCK_COLOUR,
                                                         SOIL_COLOUR])
    colours = block_colours(clump)
    assert np.array_equal(colours[1], colours[2]) and not np.array_equal(colours[1], colours[3])
    assert np.array_equal(colours[0], colours[4])
