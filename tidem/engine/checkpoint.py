"""Checkpoints of a Simulation: its state fields (tidem.engine.fields.STATE_FIELDS) and
the clock, to one .npz file.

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

from tidem.engine.fields import state_fields
from tidem.io_atomic import atomic_path


def save(sim, path: str | os.PathLike, extra: dict | None = None) -> None:
    """Write the simulation's state to path (.npz), with `extra` (a JSON-able dict of the
    caller's own state) in the same file, so the two can never disagree."""
    arrays = {"extra": np.array(json.dumps(extra or {}))}
    for name, field in state_fields(sim).items():
        data = field.to_numpy()
        if isinstance(data, dict):
            arrays.update({f"{name}.{member}": value for member, value in data.items()})
        else:
            arrays[name] = data
    arrays["clock"] = np.array([sim.step_count, sim.rebuild_count])
    arrays["member_time"] = np.array(sim.member_time)  # each member's clock (one for a plain scene)
    arrays["member_steps"] = np.array(sim.member_steps)
    arrays["frozen"] = sim._frozen.copy()
    arrays["need_rebuild"] = sim._need_rebuild.copy()
    path = Path(path)
    with atomic_path(path, suffix=".tmp.npz") as tmp:
        np.savez(tmp, **arrays)


def saved_extra(path: str | os.PathLike) -> dict:
    """The `extra` dict of a checkpoint saved by :func:`save`, read without a Simulation (to
    build the one it belongs to)."""
    with np.load(path) as data:
        return json.loads(str(data["extra"])) if "extra" in data.files else {}


def load(sim, path: str | os.PathLike) -> dict:
    """Restore a state saved by :func:`save` into a Simulation of the same scene; returns
    the saved `extra` dict."""
    with np.load(path) as data:
        try:
            for name, field in state_fields(sim).items():
                if isinstance(field, ti.StructField):
                    field.from_numpy({key.split(".", 1)[1]: data[key] for key in data.files
                                      if key.startswith(name + ".")})
                else:
                    field.from_numpy(data[name])
            steps, rebuilds = data["clock"]
            member_time, member_steps, need = data["member_time"], data["member_steps"], data["need_rebuild"]
            frozen = data["frozen"]
            if len(member_time) != sim.n_members:
                raise ValueError(f"it holds {len(member_time)} members' clocks, the scene {sim.n_members}")
        except (KeyError, ValueError, AssertionError) as err:
            raise ValueError(f"checkpoint {path} does not match this scene ({err})") from None
        extra = json.loads(str(data["extra"])) if "extra" in data.files else {}
    sim.member_time = [float(t) for t in member_time]
    sim.member_steps = [int(k) for k in member_steps]
    sim._frozen = frozen.astype(bool)
    sim.step_count, sim.rebuild_count, sim._need_rebuild = int(steps), int(rebuilds), need.astype(bool)
    return extra
