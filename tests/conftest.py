"""Test session setup: Taichi on the CPU, float64 (every test runs without a GPU)."""
import pytest

from tidem.engine import backend

backend.init("cpu")


@pytest.fixture
def rng():
    import numpy as np
    return np.random.default_rng(12345)
