"""tidem against YADE 2023.02a on elementary two-sphere and sphere-facet scenes
(tidem/crosscheck/two_spheres.py).

Skipped when YADE is not installed (`apt-get install yade`). Tolerance 1e-8 of each quantity's
largest value: the engines differ only by tidem's removal of the normal component of the
rotated shear force (second order in the rotation per step).
"""
import shutil

import pytest

from tidem.crosscheck.two_spheres import QUANTITIES, compare, default_scene, facet_scene, run_tidem, run_yade

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="YADE is not installed")

SCENES = {
    "shear_roll_twist": default_scene(),
    "coulomb_sliding": default_scene(velocity=[0.0, 0.05, 0.02], angular_velocity=[0.0, 0.0, 0.0], steps=1000),
    "plastic_rolling_and_twisting": default_scene(angular_velocity=[20.0, 30.0, -10.0],
                                                  material={"eta_roll": 0.01, "eta_twist": 0.01}),
    "bond_breaks_in_tension": default_scene(
        velocity=[1e-2, 1e-3, 0.0], angular_velocity=[0.0, 0.0, 0.0], steps=800, bond_now=True,
        material={"is_cohesive": True, "normal_cohesion": 5e3, "shear_cohesion": 5e3}),
    "bond_breaks_in_shear": default_scene(
        velocity=[0.0, 0.05, 0.0], angular_velocity=[0.0, 0.0, 0.0], steps=1500, bond_now=True,
        material={"is_cohesive": True, "normal_cohesion": 2e3, "shear_cohesion": 2e3}),
    "facet_shear_roll_twist": facet_scene(),
    "facet_coulomb_sliding": facet_scene(velocity=[0.05, 0.02, 0.0], angular_velocity=[0.0, 0.0, 0.0], steps=1000),
}


@pytest.mark.parametrize("name", sorted(SCENES))
def test_contact_matches_yade_step_by_step(name):
    scene = SCENES[name]
    tidem_rows, yade_rows = run_tidem(scene), run_yade(scene)
    result = compare(tidem_rows, yade_rows)
    assert result["contact_state_agrees"]
    assert result["steps_both_in_contact"] > 0
    for q in QUANTITIES:
        assert result[q] < 1e-8, (q, result)
    if scene["bond_now"]:
        assert [r.get("bonded") for r in tidem_rows] == [r.get("bonded") for r in yade_rows]
