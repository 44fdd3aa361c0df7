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

from tidem.engine import field_copy
from tidem.engine.fields import state_fields
from tidem.io.atomic import atomic_path


def _leaves(sim) -> dict:
    """The state fields (tidem.engine.fields.state_fields) with each struct field's members
    as fields of their own, named <field>.<member>: the arrays a checkpoint holds."""
    leaves = {}
    for name, field in state_fields(sim).items():
        if isinstance(field, ti.StructField):
            leaves.update({f"{name}.{key}": field.get_member_field(key) for key in field.keys})
        else:
            leaves[name] = field
    return leaves


def save(sim, path: str | os.PathLike, extra: dict | None = None) -> None:
    """Write the simulation's state to path (.npz), with `extra` (a JSON-able dict of the
    caller's own state) in the same file, so the two can never disagree. The fields are read
    by one kernel (tidem/engine/field_copy.py), compiled at the first save."""
    leaves = _leaves(sim)
    arrays = dict(zip(leaves, field_copy.read(leaves.values(), sim._copy_kernels)))
    arrays["extra"] = np.array(json.dumps(extra or {}))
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
    """Restore a state saved by :func:`save` into a Simulation of the same scene (the fields
    written by one kernel); returns the saved `extra` dict."""
    with np.load(path) as data:
        try:
            field_copy.write([(field, data[name]) for name, field in _leaves(sim).items()])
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
