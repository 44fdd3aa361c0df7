"""Read-backs of the engine's state (tidem/engine/readback.py) that the protocol reports."""
import pytest

from tidem.engine import Material, Simulation

from tests.engine.test_contact_law import pair_scene


def test_the_largest_overlap_is_the_pairs_overlap_over_the_smaller_radius():
    soil = Material(young=40e6, poisson=0.05, density=2350.0)
    sim = Simulation(pair_scene(soil, soil, r1=0.01, r2=0.02, gap=-5e-4))  # both blocked: they stay put
    assert sim.largest_overlap() == 0.0  # no contact before the first step
    sim.run(2)
    assert sim.largest_overlap() == pytest.approx(5e-4 / 0.01, rel=1e-9)
