"""YADE's own preparation of a dense specimen (tidem/crosscheck/preparation.py): deposition under
a plate, frictionless, at the preparation stress; the packing it writes is a `[sample] file`
tidem shears as it is. Skipped where YADE is not installed."""
import json
import math
import shutil

import numpy as np
import pytest

from geometry.sample import build_sample, sample_from_file
from tidem.case import parse_case
from tidem.crosscheck.preparation import prepare_in_yade
from tidem.io.packing import read_packing

pytestmark = [pytest.mark.skipif(shutil.which("yade") is None, reason="YADE is not installed (apt-get install yade)"),
              pytest.mark.slow]  # 60-90 s here: YADE deposits 200 spheres; python -m pytest -m slow

TINY = {"name": "tiny-yade-prep", "box": {"length": 0.1, "width": 0.1, "height": 0.1},
        "soil": {"radius_min": 0.007, "radius_max": 0.011, "void_ratio": 0.8, "preparation_friction_deg": 0.0,
                 "preparation": "growth", "rolling": False},
        "test": {"normal_stresses_kpa": [20.0], "snapshot_every_strain": 0.0}}


def test_yade_deposits_a_dense_specimen_that_tidem_reads_as_it_is_and_packs_as_densely(tmp_path):
    case = parse_case(TINY)
    r = prepare_in_yade(case, tmp_path / "yade")
    packing = read_packing(r["file"])
    height = r["plate_height"]
    solid = float(np.sum(4 / 3 * math.pi * packing.radii ** 3))
    # the void ratio under the plate, from the file itself
    assert r["void_ratio"] == pytest.approx(0.1 * 0.1 * height / solid - 1, rel=1e-9)
    assert np.all(packing.radii >= 0.007) and np.all(packing.radii <= 0.011) and len(packing) == r["spheres"]
    lo, hi = packing.centers - packing.radii[:, None], packing.centers + packing.radii[:, None]
    assert np.all(lo > -0.01 * 0.007) and np.all(hi[:, :2] < 0.1 + 0.01 * 0.007) and np.all(hi[:, 2] < height + 1e-4)
    # tidem takes it as the case's sample, in a box as high as the plate, and measures the same void ratio
    from_file = parse_case({**TINY, "box": {**TINY["box"], "height": height}, "sample": {"file": r["file"]}})
    sample = sample_from_file(from_file)
    assert sample.report["spheres"] == r["spheres"]
    assert sample.report["void_ratio"] == pytest.approx(r["void_ratio"], abs=0.01)
    # two preparations, two engines: frictionless deposition under a plate and frictionless growth under a
    # lid at the same stress both end at the densest random packing these walls allow
    densest = build_sample(parse_case({**TINY, "soil": {**TINY["soil"], "void_ratio": 0.4}})).report["void_ratio"]
    assert r["void_ratio"] == pytest.approx(densest, abs=0.04)
    assert json.loads((tmp_path / "yade" / "spec.json").read_text())["stress"] == pytest.approx(2e3)
