"""A Simulation declares all its Taichi fields before it writes any, so it makes one field
tree: a write closes the tree of the fields declared so far, Taichi holds at most 512 trees
per process (the 513th segfaults, measured), and a test session creates about a hundred
simulations."""
from taichi.lang import impl

from tests.engine.test_stepping import mixed_scene
from tidem.engine import Simulation


def test_a_simulation_makes_one_taichi_field_tree():
    program = impl.get_runtime().prog
    before = program.get_snode_tree_size()
    sim = Simulation(mixed_scene())
    sim.run(2)
    assert program.get_snode_tree_size() - before == 1
