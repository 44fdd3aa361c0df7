"""The direct shear test: sample preparation, consolidation under a servo platen, shear to
the end strain at constant speed, logs and the Mohr-Coulomb envelope.

Outputs (shared/spec/interfaces.md): ``OUT/sigma_<kPa>/shear.csv`` per normal stress
and ``OUT/summary.json``; the sample as ``OUT/sample.txt``.
"""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

from geometry.cloud import random_cloud
from geometry.deposition import settle
from tidem.case import Case
from tidem.engine import Material, Scene, Simulation
from tidem.packing import Packing, read_packing, write_packing
from tidem.protocol.shear_box import LOWER, UPPER, ShearBox

CSV_COLUMNS = ["step", "time", "shear_disp", "shear_strain", "shear_stress", "normal_stress", "normal_disp",
               "shear_stress_lower", "inertial_number"]


def atomic_write_text(path: Path, text: str) -> None:
    """Write text to path through a temporary file and a rename."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def soil_material(case: Case, friction_deg: float | None = None) -> Material:
    s = case.soil
    cohesion = s.cohesion_kpa * 1e3
    return Material(name="soil", young=s.young_mpa * 1e6, poisson=s.poisson,
                    friction_deg=s.friction_deg if friction_deg is None else friction_deg, density=s.density,
                    normal_cohesion=cohesion, shear_cohesion=cohesion, is_cohesive=cohesion > 0,
                    moment_law=s.rolling, alpha_kr=s.alpha_kr, eta_roll=s.eta_roll)


def wall_material(case: Case) -> Material:
    w = case.wall
    return Material(name="shear_box", young=w.young_gpa * 1e9, poisson=w.poisson, friction_deg=w.friction_deg,
                    density=7800.0)


def mean_sphere_volume(r_min: float, r_max: float) -> float:
    """Mean of 4/3 pi r^3 for r uniform in [r_min, r_max] (m3)."""
    if r_max == r_min:
        return 4 / 3 * math.pi * r_min ** 3
    return 4 / 3 * math.pi * (r_max ** 4 - r_min ** 4) / (4 * (r_max - r_min))


def void_ratio_below(packing: Packing, area: float, height: float) -> float:
    """Void ratio of the layer [0, height] (m), counting spheres by their centres."""
    inside = packing.centers[:, 2] < height
    solid = np.sum(4 / 3 * np.pi * packing.radii[inside] ** 3)
    return float(area * height / solid - 1.0)


def prepare_sample(case: Case, progress=None) -> tuple[Packing, dict]:
    """Deposit soil spheres in the box under gravity with the preparation friction.

    The number of spheres is the one that fills L x W x H at the target void ratio.
    """
    box, soil = case.box, case.soil
    solid_fraction = 1.0 / (1.0 + soil.void_ratio)
    count = int(round(solid_fraction * box.length * box.width * box.height
                      / mean_sphere_volume(soil.radius_min, soil.radius_max)))
    cloud_height = box.height * solid_fraction / 0.22
    cloud = random_cloud((0, 0, 0), (box.length, box.width, cloud_height), (soil.radius_min, soil.radius_max),
                         count, seed=case.test.seed)
    if len(cloud) < count:
        raise RuntimeError(f"only {len(cloud)} of {count} spheres fit in the deposition cloud")
    packing, report = settle(cloud, (0, 0, 0), (box.length, box.width, cloud_height),
                             soil_material(case, soil.preparation_friction_deg), energy_ratio=1e-4,
                             progress=progress)
    report["count"] = len(packing)
    report["void_ratio"] = void_ratio_below(packing, box.length * box.width, 0.75 * report["bed_height"])
    report["void_ratio_target"] = soil.void_ratio
    return packing, report


class DirectShearTest:
    """One normal stress on one sample: consolidate, then shear (SI units)."""

    def __init__(self, case: Case, packing: Packing, normal_stress: float):
        self.case = case
        self.normal_stress = normal_stress
        box = case.box
        top = float(np.max(packing.centers[:, 2] + packing.radii))
        self.box = ShearBox(box.length, box.width, box.height, top=top + 2 * case.soil.radius_max,
                            overhang=0.3 * box.length + 2 * case.soil.radius_max)
        scene = Scene(gravity=(0, 0, -9.81), damping=case.test.damping, timestep_safety=case.test.timestep_safety)
        soil = scene.add_material(soil_material(case))
        wall = scene.add_material(wall_material(case))
        for body in self.box.wall_bodies(wall, platen_height=top + 0.25 * case.soil.radius_min):
            scene.add_wall(body)
        scene.add_spheres(packing.centers, packing.radii, soil)
        self.sim = Simulation(scene)
        self.upper = [self.sim.wall_index(n) for n in UPPER]
        self.lower = [self.sim.wall_index(n) for n in LOWER]
        self.platen = self.sim.wall_index("platen")
        self.target_force = normal_stress * self.box.area
        d_mean = packing.radii.mean() * 2
        # shear speed (relative, m/s) from the inertial number I = (v / H) d sqrt(rho / sigma)
        self.shear_speed = case.test.inertial_number * box.height / (d_mean * math.sqrt(case.soil.density / normal_stress))
        self.d_mean = d_mean

    def measured_normal_stress(self) -> float:
        return float(self.sim.wall_forces()[self.platen, 2] / self.box.area)

    def unbalanced_force_ratio(self) -> float:
        """Mean |net force| on the spheres / mean |contact force| (YADE's unbalancedForce)."""
        sim = self.sim
        net = sim.forces() + sim.masses()[:, None] * np.array(sim.scene.gravity)
        c = sim.contacts()
        fc = np.linalg.norm(c["normal_force"][:, None] * c["normal"] + c["shear_force"], axis=1)
        return float(np.mean(np.linalg.norm(net, axis=1)) / max(np.mean(fc), 1e-300)) if len(fc) else math.inf

    def consolidate(self, max_steps: int = 400_000, chunk: int = 1000, progress=None) -> dict:
        """Servo the platen down to the target stress until in tolerance and at rest."""
        t = self.case.test
        sim = self.sim
        max_speed = 0.02 * self.case.soil.radius_min / sim.dt
        sim.set_wall_servo("platen", (0, 0, 1), self.target_force, max_speed, t.servo_gain)
        if t.cohesion_stage == "prepared":
            sim.set_cohesion_now()
        error, ratio = math.inf, math.inf
        while sim.step_count < max_steps:
            sim.run(chunk)
            error = abs(self.measured_normal_stress() / self.normal_stress - 1.0)
            ratio = self.unbalanced_force_ratio()
            if progress:
                progress(f"consolidation: stress error {error:.1e}, unbalanced force {ratio:.2e}")
            if error < t.consolidation_tolerance and ratio < t.unbalanced_force_max:
                break
        else:
            raise RuntimeError(f"consolidation at {self.normal_stress / 1e3:g} kPa did not converge in {max_steps} "
                               f"steps (stress error {error:.2e}, unbalanced force {ratio:.2e})")
        if t.cohesion_stage == "consolidated":
            sim.set_cohesion_now()
        return {"steps": sim.step_count, "stress_error": error, "unbalanced_force": ratio}

    def shear(self, out_csv: Path, progress=None) -> pd.DataFrame:
        """Move the boxes apart at the shear speed to the end strain, logging to out_csv."""
        t, sim = self.case.test, self.sim
        half = 0.5 * self.shear_speed
        for b in self.upper:
            sim.set_wall_velocity(sim.wall_names[b], (half, 0, 0))
        for b in self.lower:
            sim.set_wall_velocity(sim.wall_names[b], (-half, 0, 0))
        end_disp = t.shear_strain_end * self.box.length
        steps_total = int(math.ceil(end_disp / (self.shear_speed * sim.dt)))
        log_steps = max(1, int(round(t.log_every_strain * self.box.length / (self.shear_speed * sim.dt))))
        start_disp = sim.wall_displacements().copy()
        step0, time0 = sim.step_count, sim.time
        inertial = self.shear_speed / self.box.height * self.d_mean * math.sqrt(self.case.soil.density / self.normal_stress)
        rows = [self._row(start_disp, step0, time0, inertial)]
        clock = time.perf_counter()
        done = 0
        while done < steps_total:
            n = min(log_steps, steps_total - done)
            sim.run(n)
            done += n
            rows.append(self._row(start_disp, step0, time0, inertial))
            frame = pd.DataFrame(rows, columns=CSV_COLUMNS)
            atomic_write_text(out_csv, frame.to_csv(index=False))
            if progress:
                left = (time.perf_counter() - clock) / done * (steps_total - done)
                progress(f"shear strain {100 * rows[-1][3]:5.1f} % of {100 * t.shear_strain_end:g} %, "
                         f"{left:5.0f} s left")
        return frame

    def _row(self, start_disp, step0, time0, inertial) -> list:
        sim = self.sim
        disp = sim.wall_displacements() - start_disp
        forces = sim.wall_forces()
        area = self.box.area
        shear_disp = disp[self.platen, 0] - disp[self.sim.wall_index("floor"), 0]
        return [sim.step_count - step0, sim.time - time0, shear_disp, shear_disp / self.box.length,
                -forces[self.upper, 0].sum() / area, forces[self.platen, 2] / area, disp[self.platen, 2],
                forces[self.lower, 0].sum() / area, inertial]


def curve_summary(frame: pd.DataFrame, normal_stress: float) -> dict:
    """Peak, strain at peak, residual (mean over the last 10 % of strain), dilation, servo error."""
    strain = frame["shear_strain"].to_numpy()
    tau = frame["shear_stress"].to_numpy()
    k = int(np.argmax(tau))
    tail = strain >= strain[-1] - 0.1 * strain[-1]
    servo = np.abs(frame["normal_stress"].to_numpy()[1:] / normal_stress - 1.0)
    agreement = np.abs(tau - frame["shear_stress_lower"].to_numpy())[1:]
    return {
        "sigma_n": normal_stress,
        "peak_shear_stress": float(tau[k]),
        "strain_at_peak": float(strain[k]),
        "residual_shear_stress": float(tau[tail].mean()),
        "max_dilation": float(frame["normal_disp"].max()),
        "final_shear_strain": float(strain[-1]),
        "servo_error_max": float(servo.max()) if len(servo) else None,
        "servo_error_mean": float(servo.mean()) if len(servo) else None,
        "box_force_disagreement_mean": float(agreement.mean() / max(tau[k], 1e-300)) if len(agreement) else None,
        "inertial_number": float(frame["inertial_number"].iloc[0]),
    }


def mohr_coulomb(sigma: np.ndarray, tau: np.ndarray) -> dict:
    """Least-squares tau = c + sigma tan(phi): cohesion (Pa), friction_deg, r2, rms residual (Pa)."""
    slope, intercept = np.polyfit(sigma, tau, 1)
    fit = intercept + slope * sigma
    ss_res = float(np.sum((tau - fit) ** 2))
    ss_tot = float(np.sum((tau - tau.mean()) ** 2))
    return {"cohesion": float(intercept), "friction_deg": float(math.degrees(math.atan(slope))),
            "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0, "rms_residual": math.sqrt(ss_res / len(tau)),
            "points": len(tau)}


def run_case(case: Case, out: Path, normal_stresses_kpa=None, quiet: bool = False) -> dict:
    """The whole test: sample, then each normal stress; returns and writes summary.json."""
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda msg: None) if quiet else _progress_printer()
    sample_file = out / "sample.txt"
    sample_report_file = out / "sample.json"
    if sample_file.exists() and sample_report_file.exists():
        packing, sample_report = read_packing(sample_file), json.loads(sample_report_file.read_text())
    else:
        packing, sample_report = prepare_sample(case, progress=lambda s, r: say(f"sample: step {s}, kinetic/weight {r:.1e}"))
        write_packing(sample_file, packing)
        atomic_write_text(sample_report_file, json.dumps(sample_report, indent=2))
    sigmas = list(normal_stresses_kpa or case.test.normal_stresses_kpa)
    results = []
    for sigma_kpa in sigmas:
        run_dir = out / f"sigma_{sigma_kpa:g}"
        run_dir.mkdir(exist_ok=True)
        test = DirectShearTest(case, packing, sigma_kpa * 1e3)
        prefix = f"sigma {sigma_kpa:g} kPa: "
        started = time.perf_counter()
        consolidation = test.consolidate(progress=lambda m: say(prefix + m))
        frame = test.shear(run_dir / "shear.csv", progress=lambda m: say(prefix + m))
        result = curve_summary(frame, sigma_kpa * 1e3)
        result.update({"consolidation": consolidation, "shear_speed": test.shear_speed, "dt": test.sim.dt,
                       "steps": test.sim.step_count, "wall_seconds": time.perf_counter() - started,
                       "spheres": test.sim.n})
        results.append(result)
        say(prefix + f"peak {result['peak_shear_stress'] / 1e3:.2f} kPa at strain {result['strain_at_peak']:.3f}\n")
    summary = {"case": case.name, "settings": asdict(case), "sample": sample_report, "tests": results}
    if len(results) >= 2:
        summary["envelope"] = mohr_coulomb(np.array([r["sigma_n"] for r in results]),
                                           np.array([r["peak_shear_stress"] for r in results]))
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2, default=float))
    return summary


def _progress_printer(every: float = 10.0):
    """Progress on stderr: one updating line on a terminal, else a line every `every` s."""
    tty = sys.stderr.isatty()
    last = [0.0]

    def say(message: str) -> None:
        final = message.endswith("\n")
        now = time.perf_counter()
        if not final and now - last[0] < (0.2 if tty else every):
            return
        last[0] = now
        if tty:
            sys.stderr.write("\r\033[K" + message.rstrip("\n") + ("\n" if message.endswith("\n") else ""))
        else:
            sys.stderr.write(message.rstrip("\n") + "\n")
        sys.stderr.flush()
    return say
