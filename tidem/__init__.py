"""tidem: discrete element direct shear tests of soil and soil-rock mixtures (Taichi)."""
__version__ = "0.1.0"
