"""Every write survives a kill (tidem/io/atomic.py, the run's checkpoints and --resume, the
sweep's cache): a run is killed with SIGKILL in the middle of each kind of write in turn
(tests/faults/sitecustomize.py stops the process after the temporary is written, before it
replaces the file), resumed after each kill, and its outputs are those of a run never killed,
with no half-written file and no temporary left. A full disk and a read-only folder get an
error that names the path."""
import contextlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.test_cli import tiny_case_toml

FAULTS = Path(__file__).parent / "faults"



def case(stresses: list) -> str:
    """A tiny case that snapshots its shear, whose consolidation takes two chunks (so that it
    checkpoints once)."""
    return tiny_case_toml("tiny-faults", normal_stresses_kpa=stresses, shear_strain_end=0.04, inertial_number=2e-3,
                          log_every_strain=0.005, snapshot_every_strain=0.01, consolidation_tolerance=0.001,
                          unbalanced_force_max=0.005)


def tidem(folder: Path, *arguments, kill_at: dict | None = None, checkpoints: bool = True):
    """`python -m tidem ARGUMENTS` in folder; kill_at: the write to die in (faults/sitecustomize.py);
    checkpoints: at every log row (TIDEM_CHECKPOINT_EVERY_S = 0), else the default interval."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(FAULTS), os.environ.get("PYTHONPATH")]))}
    env.pop("TIDEM_KILL_AT", None)
    if kill_at:
        env["TIDEM_KILL_AT"] = json.dumps({**kill_at, "marker": str(folder / f"killed-{kill_at['what']}")})
    if checkpoints:
        env["TIDEM_CHECKPOINT_EVERY_S"] = "0"
    return subprocess.run([sys.executable, "-m", "tidem", *arguments], cwd=folder, env=env, capture_output=True,
                          text=True, timeout=600)


def temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*.tmp*") if p.is_file()]


def without_timing(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("wall_seconds_this_process", "wall_seconds")}


def assert_same_outputs(run: Path, clean: Path) -> None:
    """The killed-and-resumed run's curves, snapshots and results are the clean run's, bitwise."""
    stresses = sorted(p.name for p in clean.glob("sigma_*"))
    assert sorted(p.name for p in run.glob("sigma_*")) == stresses
    for name in stresses:
        assert (run / name / "shear.csv").read_bytes() == (clean / name / "shear.csv").read_bytes(), name
        shots = sorted(p.name for p in (clean / name / "snapshots").glob("*.npz"))
        assert sorted(p.name for p in (run / name / "snapshots").glob("*.npz")) == shots
        for shot in shots:
            with np.load(run / name / "snapshots" / shot) as a, np.load(clean / name / "snapshots" / shot) as b:
                assert sorted(a.files) == sorted(b.files)
                for key in a.files:
                    np.testing.assert_array_equal(a[key], b[key], err_msg=f"{name}/{shot}: {key}")
        assert (without_timing(json.loads((run / name / "result.json").read_text()))
                == without_timing(json.loads((clean / name / "result.json").read_text())))
    tests = [[without_timing(t) for t in json.loads((d / "summary.json").read_text())["tests"]] for d in (run, clean)]
    assert tests[0] == tests[1]


def run_killed_in_turn(folder: Path, arguments: list, kills: list) -> None:
    """The run killed at each write of `kills` in turn (each time resumed), then resumed to its end."""
    for k, kill in enumerate(kills):
        done = tidem(folder, *arguments, *(["--resume"] if k else []), kill_at=kill)
        assert done.returncode == -9 and (folder / f"killed-{kill['what']}").exists(), \
            f"the run was not killed in its {kill['what']} write: {done.stdout[-1500:]}{done.stderr[-1500:]}"
        assert not [p for p in folder.rglob("*.csv") if not p.stat().st_size], "an empty CSV after a kill"
    done = tidem(folder, *arguments, "--resume")
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.fixture(scope="module")
def clean_runs(tmp_path_factory):
    """Runs never killed (the default checkpoint interval): one stress alone, two as an ensemble."""
    folder = tmp_path_factory.mktemp("clean")
    for name, stresses in (("one", [20.0]), ("two", [20.0, 40.0])):
        (folder / f"{name}.toml").write_text(case(stresses))
        done = tidem(folder, "run", f"{name}.toml", "--out", name, "--no-render", checkpoints=False)
        assert done.returncode == 0, done.stderr[-3000:]
    return folder


def test_a_run_killed_in_each_kind_of_write_resumes_to_the_outputs_of_a_run_never_killed(clean_runs, tmp_path):
    (tmp_path / "one.toml").write_text(case([20.0]))
    run_killed_in_turn(tmp_path, ["run", "one.toml", "--out", "out", "--no-render"], [
        {"what": "consolidation-checkpoint", "name": "checkpoint.npz", "nth": 1, "not_beside": "consolidation.json"},
        {"what": "shear-checkpoint", "name": "checkpoint.npz", "nth": 2, "beside": "consolidation.json"},
        {"what": "shear-log", "name": "shear.csv", "nth": 2},
        {"what": "snapshot", "name": "strain_*.npz", "nth": 2},
        {"what": "summary", "name": "summary.json", "nth": 1}])
    assert_same_outputs(tmp_path / "out", clean_runs / "one")
    assert not temporaries(tmp_path) and not (tmp_path / "out" / "sigma_20" / "checkpoint.npz").exists()


def test_an_ensemble_killed_in_its_checkpoint_write_resumes_to_the_outputs_of_a_run_never_killed(clean_runs, tmp_path):
    (tmp_path / "two.toml").write_text(case([20.0, 40.0]))
    run_killed_in_turn(tmp_path, ["run", "two.toml", "--out", "out", "--no-render"], [
        {"what": "ensemble-checkpoint", "name": "ensemble_checkpoint.npz", "nth": 3}])
    assert_same_outputs(tmp_path / "out", clean_runs / "two")
    assert not temporaries(tmp_path)


def test_a_sweep_killed_in_its_record_and_table_writes_holds_only_finished_runs_and_gives_the_same_table(
        clean_runs, tmp_path):
    """A worker killed writing its run's record: the cache holds no record, the sweep's fresh
    pool finishes that run from its folder. The sweep killed writing its table: no table and no
    temporary; the same command then writes the table from the cache, the run not redone."""
    (tmp_path / "one.toml").write_text(case([20.0]))
    arguments = ["sweep", "one.toml", "--out", "sweep"]
    done = tidem(tmp_path, *arguments, kill_at={"what": "record", "name": "record.json", "nth": 1})
    assert done.returncode == 0 and (tmp_path / "killed-record").exists(), done.stderr[-3000:]
    table = (tmp_path / "sweep" / "sweep.csv").read_text()
    (tmp_path / "sweep" / "sweep.csv").unlink()
    done = tidem(tmp_path, *arguments, kill_at={"what": "table", "name": "sweep.csv", "nth": 1})
    assert done.returncode == -9 and (tmp_path / "killed-table").exists()
    assert not (tmp_path / "sweep" / "sweep.csv").exists() and temporaries(tmp_path)  # the killed writer's
    done = tidem(tmp_path, *arguments)
    assert done.returncode == 0 and "FAILED" not in done.stderr
    assert (tmp_path / "sweep" / "sweep.csv").read_text() == table and not temporaries(tmp_path)
    [run] = [p.parent for p in (tmp_path / "sweep" / "runs").glob("*/run")]
    assert (run / "run" / "sigma_20" / "shear.csv").read_bytes() == (clean_runs / "one" / "sigma_20" / "shear.csv").read_bytes()
    record = json.loads((run / "record.json").read_text())
    assert record["status"] == "done" and record["tests"][0]["final_shear_strain"] >= 0.04


@contextlib.contextmanager
def mounted_tmpfs(folder: Path, options: str):
    """A tmpfs mounted at folder (root and a mount namespace that allow it; else the test is skipped)."""
    folder.mkdir(parents=True, exist_ok=True)
    if subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True).returncode:
        pytest.skip(f"cannot mount a tmpfs ({options}) here (needs root)")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 300 kB file system: the run's sample and first outputs fit, its snapshots do not."""
    with mounted_tmpfs(tmp_path / "small", "size=300k") as folder:
        yield folder


@pytest.fixture
def read_only(tmp_path):
    with mounted_tmpfs(tmp_path / "read-only", "ro,size=1m") as folder:
        yield folder


def test_a_disk_that_fills_mid_run_stops_it_naming_the_path_with_nothing_half_written(small_disk, tmp_path):
    (tmp_path / "one.toml").write_text(case([20.0]))
    done = tidem(tmp_path, "run", "one.toml", "--out", str(small_disk / "out"), "--no-render")
    assert done.returncode == 2, done.stderr[-2000:]
    [line] = [ln for ln in done.stderr.splitlines() if ln.startswith("tidem run: error:")]
    assert f"cannot write {small_disk / 'out'}" in line and "no space left on the device" in line
    assert not temporaries(small_disk)
    for path in (small_disk / "out").rglob("*"):  # everything written is whole
        if path.suffix == ".csv":
            pd.read_csv(path)
        elif path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".npz":
            with np.load(path) as data:
                [data[k] for k in data.files]


def test_a_read_only_output_folder_is_named_before_any_computation(read_only, tmp_path):
    (tmp_path / "one.toml").write_text(case([20.0]))
    for command in (["run", "one.toml"], ["sweep", "one.toml"]):
        done = tidem(tmp_path, *command, "--out", str(read_only / "out"))
        assert done.returncode == 2
        assert f"tidem {command[0]}: error: cannot write in {read_only / 'out'}: " in done.stderr
        assert "sample:" not in done.stderr and "Taichi" not in done.stdout + done.stderr  # nothing started
