"""A small direct shear test in tidem and in YADE 2023.02a on the same sample
(tidem/crosscheck/direct_shear.py); skipped where YADE is not installed."""
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from geometry.sample import cached_sample
from tidem.case import parse_case
from tidem.crosscheck.direct_shear import crosscheck_yade
from tidem.protocol.direct_shear import DirectShearTest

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


TINY_SRM = {"name": "tiny-srm-yade", "box": {"length": 0.1, "width": 0.1, "height": 0.1},
            "soil": {"radius_min": 0.006, "radius_max": 0.009, "cohesion_kpa": 0.0, "rolling": False},
            "rock": {"content": 0.2, "sieve_sizes": [0.03, 0.045], "passing_percent": [0.0, 100.0],
                     "radius_min": 0.003, "radius_max": 0.006},
            "test": {"normal_stresses_kpa": [20.0], "shear_strain_end": 0.02, "inertial_number": 2e-3,
                     "log_every_strain": 0.005, "snapshot_every_strain": 0.0}}


@pytest.mark.slow  # 75 s here (a tiny S-RM sample in both engines); python -m pytest -m slow
def test_rock_blocks_go_to_yade_as_clumps_of_the_same_mass_and_inertia(tmp_path):
    case = parse_case(TINY_SRM)
    comparison = crosscheck_yade(case, tmp_path, [20.0], seed_scatter=False)
    sample, _, _ = cached_sample(case)
    assert sample.report["blocks"] >= 3
    tidem_clumps = DirectShearTest(case, sample, 20e3).sim.scene.clumps
    yade_clumps = json.loads((tmp_path / "yade" / "clumps.json").read_text())
    assert len(yade_clumps) == len(tidem_clumps) == sample.report["blocks"]
    for ours, theirs in zip(tidem_clumps, yade_clumps):
        # both sum the members' masses and inertias (parallel axes), then scale to the block's mass
        assert theirs["mass"] == pytest.approx(ours.mass, rel=1e-12)
        assert np.sort(theirs["inertia"]) == pytest.approx(np.sort(ours.principal_inertia), rel=1e-9)
    peak = next(r for r in comparison["rows"] if r["quantity"] == "peak_shear_stress")
    assert abs(peak["yade_vs_tidem"]) < 0.10  # as for the soil: below the packing seeds' scatter
