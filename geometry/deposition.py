"""Gravity deposition: settle a loose cloud in a box of facet walls with the tidem engine."""
from __future__ import annotations

import numpy as np

from tidem.engine import Material, SHEAR_BOX, Scene, Simulation, walls
from tidem.io.packing import Packing


def settle(cloud: Packing, lower, upper, material: Material, *, damping: float = 0.4,
           timestep_safety: float = 0.5, energy_ratio: float = 1e-6, max_steps: int = 400_000,
           chunk: int = 2000, progress=None) -> tuple[Packing, dict]:
    """Let `cloud` fall under gravity into the open-topped box [lower, upper] (m).

    Stops when the translational kinetic energy falls below energy_ratio x
    (weight x mean radius), or after max_steps. Returns the settled packing and
    a report (steps, kinetic energy ratio, solid fraction of the settled bed).
    """
    scene = Scene(gravity=(0.0, 0.0, -9.81), damping=damping, timestep_safety=timestep_safety)
    soil = scene.add_material(material)
    wall = scene.add_material(SHEAR_BOX)
    scene.add_wall(walls.box("box", lower, upper, wall))
    scene.add_spheres(cloud.centers, cloud.radii, soil)
    sim = Simulation(scene)
    weight_scale = sim.masses().sum() * 9.81 * cloud.radii.mean()
    ratio = np.inf
    while sim.step_count < max_steps:
        sim.run(chunk)
        energy = 0.5 * np.sum(sim.masses() * np.sum(sim.velocities() ** 2, axis=1))
        ratio = energy / weight_scale
        if progress:
            progress(sim.step_count, ratio)
        if ratio < energy_ratio:
            break
    x = sim.positions()
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    top = float(np.max(x[:, 2] + cloud.radii))
    solid = float(np.sum(4 / 3 * np.pi * cloud.radii ** 3))
    bed = float(np.prod(hi[:2] - lo[:2]) * (top - lo[2]))
    report = {"steps": sim.step_count, "kinetic_energy_ratio": float(ratio), "settled": bool(ratio < energy_ratio),
              "bed_height": top - lo[2], "solid_fraction": solid / bed}
    return Packing(x, cloud.radii.copy(), None), report
