"""The engine keeps the spheres sorted by grid cell (Scene.sphere_order, tidem/engine/fields.py)
and reads them back in the scene's order: the same spheres added in another order give bitwise
the same state, read back in that order, with clumps, walls, bonds and a servo; and a scene
already in cell order is stepped in its own order."""
import numpy as np

from tests.engine.test_stepping import bed, settle_bond_and_press
from tidem.engine.bench import bench_scene
from tidem.engine import Simulation

COLUMN = 250  # spheres of the mixed scene's column, added after the three clumps' 12 members


def test_the_spheres_added_in_another_order_give_bitwise_the_same_state():
    shuffle = np.random.default_rng(7).permutation(COLUMN)
    given, shuffled = settle_bond_and_press("serial"), settle_bond_and_press("serial", shuffle)
    members = given.n - COLUMN
    scene_ids = np.r_[np.arange(members), members + shuffle]  # shuffled's sphere k is given's sphere scene_ids[k]
    for read in ("positions", "velocities", "angular_velocities", "orientations", "forces", "clump_ids"):
        np.testing.assert_array_equal(getattr(shuffled, read)(), getattr(given, read)()[scene_ids], err_msg=read)
    np.testing.assert_array_equal(shuffled.wall_forces(), given.wall_forces())
    np.testing.assert_array_equal(shuffled.clump_state()["angular_momentum"], given.clump_state()["angular_momentum"])

    def by_pair(sim, ids):
        c = sim.contacts()
        a, b = ids[c["id1"]], ids[c["id2"]]
        sign = np.where(a < b, 1.0, -1.0)[:, None]  # normal and shear force point from id1 to id2
        return {(min(p, q), max(p, q)): (tuple(s * n), f, tuple(s * t), bool(k))
                for p, q, s, n, f, t, k in zip(a, b, sign, c["normal"], c["normal_force"], c["shear_force"], c["bonded"])}
    pairs = by_pair(given, np.arange(given.n))
    assert len(pairs) > 100 and any(v[3] for v in pairs.values())
    assert by_pair(shuffled, scene_ids) == pairs


def test_a_scene_in_cell_order_is_stepped_in_its_own_order():
    ordered = bed("cells")
    sim = Simulation(bench_scene(ordered))
    np.testing.assert_array_equal(sim.sphere_order, np.arange(sim.n))
    scene = bench_scene(ordered)
    scene.sphere_order = "given"
    given = Simulation(scene)
    sim.run(300)
    given.run(300)
    np.testing.assert_array_equal(sim.positions(), given.positions())
