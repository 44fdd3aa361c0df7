"""The DEM engine: materials, scene description, Taichi simulation."""
from tidem.engine.materials import Material, MaterialTable, ROCK, SHEAR_BOX, SOIL
from tidem.engine.scene import Scene
from tidem.engine.errors import CapacityError, InstabilityError
from tidem.engine.simulation import Simulation
from tidem.engine import walls

__all__ = ["Material", "MaterialTable", "ROCK", "SHEAR_BOX", "SOIL", "Scene", "Simulation",
           "CapacityError", "InstabilityError", "walls"]
