"""The shape of the curves in words and as a gap of its own (tidem/gap/shape.py), on the
analytic curves of test_features: a dense specimen that peaks, softens and contracts first,
and a loose model that hardens to the end and dilates from the start."""
import numpy as np
import pandas as pd
import pytest

from tidem.gap.features import features_of
from tidem.gap.shape import shape_gap, shape_null_gaps, shape_only, shape_sentences
from tests.gap.test_features import END, K, PEAK, SC, dense

L = 0.06


def hardening(peak=PEAK) -> pd.DataFrame:
    strain = np.arange(0.0, END + 1e-7, 1e-4)
    return pd.DataFrame({"shear_strain": strain, "shear_stress": peak * np.tanh(strain / 0.01),
                         "normal_disp": 1e-3 * np.tanh(strain / 0.02), "shear_disp": strain * L})


def test_a_model_without_a_peak_against_specimens_that_soften_is_said_so():
    observed = features_of({50.0: dense(), 200.0: dense()}, L)
    model = features_of({50.0: hardening(0.7 * PEAK), 200.0: hardening(0.7 * PEAK)}, L)
    said = shape_sentences(observed, model)
    # the specimens: 95 % of the peak at 0.95 x 2.5 % of 5 % strain, softening 20 %, down K SC^2 = 0.2 mm
    assert said[0] == "the model has no peak (it hardens to the end); the specimens peak at 48 % of the end strain " \
                      "and soften by 20 %"
    assert said[1].startswith("the specimens contract by 0.20 mm before they dilate; the model does not")
    assert "the model's peaks are 30 % lower than the specimens'" in said


def test_curves_of_one_shape_are_said_alike():
    same = features_of({50.0: dense()}, L)
    said = shape_sentences(same, same)
    assert said == ["both peak and soften alike: the specimens peak at 48 % of the end strain and soften by 20 %, "
                    "the model peaks at 48 % of the end strain and softens by 20 %",
                    f"both contract first: the specimens by {1e3 * K * SC ** 2:.2f} mm, the model by "
                    f"{1e3 * K * SC ** 2:.2f} mm"]


def test_the_shape_gap_counts_the_shape_features_alone():
    z = {"softening@50": 3.0, "peak_position@50": -4.0, "peak@50": 100.0, "window_0_0.08@50": 50.0, "cohesion": 9.0}
    assert shape_only(z) == {"softening@50": 3.0, "peak_position@50": -4.0}
    assert shape_gap(z) == pytest.approx(np.sqrt((9 + 16) / 2))
    # a null: gap over scale per feature; the other features do not enter
    nulls = [({"softening@50": 0.02, "peak@50": 5e3}, {"softening@50": 0.01, "peak@50": 1e3})]
    assert shape_null_gaps(nulls) == [pytest.approx(2.0)]
