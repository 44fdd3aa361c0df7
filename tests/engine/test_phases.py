"""The phase-timed step (tidem/engine/phases.py) does the fused step's work: the same state,
bitwise; and the memory count covers the contact tables."""
import numpy as np

from geometry.cloud import random_cloud
from tidem.engine.bench import bench_scene
from tidem.engine import Simulation
from tidem.engine.phases import field_bytes, phase_names, phase_times


def test_phase_timed_steps_give_the_fused_steps_state_bitwise():
    cloud = random_cloud((0, 0, 0), (0.08, 0.08, 0.08), (0.004, 0.008), 200, seed=3)
    fused, phased = Simulation(bench_scene(cloud)), Simulation(bench_scene(cloud))
    fused.run(300)
    times = phase_times(phased, 300)
    assert set(phase_names(phased)) <= set(times) and all(v >= 0 for v in times.values())
    assert phased.step_count == fused.step_count == 300 and phased.rebuild_count == fused.rebuild_count
    np.testing.assert_array_equal(phased.positions(), fused.positions())
    np.testing.assert_array_equal(phased.wall_forces(), fused.wall_forces())
    # the sphere contact rows alone: n x capacity entries of 3 int32 and 14 float64
    assert field_bytes(fused) > fused.n * fused.k_spheres * (3 * 4 + 14 * 8)
