"""Sample preparation by radius growth (`[soil] preparation = "growth"`, geometry/sample.py):
the soil spheres, placed at random inside the closed box itself at a fraction of their radii,
grow to full size under gravity with the preparation friction, then settle. Rock blocks
(rigid clumps, placed in the box beforehand) keep their size: the soil grows around them and
they move with it. Nothing has to fall from a tall cloud or be pushed down by a platen, so the
step count (GROWTH_STEPS and the settling) grows little with the sample's height: 31,500 at
0.29 m, 36,000 at 0.79 m (docs/guide/samples.md).

The box is closed by a fixed lid at its height H. The radii grow linearly from `start_scale`
to 1 in GROWTH_CHUNKS equal increments, GROWTH_STEPS steps in all. If the lid's stress
passes the preparation stress before the spheres reach full size while they form a network
(coordination number at least JAMMED_COORDINATION: not a few top spheres the lid pushes
down as they grow), the packing has jammed:
the target void ratio is denser than this friction allows, growth stops and the report gives
the scale reached (geometry/sample.py then builds again with fewer spheres). After full
growth, the sample settles until the unbalanced force is below `unbalanced_max`.
"""
from __future__ import annotations

import math

import numpy as np

from geometry.compaction import Clump, Compacted, add_rock_material, clump_motion, open_box
from tidem.engine import Material, Scene, Simulation, walls
from tidem.io.packing import Packing

GROWTH_STEPS = 20_000
GROWTH_CHUNKS = 40
JAMMED_COORDINATION = 4.0  # a lid stress counts as a jam only in a connected network, not from a sphere pushed by it


def _coordination(sim: Simulation) -> float:
    """Contacts carrying a force per body (a free sphere or a clump), x 2."""
    bodies = int(np.sum(sim.clump_ids() < 0)) + sim.n_clumps
    return 2.0 * int(np.sum(sim.contacts()["normal_force"] > 0)) / max(bodies, 1)


def grow(soil: Packing, length: float, width: float, height: float, soil_material: Material,
         wall_material: Material, *, start_scale: float, stress: float, clumps: list[Clump] = (),
         rock_material: Material | None = None, interface_friction_deg: float = 0.0, damping: float = 0.3,
         timestep_safety: float = 0.5, growth_steps: int = GROWTH_STEPS, unbalanced_max: float = 0.02,
         max_settle_steps: int = 1_000_000, chunk: int = 500, progress=None) -> Compacted:
    """Grow the soil spheres `soil` (centres in the box, radii at full size, m) from
    `start_scale` of their radii (module docstring), around the rigid `clumps` (full size,
    of `rock_material`, their pair with the soil at interface_friction_deg). stress: the
    lid's stress (Pa) that counts as jammed. Returns the grown packing and the clumps'
    rigid motions; its report gives the steps, whether the spheres reached full size and
    the scale they reached. RuntimeError if the sample does not come to rest in
    max_settle_steps."""
    if not 0 < start_scale <= 1:
        raise ValueError(f"start_scale = {start_scale} must be in (0, 1]")
    if clumps and rock_material is None:
        raise ValueError("clumps need their rock_material")
    scene = Scene(gravity=(0.0, 0.0, -9.81), damping=damping, timestep_safety=timestep_safety)
    soil_id = scene.add_material(soil_material)
    wall_id = scene.add_material(wall_material)
    for body in open_box(length, width, height, wall_id):
        scene.add_wall(body)
    scene.add_wall(walls.rectangle("lid", (0, 0, height), (length, 0, 0), (0, width, 0), wall_id))
    scene.add_spheres(soil.centers, soil.radii, soil_id)  # the time step of the full-size spheres
    if clumps:
        rock_id = add_rock_material(scene, soil_id, soil_material, rock_material, interface_friction_deg)
        for c in clumps:
            scene.add_clump(c.centers, c.radii, rock_id, volume=c.volume)
    sim = Simulation(scene)
    start = sim.clump_state() if clumps else None
    full_radii = sim.radii()
    grows = sim.clump_ids() < 0
    lid = sim.wall_index("lid")
    jam_force = stress * length * width
    scale, jammed = start_scale, False

    def set_scale(scale: float) -> None:
        sim.set_radii(np.where(grows, scale * full_radii, full_radii))

    set_scale(scale)
    per_chunk = max(1, growth_steps // GROWTH_CHUNKS)
    for k in range(1, GROWTH_CHUNKS + 1):
        sim.run(per_chunk)
        lid_force = abs(float(sim.wall_forces()[lid, 2]))
        if progress:
            progress(f"growth: radii at {scale:.3f} of full size, lid stress {lid_force / (length * width):.3g} Pa")
        if lid_force > jam_force and _coordination(sim) >= JAMMED_COORDINATION:
            jammed = True
            break
        scale = start_scale + (1.0 - start_scale) * k / GROWTH_CHUNKS
        set_scale(scale)
    grown_steps = sim.step_count
    ratio = math.inf
    while not jammed and sim.step_count < grown_steps + max_settle_steps:
        sim.run(chunk)
        ratio = sim.unbalanced_force()
        if progress:
            progress(f"growth: settling, unbalanced force {ratio:.2e}")
        if ratio < unbalanced_max:
            break
    else:
        if not jammed:
            raise RuntimeError(f"the grown sample did not come to rest in {max_settle_steps} steps "
                               f"(unbalanced force {ratio:.2e})")
    report = {"method": "growth", "steps": sim.step_count, "growth_steps": grown_steps, "dt": sim.dt,
              "start_scale": start_scale, "scale_reached": scale, "full_size": not jammed,
              "unbalanced_force": ratio,
              "lid_stress": abs(float(sim.wall_forces()[lid, 2])) / (length * width),
              "coordination_number": _coordination(sim)}
    return Compacted(sim.packing(), *clump_motion(sim, start, len(clumps)), height, report)
