"""Compaction of a loose cloud (soil spheres and rock clumps) in a box under gravity
and a servo platen, with the preparation friction (low friction gives a dense
sample, higher friction a looser one).

The platen is servo-controlled down to the preparation stress. It stops
(is frozen where it is) when it reaches the target height, i.e. the sample
is at the target void ratio; otherwise the compaction ends when the stress is
reached and the sample is at rest, denser than that impossible: then the
sample is at the loosest state this friction and stress allow, and the report
says the target was not reached.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from tidem.engine import Material, Scene, Simulation, walls
from tidem.io.packing import Packing


@dataclass(frozen=True)
class Clump:
    """A rigid block: member sphere centres (M, 3) and radii (M,) (m), and the
    block's own volume (m3) that sets its mass."""

    centers: np.ndarray
    radii: np.ndarray
    volume: float


@dataclass
class Compacted:
    """The compacted spheres (clump ids in the packing), each clump's rigid motion
    (x_final = rotation @ x_initial + translation) and the run's report."""

    packing: Packing
    rotations: np.ndarray
    translations: np.ndarray
    platen_height: float
    report: dict


def open_box(length: float, width: float, height: float, material: int) -> list:
    rect = walls.rectangle
    return [rect("floor", (0, 0, 0), (length, 0, 0), (0, width, 0), material),
            rect("side_x0", (0, 0, 0), (0, width, 0), (0, 0, height), material),
            rect("side_x1", (length, 0, 0), (0, width, 0), (0, 0, height), material),
            rect("side_y0", (0, 0, 0), (length, 0, 0), (0, 0, height), material),
            rect("side_y1", (0, width, 0), (length, 0, 0), (0, 0, height), material)]


def add_rock_material(scene: Scene, soil_id: int, soil_material: Material, rock_material: Material,
                      interface_friction_deg: float) -> int:
    """Register the rock's material, its pair with the soil at the interface friction (deg,
    capped at the soil's) without cohesion; returns its index."""
    rock_id = scene.add_material(rock_material)
    scene.materials.set_pair(soil_id, rock_id, friction_deg=min(interface_friction_deg, soil_material.friction_deg),
                             is_cohesive=False)
    return rock_id


def clump_motion(sim: Simulation, start: dict | None, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Each of the `count` clumps' rigid motion since `start` (sim.clump_state() then):
    rotations (K, 3, 3) and translations (K, 3, m), x_now = rotation @ x_start + translation."""
    rotations, translations = np.zeros((count, 3, 3)), np.zeros((count, 3))
    if count:
        end = sim.clump_state()
        turn = Rotation.from_quat(np.roll(end["orientation"], -1, axis=1))  # (w, x, y, z) -> (x, y, z, w)
        rotations = (turn * Rotation.from_quat(np.roll(start["orientation"], -1, axis=1)).inv()).as_matrix()
        translations = end["position"] - np.einsum("kij,kj->ki", rotations, start["position"])
    return rotations, translations


def compact(soil: Packing, clumps: list[Clump], length: float, width: float, target_height: float,
            soil_material: Material, rock_material: Material, wall_material: Material, *,
            interface_friction_deg: float, stress: float, damping: float = 0.3, timestep_safety: float = 0.5,
            platen_speed: float = 0.5, unbalanced_max: float = 0.02, stress_tolerance: float = 0.02,
            max_steps: int = 2_000_000, chunk: int = 500, progress=None) -> Compacted:
    """Compact soil spheres (free) and clumps in the box [0, length] x [0, width] (m)
    whose platen starts just above the highest sphere.

    stress: preparation stress on the platen (Pa); platen_speed: its speed cap
    (m/s). Raises RuntimeError if neither end condition is met in max_steps.
    """
    if not stress > 0:
        raise ValueError(f"preparation stress must be > 0 Pa (got {stress})")
    tops = [soil.centers[:, 2] + soil.radii] + [c.centers[:, 2] + c.radii for c in clumps]
    top = float(max(np.max(t) for t in tops if len(t)))
    scene = Scene(gravity=(0.0, 0.0, -9.81), damping=damping, timestep_safety=timestep_safety)
    soil_id = scene.add_material(soil_material)
    rock_id = add_rock_material(scene, soil_id, soil_material, rock_material, interface_friction_deg)
    wall_id = scene.add_material(wall_material)
    platen_start = top + 0.01 * top
    for body in open_box(length, width, platen_start * 1.05, wall_id):
        scene.add_wall(body)
    scene.add_wall(walls.rectangle("platen", (0, 0, platen_start), (length, 0, 0), (0, width, 0), wall_id))
    if len(soil):
        scene.add_spheres(soil.centers, soil.radii, soil_id)
    for c in clumps:
        scene.add_clump(c.centers, c.radii, rock_id, volume=c.volume)
    sim = Simulation(scene)
    start = sim.clump_state() if clumps else None
    area = length * width
    sim.set_wall_servo("platen", (0, 0, 1), stress * area, platen_speed, 0.3)
    platen = sim.wall_index("platen")
    frozen, converged = False, False
    error = ratio = math.inf
    while sim.step_count < max_steps:
        sim.run(chunk)
        height = platen_start + float(sim.wall_displacements()[platen, 2])
        if not frozen and height <= target_height:
            sim.release_wall_servo("platen")
            sim.set_wall_velocity("platen", (0, 0, 0))
            frozen = True
        error = abs(float(sim.wall_forces()[platen, 2]) / (stress * area) - 1.0)
        ratio = sim.unbalanced_force()
        if progress:
            progress(sim.step_count, height, error, ratio)
        if ratio < unbalanced_max and (frozen or error < stress_tolerance):
            converged = True
            break
    if not converged:
        raise RuntimeError(f"compaction did not come to rest in {max_steps} steps (platen at {height:.4f} m, "
                           f"stress error {error:.2e}, unbalanced force {ratio:.2e})")
    rotations, translations = clump_motion(sim, start, len(clumps))
    contacts = sim.contacts()
    bodies = len(soil) + len(clumps)
    report = {"steps": sim.step_count, "dt": sim.dt, "platen_height": height, "target_height": target_height,
              "platen_at_target_height": frozen, "stress_error": error, "unbalanced_force": ratio,
              "coordination_number": 2.0 * int(np.sum(contacts["normal_force"] > 0)) / max(bodies, 1)}
    return Compacted(sim.packing(), rotations, translations, height, report)
