"""Test session setup: Taichi on the CPU, float64 (every test runs without a GPU), kernels
compiled fast (Taichi's IR optimisation off: bitwise the same results, see
tidem.engine.backend.init; the variable reaches the runs the tests start as
subprocesses), and a sample cache of the session's own (never the user's ~/.cache/tidem)."""
import os
import tempfile

from tidem.engine import backend

os.environ["TIDEM_CACHE"] = tempfile.mkdtemp(prefix="tidem-test-cache-")
os.environ[backend.FAST_COMPILE_VARIABLE] = "1"
backend.init("cpu")
