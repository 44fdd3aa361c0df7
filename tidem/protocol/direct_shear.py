"""The direct shear test of one normal stress on one sample: consolidation under a servo
platen, shear to the end strain at constant speed, its log (shear.csv), snapshots and
checkpoints, and the curve's results. A case's whole run is tidem/protocol/runner.py."""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from geometry.sample import Sample
from tidem.case import Case, check_normal_stresses
from tidem.case_scene import crushing_forces, shear_scene
from tidem.engine import Simulation
from tidem.engine.ensemble import MemberView, combine, run_alone
from tidem.analysis import snapshot as snapshot_io
from tidem.engine import checkpoint as checkpoint_io
from tidem.io.atomic import atomic_write_text
from tidem.protocol.shear_box import LOWER, UPPER, ShearBox

CSV_COLUMNS = ["step", "time", "shear_disp", "shear_strain", "shear_stress", "normal_stress", "normal_disp",
               "shear_stress_lower", "inertial_number"]
CHECKPOINT_EVERY_S = 60.0  # wall seconds between checkpoints of a consolidation or a shear


class DirectShearTest:
    """One normal stress on one sample: consolidate, then shear (SI units)."""

    def __init__(self, case: Case, sample: Sample, normal_stress: float, simulate: bool = True):
        """simulate: build the test's Simulation (False: the caller attaches one, e.g. an
        ensemble's member, :meth:`ensemble`)."""
        check_normal_stresses([normal_stress / 1e3], "normal stress")
        self.case = case
        self.normal_stress = normal_stress
        box = case.box
        packing = sample.packing
        top = float(np.max(packing.centers[:, 2] + packing.radii))
        self.box = ShearBox(box.length, box.width, box.height, top=top + 2 * case.soil.radius_max,
                            overhang=0.3 * box.length + 2 * case.soil.radius_max, gap=box.gap)
        self.platen_height = top + 0.25 * case.soil.radius_min
        self.scene = shear_scene(case, packing, sample.block_volumes, self.box, self.platen_height)
        if simulate:
            self.attach(Simulation(self.scene))
        self.block_volumes = np.asarray(sample.block_volumes, dtype=float)
        self.crushing_force = crushing_forces(case, self.block_volumes)  # N per block
        self.target_force = normal_stress * self.box.area
        d_mean = packing.radii[packing.clumps < 0].mean() * 2
        # shear speed (relative, m/s) from the inertial number I = (v / H) d sqrt(rho / sigma), real rho;
        # with density scaling the test's own inertial number is I sqrt(density_scale)
        self.shear_speed = case.test.inertial_number * box.height / (d_mean * math.sqrt(case.soil.density / normal_stress))
        self.d_mean = d_mean
        self.consolidation_state = None  # the consolidation's state while it runs (consolidation)
        self.shear_state = None  # the shear's state while it runs (shearing)

    @classmethod
    def ensemble(cls, case: Case, sample: Sample, normal_stresses) -> tuple[Simulation, list[DirectShearTest]]:
        """One test per normal stress (Pa) on the same sample, all members of one ensemble
        Simulation (tidem/engine/ensemble.py); step them with :func:`run_together`."""
        tests = [cls(case, sample, sigma, simulate=False) for sigma in normal_stresses]
        sim = Simulation(combine([test.scene for test in tests]))
        for k, test in enumerate(tests):
            test.attach(MemberView(sim, k, test.scene))
        return sim, tests

    def attach(self, sim) -> None:
        """Run the test on `sim`: a Simulation of self.scene, or an ensemble's member of it."""
        self.sim = sim
        self.upper = [sim.wall_index(n) for n in UPPER]
        self.lower = [sim.wall_index(n) for n in LOWER]
        self.platen = sim.wall_index("platen")

    def whole_blocks(self) -> np.ndarray:
        """Per block: True while it is whole (a clump with members), False once crushed."""
        clump = self.sim.clump_ids()
        return np.bincount(clump[clump >= 0], minlength=len(self.block_volumes)) > 0

    def crush_blocks(self) -> int:
        """Crush (Simulation.release_clumps) the whole blocks whose largest normal contact
        force, from spheres or walls, reaches their crushing force (> 0; a crushed block has
        no members left, so no force); returns how many. Nothing without a crushing strength."""
        if not self.case.rock.crushing_strength_kpa:
            return 0
        sim = self.sim
        largest = np.zeros(sim.n)
        c, w = sim.contacts(), sim.wall_contacts_table()
        for ids, force in ((c["id1"], c["normal_force"]), (c["id2"], c["normal_force"]),
                           (w["sphere"], w["normal_force"])):
            np.maximum.at(largest, ids, force)
        clump = sim.clump_ids()
        members = clump >= 0
        on_block = np.zeros(len(self.block_volumes))
        np.maximum.at(on_block, clump[members], largest[members])
        crush = np.flatnonzero(on_block >= self.crushing_force)
        if len(crush):
            sim.release_clumps(crush)
        return len(crush)

    def measured_normal_stress(self) -> float:
        return float(self.sim.wall_forces()[self.platen, 2] / self.box.area)

    def consolidate(self, max_steps: int = 400_000, chunk: int = 1000, progress=None,
                    checkpoint: Path | None = None, checkpoint_every_s: float = CHECKPOINT_EVERY_S) -> dict:
        """Servo the platen down to the target stress until in tolerance and at rest
        (:meth:`consolidation`, run on the test's own Simulation)."""
        return run_alone(self.sim, self.consolidation(max_steps, chunk, progress, checkpoint, checkpoint_every_s))

    def consolidation(self, max_steps: int = 400_000, chunk: int = 1000, progress=None,
                      checkpoint: Path | None = None, checkpoint_every_s: float = CHECKPOINT_EVERY_S,
                      continue_from: dict | None = None):
        """:meth:`consolidate` as a protocol: a generator that yields the steps to run next
        and returns the consolidation's report (tidem.engine.ensemble.run_alone). The stress
        and the balance are checked after every `chunk` steps.

        With `checkpoint` (an .npz path), once checkpoint_every_s seconds of wall time have
        passed since the last save, the whole state is saved there at the next check that does
        not end the consolidation; if that file exists already, the consolidation continues
        from it instead, to bitwise the state of an uninterrupted one. `continue_from`
        ({"consolidation": self.consolidation_state, "remaining": steps left of the chunk it
        was inside}, as an ensemble's checkpoint keeps it, whose state the caller has loaded
        into the Simulation) continues from there in the same way. While it runs,
        self.consolidation_state is its state (JSON-able).
        """
        t = self.case.test
        sim = self.sim
        pending = None  # steps left of the chunk a continued state was saved inside
        if continue_from is not None or (checkpoint is not None and checkpoint.exists()):
            if continue_from is not None:
                source, state, pending = ("the ensemble's checkpoint", continue_from["consolidation"],
                                          continue_from["remaining"])
            else:
                source = f"checkpoint {checkpoint}"
                state = checkpoint_io.load(sim, checkpoint).get("consolidation", {})
            if state.get("normal_stress") != self.normal_stress:
                raise ValueError(f"{source} holds no consolidation of this test (normal stress "
                                 f"{self.normal_stress} Pa)")
        else:  # the servo and a prepared sample's bonds are set once, and the state keeps them
            max_speed = 0.02 * self.case.soil.radius_min / sim.dt
            sim.set_wall_servo("platen", (0, 0, 1), self.target_force, max_speed, t.servo_gain,
                               t.servo_integral_gain)
            if t.cohesion_stage == "prepared":
                sim.set_cohesion_now()
            state = {"normal_stress": self.normal_stress}
        self.consolidation_state = state
        error, ratio = math.inf, math.inf
        saved = time.perf_counter()
        while sim.step_count < max_steps:
            yield chunk if pending is None else pending
            pending = None
            self.crush_blocks()
            error = abs(self.measured_normal_stress() / self.normal_stress - 1.0)
            ratio = sim.unbalanced_force()
            if progress:
                progress(f"consolidation: stress error {error:.1e}, unbalanced force {ratio:.2e}")
            if error < t.consolidation_tolerance and ratio < t.unbalanced_force_max:
                break
            if checkpoint is not None and time.perf_counter() - saved >= checkpoint_every_s:
                checkpoint_io.save(sim, checkpoint, {"consolidation": state})
                saved = time.perf_counter()
        else:
            raise RuntimeError(f"consolidation at {self.normal_stress / 1e3:g} kPa did not converge in {max_steps} "
                               f"steps (stress error {error:.2e}, unbalanced force {ratio:.2e})")
        if t.cohesion_stage == "consolidated":
            sim.set_cohesion_now()
        self.consolidation_state = None
        return {"steps": sim.step_count, "stress_error": error, "unbalanced_force": ratio,
                "largest_overlap": sim.largest_overlap()}

    def shear(self, out_csv: Path, progress=None, checkpoint: Path | None = None,
              checkpoint_every_s: float = CHECKPOINT_EVERY_S, snapshots: Path | None = None) -> pd.DataFrame:
        """Move the boxes apart at the shear speed to the end strain, logging to out_csv
        (:meth:`shearing`, run on the test's own Simulation)."""
        return run_alone(self.sim, self.shearing(out_csv, progress, checkpoint, checkpoint_every_s, snapshots))

    def shearing(self, out_csv: Path, progress=None, checkpoint: Path | None = None,
                 checkpoint_every_s: float = CHECKPOINT_EVERY_S, snapshots: Path | None = None,
                 continue_from: dict | None = None):
        """The shear as a protocol (a generator that yields the steps to run next and returns
        the logged curve): the boxes move apart at the shear speed to the end strain, logged to out_csv.

        With `checkpoint` (an .npz path) the whole state is saved there at the first
        log row after every checkpoint_every_s seconds of wall time (0: every row; a
        short run saves none: its first save compiles the kernel that reads the state,
        4 s on the quick case's sample, tidem/engine/checkpoint.py); if that file exists
        already, the shear continues from it instead, and (the engine being deterministic) the curve is
        the same as that of an uninterrupted shear. `continue_from` ({"shear": self.shear_state,
        "remaining": steps left of the request it was inside}, as an ensemble's checkpoint keeps
        it, whose state the caller has loaded into the Simulation) continues from there in the
        same way. With `snapshots` (a folder), a snapshot (tidem/analysis/snapshot.py) is
        written at the start, every [test] snapshot_every_strain and at the end. While it runs,
        self.shear_state is its state (JSON-able: log rows, steps done).
        """
        t, sim = self.case.test, self.sim
        end_disp = t.shear_strain_end * self.box.length
        steps_total = int(math.ceil(end_disp / (self.shear_speed * sim.dt)))
        log_steps = max(1, int(round(t.log_every_strain * self.box.length / (self.shear_speed * sim.dt))))
        inertial = (self.shear_speed / self.box.height * self.d_mean
                    * math.sqrt(self.case.soil.density * self.case.test.density_scale / self.normal_stress))
        pending = None  # steps left of the request a continued state was saved inside
        if continue_from is not None or (checkpoint is not None and checkpoint.exists()):
            if continue_from is not None:
                source, state, pending = "the ensemble's checkpoint", continue_from["shear"], continue_from["remaining"]
            else:
                source, state = f"checkpoint {checkpoint}", checkpoint_io.load(sim, checkpoint)
            if state.get("normal_stress") != self.normal_stress:
                raise ValueError(f"{source} belongs to another test: normal stress "
                                 f"{state.get('normal_stress')} Pa, not {self.normal_stress} Pa")
        else:
            half = 0.5 * self.shear_speed
            for b in self.upper:
                sim.set_wall_velocity(sim.wall_names[b], (half, 0, 0))
            for b in self.lower:
                sim.set_wall_velocity(sim.wall_names[b], (-half, 0, 0))
            state = {"normal_stress": self.normal_stress, "start_disp": sim.wall_displacements().tolist(),
                     "step0": sim.step_count, "time0": sim.time, "done": 0}
            state["rows"] = [self._row(state, inertial)]
        self.shear_state = state
        rows = state["rows"]
        snapshot_rows = max(1, int(round(t.snapshot_every_strain / t.log_every_strain)))
        if snapshots is not None:
            snapshots.mkdir(exist_ok=True)
            if len(rows) == 1:
                self._snapshot(snapshots, state, 0)
        clock, done_at_start = time.perf_counter(), state["done"]
        saved = clock
        while state["done"] < steps_total:
            n = min(log_steps, steps_total - state["done"])
            yield n if pending is None else pending
            pending = None
            self.crush_blocks()
            state["done"] += n
            rows.append(self._row(state, inertial))
            k = len(rows) - 1
            if snapshots is not None and (k % snapshot_rows == 0 or state["done"] == steps_total):
                self._snapshot(snapshots, state, k * t.log_every_strain if k % snapshot_rows == 0 else rows[-1][3])
            frame = pd.DataFrame(rows, columns=CSV_COLUMNS)
            atomic_write_text(out_csv, frame.to_csv(index=False))
            if checkpoint is not None and time.perf_counter() - saved >= checkpoint_every_s:
                checkpoint_io.save(sim, checkpoint, state)
                saved = time.perf_counter()
            if progress:
                left = (time.perf_counter() - clock) / (state["done"] - done_at_start) * (steps_total - state["done"])
                progress(f"shear strain {100 * rows[-1][3]:5.1f} % of {100 * t.shear_strain_end:g} %, "
                         f"{left:5.0f} s left")
        return pd.DataFrame(rows, columns=CSV_COLUMNS)

    def box_state(self) -> dict[str, np.ndarray]:
        """The moved box now: x range of each half, width, floor, platen and shear plane heights (m)."""
        disp = self.sim.wall_displacements()
        upper, lower = disp[self.platen, 0], disp[self.sim.wall_index("floor"), 0]
        L = self.box.length
        return {"upper_x": np.array([upper, L + upper]), "lower_x": np.array([lower, L + lower]),
                "width": np.array(self.box.width), "floor_z": np.array(disp[self.sim.wall_index("floor"), 2]),
                "platen_z": np.array(self.platen_height + disp[self.platen, 2]),
                "shear_plane_z": np.array(self.box.shear_plane)}

    def _snapshot(self, folder: Path, state: dict, nominal_strain: float) -> None:
        disp = self.sim.wall_displacements() - np.asarray(state["start_disp"])
        shear_disp = disp[self.platen, 0] - disp[self.sim.wall_index("floor"), 0]
        scalars = {"step": self.sim.step_count - state["step0"], "shear_strain": shear_disp / self.box.length,
                   "shear_disp": shear_disp, "normal_stress": self.normal_stress}
        snapshot_io.write(folder / snapshot_io.name_for(nominal_strain),
                          snapshot_io.capture(self.sim, self.block_volumes, {**self.box_state(), **scalars}))

    def _row(self, state: dict, inertial: float) -> list:
        sim = self.sim
        disp = sim.wall_displacements() - np.asarray(state["start_disp"])
        forces = sim.wall_forces()
        area = self.box.area
        shear_disp = disp[self.platen, 0] - disp[self.sim.wall_index("floor"), 0]
        row = [sim.step_count - state["step0"], sim.time - state["time0"], shear_disp, shear_disp / self.box.length,
               -forces[self.upper, 0].sum() / area, forces[self.platen, 2] / area, disp[self.platen, 2],
               forces[self.lower, 0].sum() / area, inertial]
        return [float(x) for x in row]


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
