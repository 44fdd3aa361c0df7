"""The lifetime of the processes tidem starts (a sweep's pool workers, YADE): none outlives
the command that started it.

A child process calls :func:`die_with_parent` first (a pool's initializer, a subprocess's
preexec_fn): on Linux the kernel sends it SIGKILL the moment its parent dies, however the
parent died (SIGKILL included); elsewhere a watchdog thread ends a pool worker within a
second of its parent's death (a subprocess that execs another program, such as YADE, loses
the thread: there only the parent's own clean-up on SIGTERM or Ctrl-C ends it). It also ignores SIGINT: on Ctrl-C the parent ends its children itself
(:func:`stop_signals_raise`), keeps what finished and says how to continue."""
from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Stopped(KeyboardInterrupt):
    """The command was asked to stop (SIGTERM, SIGINT/Ctrl-C, SIGHUP); signum says by which signal."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum


def die_with_parent() -> None:
    """Make this (child) process end when its parent does; ignore SIGINT (the parent handles it)."""
    parent = os.getppid()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
            if os.getppid() != parent:  # the parent died before the request took effect
                os._exit(1)
            return
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="tidem-parent-watch").start()


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def _raise_stopped(signum, frame):
    raise Stopped(signum)


def stop_signals_raise() -> None:
    """In the command's main process: SIGTERM, SIGINT and SIGHUP raise :class:`Stopped`,
    so that the pools on the way out end their workers (tidem.sweep.executor) and the
    command reports what it kept."""
    for name in ("SIGTERM", "SIGINT", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _raise_stopped)


def end_workers(pool) -> None:
    """Kill a concurrent.futures.ProcessPoolExecutor's worker processes now (the runs they
    were doing are cut short; their checkpoints stay) and shut the pool down without waiting."""
    kill = getattr(pool, "kill_workers", None)  # Python 3.14
    if kill is not None:
        kill()
    else:
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.kill()
    pool.shutdown(wait=False, cancel_futures=True)
