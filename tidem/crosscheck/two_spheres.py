"""Elementary cross-checks: the same kinematic scene in tidem and in YADE.

Body 0 is a sphere fixed at the origin (or, with a "facet" entry, a fixed
triangle facet), sphere 1 moves with a prescribed velocity and angular
velocity, so the contact sees normal, tangential, rolling and twisting motion
at once. Both engines report the contact per step; :func:`compare` gives the
largest difference relative to the largest value of each quantity. Facet scenes
use YADE 2023's facet stiffness (facet_radius_factor 2).
"""
from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from tidem.engine import Material, Scene, Simulation, walls
from tidem.processes import die_with_parent

YADE_SCRIPT = Path(__file__).with_name("yade_two_spheres.py")
QUANTITIES = ("normal_force", "shear_force", "bending_moment", "twisting_moment")


def default_scene(**overrides) -> dict:
    """A shearing, rolling, twisting, slowly approaching pair of soil spheres (Table 1 soil)."""
    scene = {
        "material": {"young": 40e6, "poisson": 0.05, "friction_deg": 18.0, "density": 2350.0,
                     "is_cohesive": False, "normal_cohesion": 0.0, "shear_cohesion": 0.0, "fragile": True,
                     "moment_law": True, "alpha_kr": 2.0, "alpha_ktw": 2.0, "eta_roll": 0.1, "eta_twist": 0.1},
        "radius": 0.01, "position": [0.02 - 1e-5, 0.0, 0.0], "velocity": [-2e-3, 5e-3, 2e-3],
        "angular_velocity": [3.0, -2.0, 1.0], "dt": 2e-6, "steps": 400, "bond_now": False,
    }
    for key, value in overrides.items():
        if key == "material":
            scene["material"] = {**scene["material"], **value}
        else:
            scene[key] = value
    return scene


def facet_scene(**overrides) -> dict:
    """A sphere pressed on a triangle facet, sliding, rolling and twisting on it."""
    base = {"facet": [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.0, 0.1, 0.0]], "position": [0.0, 0.0, 0.01 - 1e-5],
            "velocity": [3e-3, 2e-3, -2e-3], "angular_velocity": [1.0, -2.0, 3.0]}
    return default_scene(**{**base, **overrides})


def run_tidem(scene: dict) -> list[dict]:
    m = scene["material"]
    mat = Material(young=m["young"], poisson=m["poisson"], friction_deg=m["friction_deg"], density=m["density"],
                   is_cohesive=m["is_cohesive"], normal_cohesion=m["normal_cohesion"],
                   shear_cohesion=m["shear_cohesion"], fragile=m["fragile"], moment_law=m["moment_law"],
                   alpha_kr=m["alpha_kr"], alpha_ktw=m["alpha_ktw"], eta_roll=m["eta_roll"], eta_twist=m["eta_twist"])
    facet = scene.get("facet")
    s = Scene(gravity=(0, 0, 0), damping=0.0, timestep=scene["dt"], cohesion_on_new_contacts=scene["bond_now"],
              facet_radius_factor=2.0)
    k = s.add_material(mat)
    if facet:
        s.add_wall(walls.WallBody("facet", np.array(facet, float), np.array([[0, 1, 2]]), k))
    else:
        s.add_sphere((0, 0, 0), scene["radius"], k, blocked="xyzXYZ")
    s.add_sphere(scene["position"], scene["radius"], k, velocity=scene["velocity"],
                 angular_velocity=scene["angular_velocity"], blocked="xyzXYZ")
    sim = Simulation(s)
    rows = []
    for step in range(scene["steps"]):
        sim.step()
        c = sim.wall_contacts_table() if facet else sim.contacts()
        if not len(c["bonded"]):
            rows.append({"step": step, "contact": False})
            continue
        rows.append({"step": step, "contact": True, **{q: np.asarray(c[q][0]).tolist() for q in QUANTITIES},
                     "bonded": bool(c["bonded"][0])})
    return rows


def run_yade(scene: dict, yade: str = "yade") -> list[dict]:
    """Run the scene in YADE; raises FileNotFoundError when YADE is not installed."""
    if shutil.which(yade) is None:
        raise FileNotFoundError(f"'{yade}' is not on PATH: install YADE with `apt-get install yade`")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.json"
        path.write_text(json.dumps(scene))
        out = subprocess.run([yade, "-n", "-x", str(YADE_SCRIPT), str(path)], capture_output=True, text=True,
                             timeout=600, preexec_fn=die_with_parent)
    rows = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    if out.returncode != 0 or not rows:
        raise RuntimeError(f"YADE failed ({out.returncode}): {out.stderr[-2000:]}")
    return rows


def compare(tidem_rows: list[dict], yade_rows: list[dict]) -> dict:
    """Per quantity: max |tidem - yade| over the steps / max |yade|; and the contact-state agreement."""
    both = [(a, b) for a, b in zip(tidem_rows, yade_rows) if a["contact"] and b["contact"]]
    out = {"steps": len(yade_rows), "steps_both_in_contact": len(both),
           "contact_state_agrees": all(a["contact"] == b["contact"] for a, b in zip(tidem_rows, yade_rows))}
    for q in QUANTITIES:
        t = np.array([a[q] for a, _ in both], float)
        y = np.array([b[q] for _, b in both], float)
        scale = np.max(np.abs(y)) if len(y) else 0.0
        out[q] = float(np.max(np.abs(t - y)) / scale) if scale > 0 else 0.0
    return out
