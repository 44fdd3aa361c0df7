"""Packing text files (tidem/io/packing.py): YADE's x y z r [clump] format."""
import numpy as np
import pytest

from tidem.io.packing import Packing, cell_order, read_packing, write_packing


def test_round_trip_keeps_every_digit_and_the_clump_column(tmp_path):
    rng = np.random.default_rng(0)
    p = Packing(rng.normal(size=(50, 3)), rng.uniform(0.003, 0.009, 50), rng.integers(-1, 5, 50))
    write_packing(tmp_path / "p.txt", p)
    q = read_packing(tmp_path / "p.txt")
    np.testing.assert_array_equal(q.centers, p.centers)
    np.testing.assert_array_equal(q.radii, p.radii)
    np.testing.assert_array_equal(q.clumps, p.clumps)


def test_free_spheres_are_written_as_four_columns_without_comments(tmp_path):
    write_packing(tmp_path / "p.txt", Packing([[0, 0, 0], [1, 2, 3]], [0.1, 0.2], None))
    lines = (tmp_path / "p.txt").read_text().splitlines()
    assert [len(line.split()) for line in lines] == [4, 4]
    assert not any(line.startswith("#") for line in lines)


def test_comments_are_skipped_and_bad_lines_name_the_line(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("# x y z r\n0 0 0 0.01\n1 1 1 0.02 3\n")
    p = read_packing(f)
    assert len(p) == 2 and p.clumps.tolist() == [-1, 3]
    f.write_text("0 0 0 0.01\n0 0 0\n")
    with pytest.raises(ValueError, match=r"p.txt:2: expected 'x y z r \[clump\]'"):
        read_packing(f)
    f.write_text("0 0 0 -0.01\n")
    with pytest.raises(ValueError, match=r"p.txt:1: radius must be > 0"):
        read_packing(f)


def test_cell_order_keeps_every_sphere_and_each_clump_whole_and_contiguous():
    rng = np.random.default_rng(4)
    centers = rng.uniform(0, 0.1, (40, 3))
    clumps = np.full(40, -1)
    clumps[5:9], clumps[20:23] = 1, 0  # two clumps, ids not in file order
    packing = Packing(centers, rng.uniform(0.002, 0.004, 40), clumps)
    ordered = packing.in_cell_order()
    key = lambda p: sorted(map(tuple, np.column_stack([p.centers, p.radii])))
    assert key(ordered) == key(packing)
    for old, members in ((1, slice(5, 9)), (0, slice(20, 23))):
        at = np.flatnonzero(np.isin(ordered.centers[:, 0], centers[members, 0]))
        assert np.array_equal(ordered.centers[at], centers[members])  # whole, contiguous, member order kept
        assert np.all(np.diff(at) == 1) and len(set(ordered.clumps[at])) == 1
    first_seen = [c for k, c in enumerate(ordered.clumps) if c >= 0 and c not in ordered.clumps[:k]]
    assert first_seen == [0, 1]  # renumbered in the new order
    cell = np.floor((ordered.centers - ordered.centers.min(0)) / (2 * ordered.radii.max())).astype(int)
    free = ordered.clumps < 0
    x_cells = cell[free, 0]
    assert np.all(np.diff(x_cells) >= 0)  # free spheres run through the cells in x order


def test_cell_order_depends_on_where_the_bodies_are_not_on_their_given_order():
    rng = np.random.default_rng(5)
    centers, radii = rng.uniform(0, 0.1, (60, 3)), rng.uniform(0.002, 0.004, 60)
    clumps = np.full(60, -1)
    clumps[10:14] = 0
    order = cell_order(centers, radii, clumps)
    np.testing.assert_array_equal(order[cell_order(centers[order], radii[order], clumps[order])], order)
    free = rng.permutation(np.r_[0:10, 14:60])
    shuffle = np.r_[free[:20], np.arange(10, 14), free[20:]]  # the clump's members stay together, in order
    again = shuffle[cell_order(centers[shuffle], radii[shuffle], clumps[shuffle])]
    np.testing.assert_array_equal(again, order)  # the same spheres in the same places, whatever the file order
