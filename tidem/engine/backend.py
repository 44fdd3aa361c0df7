"""Taichi backend selection: one code path on CPU, CUDA, Vulkan or Metal."""
from __future__ import annotations

import contextlib
import sys

import taichi as ti

ARCHES = ("auto", "cpu", "cuda", "vulkan", "metal")
_state = {"arch": None}


def init(arch: str = "auto", *, threads: int | None = None, debug: bool = False) -> str:
    """Initialise Taichi once per process and return the backend in use.

    arch: one of ARCHES; 'auto' takes a CUDA GPU when one is present, else the CPU.
    float64 is the default precision (Vulkan and Metal may lack it: Taichi
    then reports an error naming the type). Calling again with the same arch
    is a no-op; another arch in the same process is an error (Taichi state is
    process-global).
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
    kwargs = {"default_fp": ti.f64, "default_ip": ti.i32, "debug": debug, "log_level": ti.WARN}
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


def current() -> str:
    """The backend in use, initialising the default (auto) if needed."""
    return _state["arch"] or init("auto")
