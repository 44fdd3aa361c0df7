"""Sample preparation by radius growth (`[soil] preparation = "growth"`, geometry/sample.py):
the soil spheres, placed at random inside the closed box itself at a fraction of their radii,
grow to full size under gravity with the preparation friction, then settle. Rock blocks
(rigid clumps, placed in the box beforehand) keep their size: the soil grows around them and
they move with it. Nothing has to fall from a tall cloud or be pushed down by a platen, so the
step count (GROWTH_STEPS and the settling) grows little with the sample's height: 31,500 at
0.29 m, 36,000 at 0.79 m (docs/guide/samples.md).

The box is closed by a fixed lid at its height H. The radii grow linearly from `start_scale`
to 1 in GROWTH_CHUNKS equal increments, GROWTH_STEPS steps in all. If the lid's stress
passes the preparation stress while the spheres form a network (coordination number at
least JAMMED_COORDINATION: not a few top spheres the lid pushes down as they grow), the
packing has jammed: the target void ratio is denser than these spheres pack to in this box.
The lid is then let rise under the preparation stress (a servo), the growth goes on to full
size, and geometry/sample.py trims the sample at H: its void ratio is then the densest this
preparation makes, and the report says where it jammed (`jammed_at_scale`, 1 when the
sample at full size, at rest, still presses on the lid beyond the preparation stress).
After full growth, the sample settles until the unbalanced force is below `unbalanced_max`
(and a rising lid is at the preparation stress), its soil friction raised to at least
SETTLE_FRICTION_DEG: the closed box fixes the void ratio, and a frictionless packing (the
densest, `preparation_friction_deg = 0`) otherwise creeps for a million steps before it is
at rest.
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
SETTLE_FRICTION_DEG = 5.0  # the least soil friction of the settling after full growth
LID_SPEED = 0.5            # m/s: the speed cap of the lid once it may rise
LID_TOLERANCE = 0.05       # a rising lid is at rest within 5 % of the preparation stress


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
    lid's stress (Pa) that counts as jammed, and the stress a rising lid holds. Returns the
    grown packing, the clumps' rigid motions and the lid's height (m); its report gives the
    steps and the scale where the packing jammed (None: it did not). RuntimeError if the
    sample does not come to rest in max_settle_steps."""
    if not 0 < start_scale <= 1:
        raise ValueError(f"start_scale = {start_scale} must be in (0, 1]")
    if clumps and rock_material is None:
        raise ValueError("clumps need their rock_material")
    scene = Scene(gravity=(0.0, 0.0, -9.81), damping=damping, timestep_safety=timestep_safety)
    soil_id = scene.add_material(soil_material)
    wall_id = scene.add_material(wall_material)
    for body in open_box(length, width, 1.2 * height, wall_id):  # taller than H: the lid may rise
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
    area = length * width
    jam_force = stress * area
    scale, jammed_at = start_scale, None

    def set_scale(scale: float) -> None:
        sim.set_radii(np.where(grows, scale * full_radii, full_radii))

    def lid_stress() -> float:
        return abs(float(sim.wall_forces()[lid, 2])) / area

    def jammed() -> bool:
        return lid_stress() > stress and _coordination(sim) >= JAMMED_COORDINATION

    def let_lid_rise() -> None:
        sim.set_wall_servo("lid", (0, 0, 1), jam_force, LID_SPEED, 0.3)

    set_scale(scale)
    per_chunk = max(1, growth_steps // GROWTH_CHUNKS)
    for k in range(1, GROWTH_CHUNKS + 1):
        sim.run(per_chunk)
        if progress:
            progress(f"growth: radii at {scale:.3f} of full size, lid stress {lid_stress():.3g} Pa")
        if jammed_at is None and jammed():
            jammed_at = scale
            let_lid_rise()
        scale = start_scale + (1.0 - start_scale) * k / GROWTH_CHUNKS
        set_scale(scale)
    grown_steps = sim.step_count
    if soil_material.friction_deg < SETTLE_FRICTION_DEG:
        sim.set_pair_friction(soil_id, soil_id, SETTLE_FRICTION_DEG)
    ratio = _settle(sim, lid, jam_force if jammed_at is not None else None, unbalanced_max, max_settle_steps, chunk,
                    progress)
    if jammed_at is None and jammed():  # at full size, but pressed into the lid
        jammed_at = 1.0
        let_lid_rise()
        ratio = _settle(sim, lid, jam_force, unbalanced_max, max_settle_steps, chunk, progress)
    lid_height = height + float(sim.wall_displacements()[lid, 2])
    report = {"method": "growth", "steps": sim.step_count, "growth_steps": grown_steps, "dt": sim.dt,
              "start_scale": start_scale, "jammed_at_scale": jammed_at, "lid_height": lid_height,
              "unbalanced_force": ratio, "lid_stress": lid_stress(), "coordination_number": _coordination(sim)}
    return Compacted(sim.packing(), *clump_motion(sim, start, len(clumps)), lid_height, report)


def _settle(sim: Simulation, lid: int, lid_force: float | None, unbalanced_max: float, max_steps: int, chunk: int,
            progress) -> float:
    """Run until the unbalanced force is below unbalanced_max and, with a servo lid (its target
    force lid_force, N), the lid's force within LID_TOLERANCE of it; returns the unbalanced
    force. RuntimeError after max_steps."""
    ratio, error, stop = math.inf, 0.0, sim.step_count + max_steps
    while sim.step_count < stop:
        sim.run(chunk)
        ratio = sim.unbalanced_force()
        error = 0.0 if lid_force is None else abs(abs(float(sim.wall_forces()[lid, 2])) / lid_force - 1.0)
        if progress:
            progress(f"growth: settling, unbalanced force {ratio:.2e}"
                     + ("" if lid_force is None else f", lid stress error {error:.2e}"))
        if ratio < unbalanced_max and error < LID_TOLERANCE:
            return ratio
    raise RuntimeError(f"the grown sample did not come to rest in {max_steps} steps (unbalanced force "
                       f"{ratio:.2e}, lid stress error {error:.2e})")
