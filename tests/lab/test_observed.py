"""Observed curves (tidem/lab/observed.py, repeats.py): a curve that cannot be a measured one is
refused naming its file; repeats at one normal stress give their mean curve and their scatter."""
import numpy as np
import pandas as pd
import pytest

from tidem.case import CaseError
from tidem.lab.observed import read_observed
from tidem.lab.repeats import repeat_noise, repeat_scatter


def index(tmp_path, curves):
    """An index of the given {file: (sigma_kpa, frame)} in a 0.1 m box."""
    lines = ["box_length = 0.1", "box_width = 0.1"]
    for name, (sigma, frame) in curves.items():
        frame.to_csv(tmp_path / name, index=False)
        lines += ["[[curve]]", f"sigma_kpa = {sigma}", f'file = "{name}"']
    (tmp_path / "obs.toml").write_text("\n".join(lines) + "\n")
    return tmp_path / "obs.toml"


def test_a_strain_that_goes_back_is_refused_naming_the_row(tmp_path):
    frame = pd.DataFrame({"shear_strain": [0, 0.02, 0.01, 0.03], "shear_stress": [0, 3e4, 3.2e4, 3.1e4]})
    with pytest.raises(CaseError, match="a.csv: shear_strain must increase from row to row; row 4 has 0.01 after 0.02"):
        read_observed(index(tmp_path, {"a.csv": (50, frame)}))


def test_a_shear_stress_in_kpa_where_pa_is_meant_is_named_a_unit_slip(tmp_path):
    frame = pd.DataFrame({"shear_strain": [0, 0.01, 0.02], "shear_stress": [0, 45.0, 50.0]})  # kPa, not Pa
    with pytest.raises(CaseError, match=r"0.001 x the normal stress 50 kPa.*\(kPa written where Pa is meant\?\)"):
        read_observed(index(tmp_path, {"a.csv": (50, frame)}))


def test_a_strain_in_percent_is_refused(tmp_path):
    frame = pd.DataFrame({"shear_strain": [0, 2.0, 5.0], "shear_stress": [0, 4e4, 3.5e4]})
    with pytest.raises(CaseError, match="shear_strain reaches 5; a strain is a fraction"):
        read_observed(index(tmp_path, {"a.csv": (50, frame)}))


def test_repeats_give_their_mean_curve_their_peak_spread_and_the_noise_of_the_mean(tmp_path):
    strain = np.linspace(0, 0.05, 11)
    one = pd.DataFrame({"shear_strain": strain, "shear_stress": np.full(11, 4e4)})
    two = one.assign(shear_stress=4.4e4)  # 10 % stronger
    other = pd.DataFrame({"shear_strain": strain, "shear_stress": np.full(11, 1.5e5)})
    observed = read_observed(index(tmp_path, {"a.csv": (50, one), "b.csv": (50, two), "c.csv": (200, other)}))
    np.testing.assert_allclose(observed.curves[50.0]["shear_stress"], 4.2e4)
    assert len(observed.repeats[50.0]) == 2 and len(observed.repeats[200.0]) == 1
    scatter = repeat_scatter(observed.repeats)
    assert list(scatter) == [50.0]
    assert scatter[50.0]["peak_spread"] == pytest.approx(0.4 / 4.2)
    assert scatter[50.0]["peak_std"] == pytest.approx(4e3 / np.sqrt(2))
    # the std of two values a apart is a / sqrt(2); over the mean's peak and sqrt(2) repeats: a / 2 / 4.2e4
    assert repeat_noise(observed.repeats) == pytest.approx(4e3 / 2 / 4.2e4)
