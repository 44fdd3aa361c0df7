"""No process outlives its command (tidem/processes.py): a sweep, a repeated-specimens run
and a gap diagnosis, each killed by a real signal while its pool workers run, leave no worker
alive a few seconds later; on SIGTERM and Ctrl-C the command says what it kept and how to go on."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from tests.test_cli import tiny_case_toml

# runs of some 10 s each, so that the signal comes while the workers compute
CASE = tiny_case_toml("tiny-signals", normal_stresses_kpa=[20.0, 40.0], shear_strain_end=0.08, inertial_number=2e-3,
                      log_every_strain=0.005, snapshot_every_strain=0.0)


def descendants(pid: int) -> list[int]:
    """Every process below pid (Linux /proc), children first."""
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            children = (task / "children").read_text().split()
        except OSError:
            continue
        for child in map(int, children):
            found += [child, *descendants(child)]
    return found


def alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting for its parent)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def observed_index(folder: Path) -> Path:
    """A two-curve observed index in the case's box (the diagnosis only needs it to start)."""
    for sigma in (20, 40):
        pd.DataFrame({"shear_strain": [0.0, 0.04, 0.08], "shear_stress": [0.0, 600.0 * sigma, 650.0 * sigma],
                      "normal_disp": [0.0, 0.0, 0.0]}).to_csv(folder / f"obs_{sigma}.csv", index=False)
    (folder / "observed.toml").write_text("box_length = 0.1\nbox_width = 0.1\n" + "".join(
        f'[[curve]]\nsigma_kpa = {s}\nfile = "obs_{s}.csv"\n' for s in (20, 40)))
    return folder / "observed.toml"


COMMANDS = {
    "sweep": lambda d: ["sweep", str(d / "case.toml"), "--set", "soil.friction_deg=12,24", "--out", str(d / "out")],
    "run --seeds": lambda d: ["run", str(d / "case.toml"), "--seeds", "2", "--out", str(d / "out")],
    "gap diagnose": lambda d: ["gap", "diagnose", "--case", str(d / "case.toml"), "--observed",
                               str(observed_index(d)), "--seeds", "3", "--effects", "wall_friction", "--no-probes",
                               "--out", str(d / "out")],
}


def command_line(pid: int) -> str:
    """A process's command line ('' once it has ended: a short-lived child may go between listing and reading)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return ""


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads the process tree from Linux's /proc")
@pytest.mark.parametrize("command, signum", [
    ("sweep", signal.SIGKILL), ("sweep", signal.SIGTERM), ("sweep", signal.SIGINT),
    ("run --seeds", signal.SIGKILL), ("run --seeds", signal.SIGTERM),
    ("gap diagnose", signal.SIGKILL), ("gap diagnose", signal.SIGTERM)])
def test_no_worker_outlives_a_command_stopped_by_a_signal(tmp_path, command, signum):
    (tmp_path / "case.toml").write_text(CASE)
    process = subprocess.Popen([sys.executable, "-m", "tidem", *COMMANDS[command](tmp_path)], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    started, workers = time.monotonic(), []
    while time.monotonic() - started < 120 and process.poll() is None:  # until two workers hold a run's lock
        locks = list((tmp_path / "out").rglob("run.lock"))
        workers = [p for p in descendants(process.pid) if "spawn_main" in command_line(p)]
        if len(locks) >= 2 and len(workers) >= 2:
            break
        time.sleep(0.1)
    everything = descendants(process.pid)  # the workers and the pool's resource tracker
    assert process.poll() is None and len(workers) >= 2, f"the workers never started: {process.communicate()[0]}"
    os.kill(process.pid, signum)
    output = process.communicate(timeout=60)[0]
    deadline = time.monotonic() + 10
    while any(alive(p) for p in everything) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in everything if alive(p)], f"processes left 10 s after {signum.name}"
    if signum != signal.SIGKILL:
        assert process.returncode == 128 + signum
        assert f"stopped by {signum.name}; what finished is kept in {tmp_path / 'out'}" in output
        assert "run the same command again to continue" in output
