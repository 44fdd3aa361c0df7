"""Test session setup: Taichi on the CPU, float64 (every test runs without a GPU)."""
from tidem.engine import backend

backend.init("cpu")
