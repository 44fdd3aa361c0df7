"""A user's own packing as the sample (``[sample] file``, geometry/packing_file.py): a
packing exported by ``tidem sample`` shears to bitwise the generated run's curve, and a
packing that is empty, outside the box, overlapping or of the wrong radii is refused, naming
the key, before any simulation."""
import json
import math

import numpy as np
import pytest

from geometry.packing_file import OVERLAP_MAX, hull_blocks
from geometry.sample import cached_sample
from tidem.case import CaseError, load_case, parse_case
from tidem.cli import main
from tidem.io.packing import Packing, write_packing
from tidem.protocol.runner import run_case

from tests.test_cli import TINY_CASE

# the CLI tests' tiny case, sheared to 2 % without snapshots
TINY = TINY_CASE.replace('name = "tiny"', 'name = "tiny-file"').replace(
    "shear_strain_end = 0.04", "shear_strain_end = 0.02\nlog_every_strain = 0.0025\nsnapshot_every_strain = 0.0")


def test_a_packing_exported_by_tidem_sample_shears_to_the_generated_runs_curve_bitwise(tmp_path):
    generated = tmp_path / "tiny.toml"
    generated.write_text(TINY)
    built = cached_sample(load_case(generated))[0]  # the sample as built, in memory, the cache empty before
    assert built.report["compaction"]["steps"] > 0
    run_case(load_case(generated), tmp_path / "run-generated", quiet=True)
    assert main(["sample", str(generated), "--out", str(tmp_path / "export"), "--quiet"]) == 0
    given = tmp_path / "cases" / "tiny-given.toml"
    given.parent.mkdir()
    given.write_text(TINY + '\n[sample]\nfile = "../export/sample.txt"\n')  # relative to the case file
    run_case(load_case(given), tmp_path / "run-given", quiet=True)
    exported = cached_sample(load_case(given))[0].packing
    assert np.array_equal(exported.centers, built.packing.centers) and np.array_equal(exported.radii,
                                                                                      built.packing.radii)
    curve_generated = (tmp_path / "run-generated" / "sigma_20" / "shear.csv").read_bytes()
    assert (tmp_path / "run-given" / "sigma_20" / "shear.csv").read_bytes() == curve_generated
    assert len(curve_generated.splitlines()) > 5
    summary = json.loads((tmp_path / "run-given" / "summary.json").read_text())
    assert summary["sample"]["compaction"]["file"] == str((tmp_path / "export" / "sample.txt").resolve())
    assert summary["sample"]["void_ratio_target"] is None


def _case_with(tmp_path, packing: Packing, **sample):
    path = tmp_path / "packing.txt"
    write_packing(path, packing)
    data = {"box": {"length": 0.1, "width": 0.1, "height": 0.1},
            "soil": {"radius_min": 0.007, "radius_max": 0.011},
            "rock": {"radius_min": 0.005, "radius_max": 0.01},
            "sample": {"file": str(path), **sample}}
    return parse_case(data, "given")


def _grid(offset=(0.0, 0.0, 0.0), r=0.009, spacing=0.02):
    axis = np.arange(0.01, 0.095, spacing)
    centers = np.array(np.meshgrid(axis, axis, axis, indexing="ij")).reshape(3, -1).T + offset
    return Packing(centers, np.full(len(centers), r), None)


def test_a_packing_in_the_box_loads_with_its_void_ratio_and_coordination(tmp_path):
    grid = _grid()
    sample, _, _ = cached_sample(_case_with(tmp_path, grid))
    report = sample.report
    assert report["spheres"] == len(grid) == 125
    # simple cubic grid of r = 9 mm at 20 mm spacing, not touching: void ratio from the volumes
    solid = 125 * 4 / 3 * math.pi * 0.009 ** 3
    height = 0.09 + 0.009
    assert report["void_ratio"] == pytest.approx((0.1 * 0.1 * height - solid) / solid, rel=1e-9)
    assert report["compaction"]["coordination_number"] == 0.0


@pytest.mark.parametrize("change, message", [
    (dict(offset=(0.05, 0.0, 0.0)), "do not fit the box"),
    (dict(offset=(0.0, 0.0, -0.005)), "do not fit the box"),
    (dict(r=0.012), "free spheres' radii span"),
    (dict(spacing=0.0175, r=0.0092 * (1 + OVERLAP_MAX)), "overlap by more than"),
])
def test_a_packing_that_does_not_fit_or_overlaps_is_refused_naming_the_key(tmp_path, change, message):
    with pytest.raises(CaseError, match=message) as err:
        cached_sample(_case_with(tmp_path, _grid(**change)))
    assert "[sample] file" in str(err.value)


def test_translate_moves_the_packings_lower_corner_to_the_box(tmp_path):
    shifted = _grid(offset=(1.0, -2.0, 3.0))
    with pytest.raises(CaseError, match="translate = true"):
        cached_sample(_case_with(tmp_path, shifted))
    sample, _, _ = cached_sample(_case_with(tmp_path, shifted, translate=True))
    assert np.allclose(sample.packing.bounds()[0], 0.0, atol=1e-12)


def test_an_empty_or_missing_file_is_refused(tmp_path):
    empty = tmp_path / "empty.txt"
    empty.write_text("# no spheres\n")
    for path, message in ((empty, "no spheres"), (tmp_path / "absent.txt", "no such file")):
        case = parse_case({"sample": {"file": str(path)}}, "given")
        with pytest.raises(CaseError, match=message):
            cached_sample(case)
    with pytest.raises(CaseError, match=r"\[sample\] file must be a string"):
        parse_case({"sample": {"file": 3}})


def test_foreign_clumps_become_blocks_bounded_by_their_members_hull(tmp_path):
    r = 0.008
    centers = np.array([[0.03, 0.05, 0.02], [0.05, 0.05, 0.02], [0.08, 0.05, 0.08]])
    packing = Packing(centers, np.full(3, r), np.array([7, 7, 12]))  # ids renumbered 0, 1
    sample, _, _ = cached_sample(_case_with(tmp_path, packing))
    assert sample.report["blocks"] == 2 and sample.report["compaction"]["blocks"] == "member hulls"
    assert list(sample.packing.clumps) == [0, 0, 1]
    capsule = math.pi * r ** 2 * 0.02 + 4 / 3 * math.pi * r ** 3  # hull of two spheres 20 mm apart
    sphere = 4 / 3 * math.pi * r ** 3
    # the hull's vertices lie on the spheres: it holds 99 % or more of the true hull's volume
    assert 0.99 * capsule < sample.blocks[0].volume <= capsule
    assert 0.99 * sphere < hull_blocks(sample.packing)[1].volume <= sphere


def test_a_packing_pressed_into_its_walls_as_into_its_contacts_is_accepted_and_reported(tmp_path):
    """A settled packing presses into the floor and a side wall by 3 % of a radius (within its
    contacts' 5 %): accepted as it is, the report saying how many spheres and how far; at 10 % it
    is refused, and with translate the message does not ask for translate again."""
    from geometry.packing_file import WALL_PRESS_MAX
    grid = _grid()
    r = float(grid.radii[0])
    low = grid.centers[:, 2] == grid.centers[:, 2].min()
    x_low = grid.centers[:, 0] == grid.centers[:, 0].min()
    pressed = grid.centers.copy()
    pressed[low, 2] = r * (1 - 0.03)      # the bottom layer 3 % into the floor
    pressed[x_low, 0] = r * (1 - 0.02)    # one side 2 % into the wall at x = 0
    sample, _, _ = cached_sample(_case_with(tmp_path, Packing(pressed, grid.radii, None)))
    report = sample.report["compaction"]["wall_press"]
    assert report["spheres"] == int((low | x_low).sum()) and report["largest"] == pytest.approx(0.03)
    assert np.array_equal(sample.packing.centers[np.lexsort(sample.packing.centers.T)], pressed[np.lexsort(pressed.T)])
    too_far = pressed.copy()
    too_far[low, 2] = r * (1 - 2 * WALL_PRESS_MAX)
    with pytest.raises(CaseError, match="more than 0.05") as err:
        cached_sample(_case_with(tmp_path, Packing(too_far, grid.radii, None)))
    assert "set [sample] translate = true" in str(err.value)
    with pytest.raises(CaseError, match="larger than the box, moved to its corner"):
        cached_sample(_case_with(tmp_path, _grid(spacing=0.021), translate=True))  # 0.102 m wide
