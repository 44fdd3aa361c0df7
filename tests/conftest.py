"""Test session setup: Taichi on the CPU, float64 (every test runs without a GPU), and a
sample cache of the session's own (never the user's ~/.cache/tidem)."""
import os
import tempfile

from tidem.engine import backend

os.environ["TIDEM_CACHE"] = tempfile.mkdtemp(prefix="tidem-test-cache-")
backend.init("cpu")
