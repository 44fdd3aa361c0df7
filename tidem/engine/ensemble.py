"""Ensembles: several independent samples stepped as one Simulation, one launch for all.

A GPU fills only with tens of thousands of spheres, and a direct shear sample has a few
hundred to a few thousand; the normal stresses of a test, the seeds of a sweep or the
runs of a gap diagnosis are independent samples that can share the launches instead.
:func:`combine` joins scenes into one whose members (:class:`tidem.engine.scene.Member`)
never touch: the engine searches contacts within a member, and each member keeps its own
time step, clock, skin, neighbour grid, rebuilds and wall-sum chunks, so that each
member's state is bitwise the state a simulation of its scene alone reaches in the same
steps (tested). :class:`MemberView` reads and drives one member through the Simulation
methods a protocol uses; :func:`run_together` steps the members' protocols, each given
exactly the steps it asks for.

On this project's 2-core CPU an ensemble's step costs what its members' steps cost alone;
a run of a case's normal stresses gains from compiling the kernels once (benchmarks/README.md).
"""
from __future__ import annotations

from dataclasses import replace
from typing import Generator, Sequence

import numpy as np
import taichi as ti

from tidem.engine.readback import StateReadback
from tidem.engine.scene import Member, Scene

SHARED_SETTINGS = ("gravity", "damping", "density_scale", "facet_radius_factor", "cohesion_on_new_contacts",
                   "sphere_order")


def combine(scenes: Sequence[Scene]) -> Scene:
    """One scene of the given scenes as independent members, in order: member k's walls are
    named "<name>@k", its materials, clumps and spheres follow the earlier members'. The
    members must agree on SHARED_SETTINGS (ValueError naming the setting otherwise)."""
    if not scenes:
        raise ValueError("an ensemble needs at least one scene")
    first = scenes[0]
    for k, scene in enumerate(scenes):
        scene.validate()
        for name in SHARED_SETTINGS:
            if getattr(scene, name) != getattr(first, name):
                raise ValueError(f"ensemble member {k}: {name} = {getattr(scene, name)!r} differs from member 0's "
                                 f"{getattr(first, name)!r}; the members of an ensemble share it")
    out = Scene(**{name: getattr(first, name) for name in SHARED_SETTINGS},
                max_neighbors=max(s.max_neighbors for s in scenes),
                max_wall_contacts=max(s.max_wall_contacts for s in scenes))
    for k, scene in enumerate(scenes):
        alone = scene.resolved_members()[0]
        materials, clumps = len(out.materials.materials), len(out.clumps)
        member = Member(out.n_spheres, scene.n_spheres, len(out.walls), len(scene.walls), clumps,
                        len(scene.clumps), alone.timestep, alone.skin)
        for material in scene.materials.materials:
            out.materials.add(material)
        for (a, b), rule in scene.materials.pair_rules.items():
            out.materials.pair_rules[(a + materials, b + materials)] = rule
        for position, radius, material, velocity, spin, blocked, clump in scene._spheres:
            out._spheres.append((position, radius, material + materials, velocity, spin, blocked,
                                 clump + clumps if clump >= 0 else -1))
        out.clumps += scene.clumps
        out.clump_velocities += scene.clump_velocities
        for wall in scene.walls:
            out.add_wall(replace(wall, name=f"{wall.name}@{k}", material=wall.material + materials))
        out.members.append(member)
    return out


class MemberView(StateReadback):
    """Member k of an ensemble Simulation, read and driven as a Simulation of its own scene
    (`scene`) is: spheres, clumps and walls numbered as in that scene, its walls by their
    own names, its clock. It does not step: :func:`run_together` steps the ensemble."""

    def __init__(self, sim, k: int, scene: Scene):
        self.sim, self.k, self.scene = sim, k, scene
        m = sim.members[k]
        self.member = m
        self.n, self.n_clumps = m.count, m.clump_count
        self.wall_names = [name.rsplit("@", 1)[0] for name in sim.wall_names[m.wall_first:m.wall_first + m.wall_count]]
        self._spheres = slice(m.first, m.first + m.count)
        self._walls = slice(m.wall_first, m.wall_first + m.wall_count)
        self._clumps = slice(m.clump_first, m.clump_first + m.clump_count)
        self.dt = sim.member_dt[k]

    def __getattr__(self, name):
        """The ensemble's Taichi fields, which the read-back methods slice to this member."""
        value = getattr(self.sim, name)
        if not isinstance(value, ti.Field):
            raise AttributeError(f"an ensemble member has no '{name}': step the ensemble (run_together)")
        return value

    @property
    def time(self) -> float:
        return self.sim.member_time[self.k]

    @property
    def step_count(self) -> int:
        return self.sim.member_steps[self.k]

    def _in_scene_order(self, field) -> np.ndarray:
        return self.sim._in_scene_order(field)[self._spheres]

    def _per_wall(self, field) -> np.ndarray:
        return self.sim._per_wall(field)[self._walls]

    def _per_clump(self, *fields) -> list[np.ndarray]:
        return [values[self._clumps] for values in self.sim._per_clump(*fields)]

    def clump_ids(self) -> np.ndarray:
        ids = self.sim.clump_ids()[self._spheres]
        return np.where(ids >= 0, ids - self.member.clump_first, -1)

    def contacts(self) -> dict[str, np.ndarray]:
        c = self.sim.contacts()
        mine = (c["id1"] >= self.member.first) & (c["id1"] < self.member.first + self.n)
        out = {key: value[mine] for key, value in c.items()}
        out["id1"], out["id2"] = out["id1"] - self.member.first, out["id2"] - self.member.first
        return out

    def wall_contacts_table(self) -> dict[str, np.ndarray]:
        c = self.sim.wall_contacts_table()
        mine = (c["sphere"] >= self.member.first) & (c["sphere"] < self.member.first + self.n)
        out = {key: value[mine] for key, value in c.items()}
        out["sphere"] = out["sphere"] - self.member.first
        out["wall"] = out["wall"] - self.member.wall_first
        out["face"] = out["face"] - self.sim.member_faces[self.k]
        return out

    def wall_index(self, name: str) -> int:
        if name not in self.wall_names:
            raise KeyError(f"no wall named '{name}'; walls are {self.wall_names}")
        return self.wall_names.index(name)

    def set_wall_velocity(self, name: str, velocity) -> None:
        self.sim.set_wall_velocity(self._name(name), velocity)

    def set_wall_servo(self, name: str, *args, **kwargs) -> None:
        self.sim.set_wall_servo(self._name(name), *args, **kwargs)

    def release_wall_servo(self, name: str) -> None:
        self.sim.release_wall_servo(self._name(name))

    def set_cohesion_now(self) -> None:
        self.sim.set_cohesion_now_in([self.k])

    def release_clumps(self, ids) -> None:
        self.sim.release_clumps(np.asarray(ids, dtype=np.int64).reshape(-1) + self.member.clump_first)

    def _name(self, name: str) -> str:
        self.wall_index(name)
        return f"{name}@{self.k}"


def run_alone(sim, protocol: Generator):
    """Drive a protocol (a generator that yields how many steps to run next and returns its
    result) on a Simulation of its own; returns the result."""
    try:
        steps = next(protocol)
        while True:
            sim.run(steps)
            steps = protocol.send(None)
    except StopIteration as done:
        return done.value


def run_together(sim, views: Sequence[MemberView], protocols: Sequence[Generator], between=None) -> list:
    """Drive each member's protocol (as :func:`run_alone`) on one ensemble Simulation: the
    ensemble runs until the next member's request is met, so each member gets exactly the
    steps it asks for; a finished member is frozen where it is (Simulation.freeze_member).
    `between`, if given, is called after each run, once every member whose request was met
    has made its next one, with {member index: steps left of its request} of the members
    still running (a checkpoint taken there resumes each member inside its request).
    Returns the results in member order."""
    results, waiting = [None] * len(protocols), {}

    def resume(k: int, first: bool) -> None:
        try:
            waiting[k] = next(protocols[k]) if first else protocols[k].send(None)
        except StopIteration as done:
            results[k] = done.value
            waiting.pop(k, None)
            views[k].sim.freeze_member(views[k].k)

    for k in range(len(protocols)):
        resume(k, True)
    while waiting:
        steps = min(waiting.values())
        sim.run(steps)
        for k in list(waiting):
            waiting[k] -= steps
            if waiting[k] == 0:
                resume(k, False)
        if between is not None and waiting:
            between({views[k].k: left for k, left in waiting.items()})
    return results
