"""The sweep executor (tidem/sweep/executor.py): local pool and Dask give the same runs,
a finished run is never redone, a failed run is reported without stopping the others."""
import json

import pytest

from tidem.case import CaseError
from tidem.sweep.executor import run_sweep, sweep_table
from tidem.sweep.spec import RunSpec, grid

# a tiny test: few spheres, 2 % of shear strain, no snapshots
TINY = {"name": "tiny-sweep", "box": {"length": 0.1, "width": 0.1, "height": 0.1},
        "soil": {"radius_min": 0.007, "radius_max": 0.011, "cohesion_kpa": 0.0, "rolling": False},
        "test": {"normal_stresses_kpa": [20.0], "shear_strain_end": 0.02, "inertial_number": 2e-3,
                 "log_every_strain": 0.005, "snapshot_every_strain": 0.0}}


@pytest.fixture(scope="module")
def pool_runs(tmp_path_factory):
    cache = tmp_path_factory.mktemp("pool")
    specs = grid(TINY, ["soil.friction_deg=10,30"])
    return specs, cache, run_sweep(specs, cache, jobs=2)


def test_the_grid_is_every_combination_and_checked_first():
    specs = grid(TINY, ["soil.friction_deg=10,20,30", "wall.friction_deg=0,8"])
    assert len(specs) == 6 and len({s.key() for s in specs}) == 6
    assert specs[1].overrides == {"soil.friction_deg": 10, "wall.friction_deg": 8}
    with pytest.raises(CaseError, match=r"\[soil\] friction_deg = 95 is outside the allowed range"):
        grid(TINY, ["soil.friction_deg=10,95"])


def test_local_pool_runs_and_tabulates(pool_runs):
    specs, _, records = pool_runs
    assert [r["status"] for r in records] == ["done", "done"]
    table = sweep_table(records)
    assert list(table["soil.friction_deg"]) == [10, 30]
    # more friction, more strength: the sweep reports what each run gave
    assert table["peak_20kPa"].iloc[1] > table["peak_20kPa"].iloc[0]


@pytest.mark.slow  # a local Dask cluster of two workers runs the pool's two tiny specs again: 1 min
def test_a_dask_cluster_gives_the_same_results_as_the_local_pool(pool_runs, tmp_path):
    from dask.distributed import LocalCluster
    specs, _, records = pool_runs
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        on_dask = run_sweep(specs, tmp_path, scheduler=cluster.scheduler_address)
    # the engine is deterministic: bitwise the same results (all but the wall-clock times)
    def results(records):
        return [[{k: v for k, v in t.items() if k != "wall_seconds_this_process"} for t in r["tests"]]
                for r in records]
    assert results(on_dask) == results(records)
    assert not any(r["cached"] for r in on_dask)


def test_a_stopped_sweep_resumes_without_redoing_finished_runs(pool_runs):
    specs, cache, records = pool_runs
    first = json.loads((cache / specs[0].key() / "record.json").read_text())
    # as if the sweep had stopped after its first two runs: add a failing run and start it again
    failing = RunSpec(TINY, {"soil.friction_deg": 10}, normal_stresses_kpa=(-5.0,))
    again = run_sweep(specs + [failing], cache, jobs=2)
    assert [r["cached"] for r in again] == [True, True, False]
    assert again[0]["wall_seconds"] == first["wall_seconds"]  # read back, not rerun
    assert again[2]["status"] == "failed" and "normal stress -5.0 kPa is outside the allowed range" in again[2]["error"]
    assert (cache / failing.key() / "error.txt").exists() and not (cache / failing.key() / "record.json").exists()


def _in_thread(function, *args, **kwargs):
    import threading
    result = {}
    thread = threading.Thread(target=lambda: result.update(value=function(*args, **kwargs)))
    thread.start()
    return thread, result


def test_a_worker_killed_mid_run_does_not_stop_the_sweep(tmp_path):
    import multiprocessing
    import os
    import signal
    import time
    long = {**TINY, "test": {**TINY["test"], "shear_strain_end": 0.08}}  # runs of some 10 s
    specs = grid(long, ["soil.friction_deg=12,24"])
    before = {p.pid for p in multiprocessing.active_children()}  # e.g. a Dask cluster's processes winding down
    thread, result = _in_thread(run_sweep, specs, tmp_path, jobs=2)

    def shearing():  # the runs that have begun their shear log and not finished
        return [s for s in specs if (tmp_path / s.key() / "run" / "sigma_20" / "shear.csv").exists()
                and not (tmp_path / s.key() / "record.json").exists()]
    started = time.monotonic()
    while not shearing() and time.monotonic() - started < 120:
        time.sleep(0.05)
    workers = [p for p in multiprocessing.active_children() if p.pid not in before]
    cut_short = shearing()
    assert cut_short and workers, "no run was caught in its shear"
    os.kill(workers[0].pid, signal.SIGKILL)  # it breaks the pool: every run not finished is cut short
    thread.join()
    records = result["value"]
    assert [r["status"] for r in records] == ["done", "done"]
    for spec in specs:  # every run whole: its curve reaches the end strain
        assert json.loads((tmp_path / spec.key() / "record.json").read_text())["tests"][0]["final_shear_strain"] >= 0.08
    # a run cut short, run again in the folder it left, gives the curve of a run never cut short
    from tidem.sweep.executor import run_spec
    spec = cut_short[0]
    clean = run_spec(spec, str(tmp_path / "clean"))
    again = json.loads((tmp_path / spec.key() / "record.json").read_text())
    assert ((tmp_path / spec.key() / "run" / "sigma_20" / "shear.csv").read_bytes()
            == (tmp_path / "clean" / "sigma_20" / "shear.csv").read_bytes())
    for one, other in zip(again["tests"], clean["tests"]):
        del one["wall_seconds_this_process"], other["wall_seconds_this_process"]
        assert json.loads(json.dumps(one, default=float)) == json.loads(json.dumps(other, default=float))


def test_two_sweeps_sharing_one_cache_run_each_spec_once(tmp_path):
    specs = grid(TINY, ["soil.friction_deg=14,22"])
    first, a = _in_thread(run_sweep, specs, tmp_path, jobs=2)
    second, b = _in_thread(run_sweep, specs, tmp_path, jobs=2)
    first.join()
    second.join()
    for ra, rb in zip(a["value"], b["value"]):
        assert ra["status"] == rb["status"] == "done"
        assert sorted([ra["cached"], rb["cached"]]) == [False, True]  # one ran it, the other read its record
        assert ra["tests"] == rb["tests"]


def test_the_cores_are_shared_out_among_the_runs_left():
    from tidem.sweep.executor import worker_threads
    # one confirming run on two cores gets both; two runs one each; never fewer than one
    assert [worker_threads(2, 1), worker_threads(2, 2), worker_threads(16, 3), worker_threads(2, 4)] == [2, 1, 5, 1]


def test_a_run_cut_short_is_resumed_from_its_folder_and_another_cases_folder_is_not(tmp_path, monkeypatch):
    """run_spec resumes (run_case's resume: finished stresses kept, checkpoints continued,
    tests/protocol/test_direct_shear.py) exactly where the run folder holds a run of the
    spec's own case: not in an empty folder, nor in one another case was run in."""
    import tidem.protocol.runner as runner
    from tidem.sweep.executor import run_spec
    asked = []

    def recorded_run_case(case, out, sigmas, quiet, resume, ensemble):
        asked.append(resume)
        (out / "case.json").parent.mkdir(parents=True, exist_ok=True)
        (out / "case.json").write_text(json.dumps(runner._settings(case)))
        return {"tests": [], "envelope": None}

    monkeypatch.setattr(runner, "run_case", recorded_run_case)
    spec, other = grid(TINY, ["soil.friction_deg=10,30"])
    run_spec(spec, str(tmp_path / "a"))  # an empty folder
    run_spec(spec, str(tmp_path / "a"))  # the folder its own run left
    run_spec(other, str(tmp_path / "a"))  # the folder of another case's run
    assert asked == [False, True, False]
