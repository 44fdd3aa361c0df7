"""Twin data made by another engine (tidem/gap/twin.py, engine="yade"): the curves are
YADE's own run of the case's sample at the twin's packing seed; skipped without YADE."""
import json
import shutil

import pandas as pd
import pytest

from tidem.gap.twin import make_twin
from tidem.lab.observed import read_observed

from tests.crosscheck.test_yade_direct_shear import TINY as YADE_TINY

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="YADE is not installed (apt-get install yade)")

TINY = {**YADE_TINY, "name": "tiny-yade-twin"}


def test_a_yade_twin_carries_yades_curves_and_its_truth(tmp_path):
    index = make_twin(TINY, {"wall.friction_deg": 20.0}, tmp_path, {"effect": "wall_friction", "strength": 20.0},
                      seed=7, noise=0.0, engine="yade")
    observed = read_observed(index)
    yade = pd.read_csv(tmp_path / "yade" / "sigma_20" / "shear.csv")
    assert list(observed.curves) == [20.0] and (observed.box_length, observed.box_width) == (0.1, 0.1)
    assert observed.curves[20.0]["shear_stress"].tolist() == yade["shear_stress"].tolist()  # no noise asked
    assert yade["shear_strain"].iloc[-1] >= 0.02
    scene = json.loads((tmp_path / "yade_scene.json").read_text())
    assert scene["wall"]["friction_deg"] == 20.0  # the effect, in YADE's facets
    truth = json.loads((tmp_path / "truth.json").read_text())
    assert truth["engine"] == "yade" and truth["overrides"]["test.seed"] == 7


def test_a_yade_twin_has_no_particle_fields(tmp_path):
    with pytest.raises(ValueError, match="no particle snapshots"):
        make_twin(TINY, {}, tmp_path, {"effect": "none"}, engine="yade", fields=True)
