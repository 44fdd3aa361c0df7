"""Taichi backend selection: one code path on CPU, CUDA, Vulkan or Metal."""
from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

import taichi as ti

ARCHES = ("auto", "cpu", "cuda", "vulkan", "metal")
FAST_COMPILE_VARIABLE = "TIDEM_FAST_COMPILE"
_state = {"arch": None}


def init(arch: str = "auto", *, threads: int | None = None, debug: bool = False,
         fast_compile: bool | None = None) -> str:
    """Initialise Taichi once per process and return the backend in use.

    arch: one of ARCHES; 'auto' takes a CUDA GPU when one is present, else the CPU.
    float64 is the default precision (Vulkan and Metal may lack it: Taichi
    then reports an error naming the type). Floating point is IEEE-exact
    (Taichi's fast_math off), so results do not depend on how the kernels are
    optimised. On the CPU, Taichi's control-flow-graph pass (store forwarding and
    dead-store elimination on its IR, which LLVM does again) is off: it took three
    quarters of the step's compilation (the 1,628-sphere shear sample's first launch
    of the step, 1,000 steps included, 22 s against 5.4 s) and the kernels ran no
    slower without it (paired, 0.95-1.01x the time a step), with bitwise the same
    results. fast_compile (default: the
    environment variable TIDEM_FAST_COMPILE set to 1) turns Taichi's own IR
    optimisation off altogether: that first launch takes 3.3 s instead of 5.4 s and
    runs slower (the 1,628-sphere shear step 10 % in lanes; a 10,000-sphere bed
    6 % serially, 20 % in parallel), with bitwise the same results; for many
    short runs such as the tests.
    Calling again with the same arch is a no-op; another arch in the same
    process is an error (Taichi state is process-global).
    """
    if arch not in ARCHES:
        raise ValueError(f"--arch '{arch}' is not one of {', '.join(ARCHES)}")
    if _state["arch"] is not None:
        if arch not in ("auto", _state["arch"]):
            raise RuntimeError(f"Taichi is already running on {_state['arch']}; "
                               f"start a new process to use {arch}")
        return _state["arch"]
    if arch == "auto":
        # ti.gpu probes Vulkan too, which crashes some GPU-less hosts: try CUDA only.
        arch = "cuda" if ti.lang.misc.is_arch_supported(ti.cuda) else "cpu"
    target = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "metal": ti.metal}[arch]
    if fast_compile is None:
        fast_compile = os.environ.get(FAST_COMPILE_VARIABLE) == "1"
    kwargs = {"default_fp": ti.f64, "default_ip": ti.i32, "debug": debug, "log_level": ti.WARN,
              "fast_math": False, "advanced_optimization": not fast_compile,
              "cfg_optimization": target != ti.cpu}
    folder = kernel_cache_folder()
    if folder:
        kwargs["offline_cache_file_path"] = folder
    if threads:
        kwargs["cpu_max_num_threads"] = threads
    with contextlib.redirect_stdout(sys.stderr):  # Taichi announces the arch on stdout
        ti.init(arch=target, **kwargs)
    used = ti.lang.impl.current_cfg().arch
    _state["arch"] = "cpu" if used in (ti.x64, ti.arm64) else used.name
    if _state["arch"] != arch:
        raise RuntimeError(f"--arch {arch} is not available on this machine (Taichi fell back to "
                           f"{_state['arch']}); use --arch cpu or auto")
    return _state["arch"]


def kernel_cache_folder(slots: int = 64) -> str | None:
    """A Taichi offline kernel cache folder that no other live process uses, so that parallel
    runs (a sweep's workers, two diagnoses) never contend for one cache's lock: the first
    slot <root>/<k> whose lock file this process can hold, held until it exits; the root is
    $TIDEM_KERNEL_CACHE, else $TIDEM_CACHE/taichi (default ~/.cache/tidem/taichi). None
    (Taichi's own folder) where file locks are unavailable or every slot is taken."""
    try:
        import fcntl
    except ImportError:  # not POSIX
        return None
    root = Path(os.environ.get("TIDEM_KERNEL_CACHE")
                or Path(os.environ.get("TIDEM_CACHE", Path.home() / ".cache" / "tidem")) / "taichi")
    for k in range(slots):
        folder = root / str(k)
        folder.mkdir(parents=True, exist_ok=True)
        handle = open(folder / "slot.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _state.setdefault("slots", []).append(handle)  # the lock lasts as long as the handle
        return str(folder)
    return None


def current() -> str:
    """The backend in use, initialising the default (auto) if needed."""
    return _state["arch"] or init("auto")


def cpu_threads() -> int:
    """Threads of the CPU backend (Taichi's cpu_max_num_threads)."""
    current()
    return int(ti.lang.impl.current_cfg().cpu_max_num_threads)
