"""The box-size study (tidem/protocol/box_size.py) on tiny boxes: each size's box is its count of mean
diameters, the sphere count grows with the box volume, a size's envelope is its seeds' own
(with intervals for two seeds, the plain fit for one), and bad sizes, seed counts and rock
cases are refused before any run."""
import json

import numpy as np
import pytest

from tidem.protocol.box_size import box_size_study, sized_case
from tidem.case import CaseError
from tidem.protocol.mohr_coulomb import mohr_coulomb

from tests.geometry.test_sample import TINY_SRM
from tests.sweep.test_executor import TINY

BASE = {**TINY, "name": "tiny-box",
        "test": {**TINY["test"], "normal_stresses_kpa": [20.0, 40.0], "shear_strain_end": 0.01,
                 "log_every_strain": 0.0025, "snapshot_every_strain": 0.005}}
D = TINY["soil"]["radius_min"] + TINY["soil"]["radius_max"]


def test_bad_studies_are_refused_before_any_run(tmp_path):
    with pytest.raises(CaseError, match=r"a soil case only"):
        sized_case(TINY_SRM, 8)
    with pytest.raises(CaseError, match=r"\[box\] is too small for the particles"):
        sized_case(BASE, 3)
    with pytest.raises(CaseError, match=r"--seeds: one count, or one per size \(2\), not 3"):
        box_size_study(BASE, tmp_path, [5, 6], [2, 1, 1])
    with pytest.raises(ValueError, match=r"--seeds 0: must be in \[1, 1000\]"):
        box_size_study(BASE, tmp_path, [5, 6], [0])
    assert not (tmp_path / "seed_records").exists()


@pytest.mark.slow  # 77 s here (three tiny runs with their analyses); python -m pytest -m slow
def test_each_size_is_its_seeds_run_in_a_box_of_that_many_diameters(tmp_path):
    study = box_size_study(BASE, tmp_path, [5, 6], [2, 1], jobs=2)
    small, large = study["rows"]
    assert [small["diameters"], large["diameters"]] == [5, 6]
    assert small["box"] == pytest.approx(5 * D, rel=1e-12) and large["box"] == pytest.approx(6 * D, rel=1e-12)
    assert [small["seeds"], large["seeds"]] == [2, 1]
    # the same preparation fills both boxes to about the same density: spheres ~ box volume
    assert abs(small["void_ratio"] - large["void_ratio"]) < 0.1
    assert large["spheres"] / small["spheres"] == pytest.approx(1.2 ** 3, rel=0.3)
    two = json.loads((tmp_path / "box_5d" / "summary.json").read_text())
    assert small["cohesion"] == two["envelope"]["cohesion"] and small["cohesion_ci95"] == two["envelope"]["cohesion_ci95"]
    one = json.loads((tmp_path / "box_6d" / "summary.json").read_text())
    peaks = [t["peak_shear_stress"] for t in one["runs"][0]["tests"]]
    fit = mohr_coulomb(np.array([20e3, 40e3]), np.array(peaks))
    assert large["cohesion"] == pytest.approx(fit["cohesion"], rel=1e-12) and large["cohesion_ci95"] is None
    assert small["rotation_zone_width_in_d"] is not None and small["rotation_zone_width_in_d"] > 0
    assert (tmp_path / "box_size.csv").exists() and (tmp_path / "box_size.png").stat().st_size > 10_000
    assert not (tmp_path / "box_6d" / "report.html").exists()  # one seed: its run's own report
