"""Test session setup: Taichi on the CPU, float64 (every test runs without a GPU), kernels
compiled fast (Taichi's IR optimisation off: bitwise the same results, see
tidem.engine.backend.init; the variable reaches the runs the tests start as
subprocesses), and a sample cache of the session's own (never the user's ~/.cache/tidem).

The default run spreads the tests over one worker process per core (pytest-xdist,
pyproject.toml): most of a test's time is Taichi compiling its kernels on one thread, so
each worker steps on one CPU thread (TI_CPU_MAX_NUM_THREADS, which the runs a test starts as
subprocesses inherit) and the workers share one sample cache. A test marked
``two_threads`` (the lanes: one per thread) runs in a fresh process with two threads while
no other test runs (a file lock that every other test holds shared)."""
import fcntl
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tidem.engine import backend

RUN_ID = os.environ.get("PYTEST_XDIST_TESTRUNUID")  # one per pytest run, the same in its workers
if RUN_ID:
    os.environ["TI_CPU_MAX_NUM_THREADS"] = "1"
    CACHE = Path(tempfile.gettempdir()) / f"tidem-test-cache-{RUN_ID}"
    CACHE.mkdir(exist_ok=True)
    os.environ["TIDEM_CACHE"] = str(CACHE)
else:
    os.environ["TIDEM_CACHE"] = tempfile.mkdtemp(prefix="tidem-test-cache-")
os.environ[backend.FAST_COMPILE_VARIABLE] = "1"
backend.init("cpu")
CPU_LOCK = Path(os.environ["TIDEM_CACHE"]) / "cpu.lock"


def pytest_configure(config):
    config.addinivalue_line("markers", "two_threads: steps lanes, so runs where Taichi has two CPU threads")


@pytest.fixture(autouse=True)
def _cpu_share(request):
    """Every test holds the CPU lock shared, so that a two_threads test (exclusive) runs alone."""
    if request.node.get_closest_marker("two_threads"):
        yield
        return
    with open(CPU_LOCK, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_SH)
        yield


def pytest_pyfunc_call(pyfuncitem):
    """A two_threads test in a process whose Taichi has fewer threads: run it again in a fresh
    process with two, holding the CPU lock exclusively; its failure is this test's."""
    if not pyfuncitem.get_closest_marker("two_threads") or backend.cpu_threads() >= 2:
        return None
    env = {**os.environ, "TI_CPU_MAX_NUM_THREADS": "2"}
    env.pop("PYTEST_XDIST_TESTRUNUID", None)
    env.pop("PYTEST_XDIST_WORKER", None)
    command = [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", "-m", "",
               pyfuncitem.nodeid]
    with open(CPU_LOCK, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        done = subprocess.run(command, env=env, cwd=pyfuncitem.config.rootpath, capture_output=True, text=True)
    assert done.returncode == 0, f"{pyfuncitem.nodeid} on two threads failed:\n{done.stdout[-6000:]}{done.stderr[-3000:]}"
    return True
