"""tidem: discrete element direct shear tests of soil and soil-rock mixtures (Taichi)."""
import os

# Taichi prints a banner on import; keep stdout clean for --json and CSV users.
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")

__version__ = "0.1.0"
