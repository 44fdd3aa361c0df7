"""Run many specifications, each in its own process (Taichi is process-global), on a
local process pool or, given a scheduler address, on a Dask cluster (dask.distributed).

Results are cached on disk under CACHE/<spec key>/ (the run directory, and
record.json once it finished), so a finished run is never redone: a sweep killed
half way continues where it stopped when started again. A failed run is reported
with its error (CACHE/<key>/error.txt) and does not stop the others; it is tried
again next time.

Under load: the worker holds a lock on CACHE/<key>/run.lock while it runs a spec and
writes the record itself, so two sweeps sharing one cache at the same time never run
the same spec twice (the second waits, then reads the first's record); a local worker
process that dies (killed, out of memory) breaks only its pool: the runs not finished are
submitted again to a fresh pool, up to POOL_RESTARTS times, and a run cut short continues
from its finished stresses and checkpoints (run_spec), to the curves it would have given.
No worker outlives the sweep: each dies with its parent (tidem/processes.py), and on
Ctrl-C or SIGTERM the sweep kills its workers before it returns.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from tidem.io.atomic import atomic_write_text, remove_orphaned_temporaries
from tidem.processes import die_with_parent, end_workers
from tidem.sweep.spec import RunSpec

try:
    import fcntl
except ImportError:  # not POSIX: runs are not locked against a second sweep on the same cache
    fcntl = None


def run_spec(spec: RunSpec, run_dir: str, arch: str = "cpu", threads: int | None = None,
             ensemble: bool | None = None) -> dict:
    """Run one specification in this process (a pool or Dask worker): the direct shear test
    into run_dir, resumed from what a run of it cut short left there (run_case's resume: its
    finished stresses and checkpoints); returns its record (key, overrides, tests, envelope,
    wall seconds).
    ensemble: its normal stresses as one ensemble (tidem/engine/ensemble.py: the same curves,
    bitwise); None: always on a GPU, which it fills better, and on the CPU where run_case's
    rule says it pays (tidem.protocol.runner.ensemble_pays)."""
    from tidem.engine import backend
    backend.init(arch, threads=threads)
    from tidem.protocol.runner import holds_run_of, run_case
    if ensemble is None and backend.current() != "cpu":
        ensemble = True
    started = time.perf_counter()
    case = spec.case()
    summary = run_case(case, Path(run_dir), list(spec.sigmas()), quiet=True, resume=holds_run_of(run_dir, case),
                       ensemble=ensemble)
    return {"key": spec.key(), "overrides": spec.overrides, "status": "done", "tests": summary["tests"],
            "envelope": summary.get("envelope"), "wall_seconds": time.perf_counter() - started}


POOL_RESTARTS = 3


def worker_threads(cpus: int, workers: int) -> int:
    """Threads for each of `workers` local processes on `cpus` cores: the cores shared out, so
    that a sweep with fewer runs left than jobs (a diagnosis's one confirming run) steps each on
    several threads (the engine's state does not depend on its thread count, tests/engine/
    test_stepping.py)."""
    return max(1, cpus // max(1, workers))


def _safe_run(spec: RunSpec, run_dir: str, arch: str, threads: int | None, folder: str,
              ensemble: bool | None = None) -> dict:
    """Run the spec under its lock (folder: CACHE/<key>) and write its record or error there;
    a record another sweep wrote meanwhile is returned as cached."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "run.lock", "w") as lock:
        if fcntl is not None:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, or when this process dies
        if (folder / "record.json").exists():
            return {**json.loads((folder / "record.json").read_text()), "cached": True}
        try:
            record = run_spec(spec, run_dir, arch, threads, ensemble)
        except Exception as err:  # reported in the sweep's table, never hidden
            record = {"key": spec.key(), "overrides": spec.overrides, "status": "failed",
                      "error": f"{type(err).__name__}: {err}", "traceback": traceback.format_exc()}
            atomic_write_text(folder / "error.txt", record["traceback"])
            return {**record, "cached": False}
        atomic_write_text(folder / "record.json", json.dumps(record, indent=2, default=float))
        (folder / "error.txt").unlink(missing_ok=True)
        return {**record, "cached": False}


def run_sweep(specs: list[RunSpec], cache: Path, jobs: int | None = None, scheduler: str | None = None,
              arch: str = "cpu", progress=None, run_dirs: dict[str, Path] | None = None,
              ensemble: bool | None = None) -> list[dict]:
    """Records of all specs in their order: cached ones read back, the others run (jobs local
    processes, default all cores / 1 thread each, or on the Dask scheduler at `scheduler`,
    e.g. tcp://host:8786). progress(done, total, record) after each run. A run's directory is
    CACHE/<key>/run unless run_dirs {key: folder} names another; its record stays in CACHE/<key>/.
    ensemble: how each run's normal stresses are stepped (run_spec; None: where it pays)."""
    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    remove_orphaned_temporaries(cache)
    run_dirs = run_dirs or {}

    def run_dir(spec: RunSpec) -> str:
        return str(run_dirs.get(spec.key(), cache / spec.key() / "run"))
    records, todo = {}, []
    for spec in specs:
        key = spec.key()
        record_file = cache / key / "record.json"
        if record_file.exists():
            records[key] = {**json.loads(record_file.read_text()), "cached": True}
        elif key not in {s.key() for s in todo}:
            todo.append(spec)
    done = len(specs) - len(todo)
    if progress:
        progress(done, len(specs), None)

    def finished(record):
        nonlocal done
        records[record["key"]] = record
        done += 1
        if progress:
            progress(done, len(specs), record)

    def arguments(spec, threads):
        return spec, run_dir(spec), arch, threads, str(cache / spec.key()), ensemble

    if todo and scheduler:
        from dask.distributed import Client, as_completed as dask_completed
        with Client(scheduler) as client:
            futures = [client.submit(_safe_run, *arguments(spec, 1), pure=False) for spec in todo]
            for future in dask_completed(futures):
                finished(future.result())
    for attempt in range(POOL_RESTARTS + 1):
        todo = [spec for spec in todo if spec.key() not in records]
        if not todo or scheduler:
            break
        workers = min(jobs or os.cpu_count() or 1, len(todo))
        threads = worker_threads(os.cpu_count() or 1, workers)
        context = multiprocessing.get_context("spawn")
        try:
            with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=die_with_parent) as pool:
                try:
                    futures = [pool.submit(_safe_run, *arguments(spec, threads)) for spec in todo]
                    for future in as_completed(futures):
                        finished(future.result())
                except (KeyboardInterrupt, SystemExit):  # Ctrl-C, SIGTERM: no worker runs on
                    end_workers(pool)
                    raise
        except BrokenProcessPool:  # a worker died: the unfinished runs go to a fresh pool
            if attempt == POOL_RESTARTS:
                raise RuntimeError(f"the sweep's worker processes died {POOL_RESTARTS + 1} times; the finished "
                                   f"runs are kept in {cache}, the same command continues") from None
    return [records[spec.key()] for spec in specs]


def sweep_table(records: list[dict]):
    """One row per run: key, status, the overrides, per normal stress the peak and residual
    shear stress (Pa) and the maximum dilation (m), the envelope's cohesion (Pa) and
    friction angle (deg), the error of a failed run."""
    import pandas as pd
    rows = []
    for record in records:
        row = {"key": record["key"], "status": record["status"], **record["overrides"]}
        for test in record.get("tests", []):
            s = f"{test['sigma_n'] / 1e3:g}kPa"
            row.update({f"peak_{s}": test["peak_shear_stress"], f"residual_{s}": test["residual_shear_stress"],
                        f"max_dilation_{s}": test["max_dilation"]})
        env = record.get("envelope") or {}
        row.update({"cohesion": env.get("cohesion"), "friction_deg": env.get("friction_deg"),
                    "error": record.get("error", "")})
        rows.append(row)
    return pd.DataFrame(rows)
