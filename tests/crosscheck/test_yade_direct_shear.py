"""A small direct shear test in tidem and in YADE 2023.02a on the same sample
(tidem/crosscheck/direct_shear.py); skipped where YADE is not installed."""
import shutil

import pandas as pd
import pytest

from tidem.case import parse_case
from tidem.crosscheck.direct_shear import crosscheck_yade

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="YADE is not installed (apt-get install yade)")

TINY = {"name": "tiny-yade", "box": {"length": 0.1, "width": 0.1, "height": 0.1},
        "soil": {"radius_min": 0.007, "radius_max": 0.011, "cohesion_kpa": 0.0, "rolling": False},
        "test": {"normal_stresses_kpa": [20.0], "shear_strain_end": 0.02, "inertial_number": 2e-3,
                 "log_every_strain": 0.005, "snapshot_every_strain": 0.0}}


def test_yade_and_tidem_agree_on_the_same_sample(tmp_path):
    comparison = crosscheck_yade(parse_case(TINY), tmp_path, [20.0], seed_scatter=False)
    yade = pd.read_csv(tmp_path / "yade" / "sigma_20" / "shear.csv")
    # YADE ran the same protocol: the strain reached, its servo (the same PI law) held the stress
    assert yade["shear_strain"].iloc[-1] >= 0.02
    assert (yade["normal_stress"].iloc[1:] / 20e3 - 1).abs().max() < 0.02
    peak = next(r for r in comparison["rows"] if r["quantity"] == "peak_shear_stress")
    # within 10 %: below the scatter between packing seeds (2.6 to 13 % on the quick soil case's peaks,
    # more on this smaller sample; the engines' own difference there was 0.03 to 0.3 %)
    assert abs(peak["yade_vs_tidem"]) < 0.10
