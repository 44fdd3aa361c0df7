"""Checkpoints of a Simulation: every Taichi field and the clock, to one .npz file.

A checkpoint restores a Simulation built from the same Scene (same sizes) to the
exact state it was saved in, contact histories included. Files are written
atomically (temporary file, then rename), so an interrupted save never leaves a
broken checkpoint behind.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import taichi as ti

from tidem.engine.history import HistoryTable
from tidem.io_atomic import atomic_path


def fields_of(sim) -> dict:
    """Every Taichi field of the simulation by name; a contact table's parts as
    <table>_<part> (tidem/engine/history.py)."""
    out = {}
    for name, value in vars(sim).items():
        if isinstance(value, (ti.ScalarField, ti.MatrixField, ti.StructField)):
            out[name] = value
        elif isinstance(value, HistoryTable):
            out.update({f"{name}_{part}": field for part, field in value.parts.items()})
    return out


def save(sim, path: str | os.PathLike, extra: dict | None = None) -> None:
    """Write the simulation's state to path (.npz), with `extra` (a JSON-able dict of the
    caller's own state) in the same file, so the two can never disagree."""
    arrays = {"extra": np.array(json.dumps(extra or {}))}
    for name, field in fields_of(sim).items():
        data = field.to_numpy()
        if isinstance(data, dict):
            arrays.update({f"{name}.{member}": value for member, value in data.items()})
        else:
            arrays[name] = data
    for k, vertex in enumerate(sim.tri_vertex):
        arrays[f"tri_vertex.{k}"] = vertex.to_numpy()
    arrays["clock"] = np.array([sim.time, sim.step_count, sim.rebuild_count, float(sim._need_rebuild)])
    path = Path(path)
    with atomic_path(path, suffix=".tmp.npz") as tmp:
        np.savez(tmp, **arrays)


def load(sim, path: str | os.PathLike) -> dict:
    """Restore a state saved by :func:`save` into a Simulation of the same scene; returns
    the saved `extra` dict."""
    with np.load(path) as data:
        try:
            for name, field in fields_of(sim).items():
                if isinstance(field, ti.StructField):
                    field.from_numpy({key.split(".", 1)[1]: data[key] for key in data.files
                                      if key.startswith(name + ".")})
                else:
                    field.from_numpy(data[name])
            for k, vertex in enumerate(sim.tri_vertex):
                vertex.from_numpy(data[f"tri_vertex.{k}"])
        except (KeyError, ValueError, AssertionError) as err:
            raise ValueError(f"checkpoint {path} does not match this scene ({err})") from None
        time_, steps, rebuilds, need = data["clock"]
        extra = json.loads(str(data["extra"])) if "extra" in data.files else {}
    sim.time, sim.step_count, sim.rebuild_count, sim._need_rebuild = float(time_), int(steps), int(rebuilds), bool(need)
    return extra
