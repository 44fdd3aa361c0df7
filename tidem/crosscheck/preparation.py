"""`tidem sample CASE --engine yade`: a specimen that YADE prepares its own way
(tidem/crosscheck/yade_preparation.py: deposition under gravity, frictionless, then a servo
plate at the case's preparation stress), in the case's box, from the case's spheres and
seed. The packing is written in YADE's sphere format, ready to be the `[sample] file` of a
case (tidem shears it as it is), with YADE's own account: the plate's height and the void
ratio under it, the number a laboratory would state for its specimen.
"""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

from geometry.growth import SETTLE_FRICTION_DEG
from tidem.case import Case
from tidem.crosscheck.direct_shear import INSTALL_HINT
from tidem.io.atomic import atomic_write_text
from tidem.processes import die_with_parent

YADE_SCRIPT = Path(__file__).with_name("yade_preparation.py")
CLOUD_SOLID_FRACTION = 0.25   # the falling cloud's solid fraction
PLATE_SPEED = 0.5             # m/s, the plate's speed cap
MAX_STEPS = 2_000_000         # per stage: deposition, then the settling at SETTLE_FRICTION_DEG


def preparation_spec(case: Case) -> dict:
    """What YADE's preparation reads: the box, the spheres (radii uniform in the case's range,
    as many as fill the box at the case's void ratio), the materials (frictionless during
    the deposition), the case's damping, time-step safety, preparation stress and seed."""
    soil, wall, t = case.soil, case.wall, case.test
    return {"length": case.box.length, "width": case.box.width, "height": case.box.height,
            "radius_min": soil.radius_min, "radius_max": soil.radius_max, "void_ratio_guess": soil.void_ratio,
            "cloud_solid_fraction": CLOUD_SOLID_FRACTION, "seed": t.seed, "young": soil.young_mpa * 1e6,
            "poisson": soil.poisson, "density": soil.density, "wall_young": wall.young_gpa * 1e9,
            "wall_poisson": wall.poisson, "damping": t.damping, "timestep_safety": t.timestep_safety,
            "stress": soil.preparation_stress_kpa * 1e3, "plate_speed": PLATE_SPEED, "unbalanced_max": 0.02,
            "deposit_unbalanced_max": 0.05,
            "max_steps": MAX_STEPS, "settle_friction_deg": SETTLE_FRICTION_DEG}


def prepare_in_yade(case: Case, out: Path, yade: str = "yade", threads: int = 2) -> dict:
    """YADE's preparation of the case's specimen in OUT (OUT/sample.txt, OUT/preparation.json,
    OUT/spec.json); kept when OUT holds a finished one of the same spec. Returns the
    preparation's account with the sample file's path."""
    executable = shutil.which(yade)
    if executable is None:
        raise FileNotFoundError(INSTALL_HINT)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(preparation_spec(case), indent=1)
    spec_file, account = out / "spec.json", out / "preparation.json"
    if not (account.exists() and spec_file.exists() and spec_file.read_text() == text):
        account.unlink(missing_ok=True)
        atomic_write_text(spec_file, text)
        done = subprocess.run([executable, f"-j{threads}", "-n", "-x", str(YADE_SCRIPT), str(spec_file), str(out)],
                              capture_output=True, text=True, preexec_fn=die_with_parent)
        if done.returncode != 0:
            raise RuntimeError(f"YADE's preparation failed (exit {done.returncode}): {done.stderr[-2000:]}")
    return {**json.loads(account.read_text()), "file": str(out / "sample.txt")}
