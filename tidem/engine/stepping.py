"""How steps are launched: the step's phases, written once, and the launches that run them.

A step is the sequence of :class:`Phase` in ``Simulation.step_phases`` (YADE's engine
order): each sphere's contact rows (the contact law, :mod:`tidem.engine.forces`); the wall
sums per chunk of spheres; each sphere gathers its partners' and walls' shares and moves
(:mod:`tidem.engine.motion`); clumps move and place their members; the walls take their
sums, servo and move, and say whether the next step must rebuild the rows
(:mod:`tidem.engine.neighbors`). Each phase is one loop over its items; every launch below
and the phase timer (:mod:`tidem.engine.phases`) run that one list, so they do the same
arithmetic in the same order and give bitwise the same state (tested).

* ``"lanes"`` (``_advance_in_lanes``), the CPU with two or more threads: one launch for many
  steps, one lane per thread, each lane a fixed contiguous share of every phase's items
  (an even share of the spheres), the lanes meeting at spinning barriers before a
  phase that reads what other lanes wrote; lane 0 runs the walls. On the 2-core test VM a
  Taichi parallel loop costs 90-180 us to start (an idle virtual CPU halts and must be
  woken), more than a small step's work; spinning lanes pay it once per launch. Inside a
  lane a field that one item owns is updated as ``x[i] = x[i] + v``: Taichi keeps ``+=`` on
  a field atomic in a nested loop.
* ``"serial"`` (``_advance_serially``): many steps in one launch on one thread.
* ``"parallel"`` (``_advance``): a parallel launch per step (the GPU).

With ``stepping=None`` the choice is made at every rebuild (``_choose_launch``): one thread
or a small sample steps serially; above SERIAL_MAX_SPHERES lanes; in between lanes only where
the sphere order keeps contacts within a lane (a lane reading spheres that another lane has
just moved waits for their cache lines). Measured with 2 threads: the 10,000-sphere bed in
cell order 1.5-1.6x faster in lanes than serially, the same bed shuffled 0.95x, the
100,000 bed 1.3x the parallel launches, the quick shear samples in the order they were built
0.45-0.75x (serially, then), and in the engine's cell order, with even shares, 1.3-1.4x.
"""
from typing import Callable, NamedTuple

import numpy as np
import taichi as ti

from tidem.engine import backend
from tidem.engine.types import real

STEPPINGS = ("serial", "lanes", "parallel")
SERIAL_MAX_SPHERES = 20000  # up to this size the rebuild runs on one thread and lanes must pay (_choose_launch)
LANE_STRIDE = 512  # Taichi's CPU range-for gives a thread at least 512 iterations: one lane each
LANE_SPIN_LIMIT = 10 ** 9  # spins of a lane at a barrier before the launch counts as stalled
# spheres per lane, at least, for lanes to pay for their barriers below SERIAL_MAX_SPHERES
# (soil-quick's 586 spheres in the engine's cell order: 1.4x faster in two lanes than serially)
LANES_MIN_SPHERES = 256
# most sphere-table entries whose two spheres lie in different lanes' shares for lanes to
# pay below SERIAL_MAX_SPHERES (10,000-sphere bed in cell order: 0.017, lanes 1.5x faster
# than serial; the same bed shuffled: 0.50, lanes 0.95x)
LANES_MAX_CROSSING = 0.1


class Phase(NamedTuple):
    """One loop of the step: ``item(k)`` for every k of `over` ("spheres", "wall_chunks",
    "clumps"; "once": ``item()`` returns 1 when the next step must rebuild). `moves`: item
    returns a squared displacement since the rebuild (m^2), whose maximum the rebuild test
    reads. In lanes a barrier comes before every phase but the first: each reads what other
    lanes' items of the earlier phases wrote."""

    name: str
    item: Callable
    over: str
    moves: bool = False


class Stepping:
    """The step and its launches (a part of :class:`tidem.engine.simulation.Simulation`)."""

    def _configure_launch(self, stepping: str | None) -> None:
        """How steps are launched (the module docstring): fixed, or chosen at each rebuild
        ("auto"); declares the lanes' fields and the step's phases."""
        if stepping not in (None,) + STEPPINGS:
            raise ValueError(f"stepping '{stepping}' must be one of {STEPPINGS} or None (chosen by the sample)")
        cpu = backend.current() == "cpu"
        self.stepping = stepping or "auto"
        self.serial = self.stepping == "serial"  # compile-time: every loop of the step on one thread
        lanes_possible = cpu and backend.cpu_threads() > 1 and self.stepping in ("auto", "lanes")
        if stepping == "lanes" and not lanes_possible:
            raise ValueError(f"stepping 'lanes' runs one lane per CPU thread and needs the CPU backend with two or "
                             f"more threads (here: {backend.current()}, {backend.cpu_threads()} thread(s))")
        self.lanes = backend.cpu_threads() if lanes_possible else 0
        self.launch = stepping or ("parallel" if not cpu else "lanes" if self.lanes else "serial")
        # the neighbour rebuild, the checks and the benchmark phases: one thread for a small
        # CPU sample (a parallel loop would cost more to start than its work)
        self.serial_loops = self.serial or (cpu and self.n <= SERIAL_MAX_SPHERES)
        self.lane_crossing = 0.0  # see _choose_launch
        self.lane_arrivals = ti.field(ti.i32, shape=())
        self.lane_steps = ti.field(ti.i32, shape=())
        self.lane_rebuild = ti.field(ti.i32, shape=())
        self.lane_stalled = ti.field(ti.i32, shape=())
        # each lane's largest squared displacement since the rebuild, per member
        self.lane_moved = ti.field(real, shape=(max(self.lanes, 1), self.n_members))
        self.step_phases = self._phases()

    def _phases(self) -> tuple:
        """The step's phases for this scene (no wall sums without walls, no clump phases
        without clumps)."""
        phases = [Phase("contacts", self._contact_rows, "spheres")]
        if self.n_faces:
            phases.append(Phase("wall_sums", self._sum_wall_chunk, "wall_chunks"))
        phases.append(Phase("motion", self._move_sphere, "spheres", moves=True))
        if self.n_clumps:
            phases += [Phase("clumps", self._move_clump, "clumps"),
                       Phase("members", self._place_member, "spheres", moves=True)]
        phases.append(Phase("walls", self._update_walls, "once"))
        return tuple(phases)

    def _items(self, over: str) -> int:
        return {"spheres": self.n, "wall_chunks": self.n_chunks, "clumps": self.n_clumps}[over]

    @ti.func
    def _run_phase(self, p: ti.template(), serialize: ti.template()) -> ti.i32:
        """Phase p of the step as one loop (parallel unless serialize); returns 1 when it is
        the walls' phase and the next step must rebuild."""
        phase = ti.static(self.step_phases[p])
        rebuild = 0
        if ti.static(phase.over == "once"):
            rebuild = phase.item()
        else:
            ti.loop_config(serialize=serialize)
            for k in range(ti.static(self._items(phase.over))):
                if ti.static(phase.moves):
                    ti.atomic_max(self.max_displacement_sq[self._member_of(k)], phase.item(k))
                else:
                    phase.item(k)
        return rebuild

    @ti.func
    def _member_of(self, i):
        """Sphere i's member (0 in a plain scene, without reading the field)."""
        m = 0
        if ti.static(self.n_members > 1):
            m = self.member[i]
        return m

    @ti.func
    def _step(self) -> ti.i32:
        """One step: its phases in order, each a loop. Returns 1 when the next step must rebuild."""
        rebuild = 0
        for p in ti.static(range(len(self.step_phases))):
            rebuild = ti.max(rebuild, self._run_phase(p, self.serial))
        return rebuild

    @ti.kernel
    def _advance(self) -> ti.i32:
        """One step, its loops parallel. Returns 1 when the next step must rebuild."""
        return self._step()

    @ti.kernel
    def _advance_serially(self, steps: ti.i32) -> ti.types.vector(2, ti.i32):
        """Up to `steps` steps in one launch on one thread, for samples so small that starting
        a parallel loop costs more than its work; stops after a step that asks for a rebuild.
        Returns (steps done, 1 when the next step must rebuild)."""
        done, rebuild = 0, 0
        ti.loop_config(serialize=True)
        for _ in range(steps):
            if rebuild == 0:
                rebuild = self._step()
                done += 1
        return ti.Vector([done, rebuild])

    @ti.func
    def _lane_share(self, lane, over: ti.template()):
        """The items [first, end) of `over` that lane owns: an even share of the spheres, of the
        SUM_CHUNK chunks of spheres (whose wall sums, read after a barrier, may hold other
        lanes' spheres) or of the clumps."""
        count = ti.static(self._items(over))
        per = (count + self.lanes - 1) // self.lanes
        return ti.Vector([ti.min(lane * per, count), ti.min((lane + 1) * per, count)])

    @ti.func
    def _lane_barrier(self, passed):
        """Wait, spinning (so the thread stays awake), until every lane has reached barrier
        number passed + 1 of this launch; returns passed + 1. A lane that spins more than
        LANE_SPIN_LIMIT times marks the launch stalled rather than hang."""
        ti.atomic_add(self.lane_arrivals[None], 1)
        target = (passed + 1) * self.lanes
        spins = 0
        while spins < LANE_SPIN_LIMIT:
            # an atomic that changes nothing reads the count afresh (a plain load would be
            # hoisted out of the loop, and an atomic add of 0 simplified into one)
            if ti.atomic_max(self.lane_arrivals[None], -1) >= target:
                break
            spins += 1
        if spins >= LANE_SPIN_LIMIT:
            self.lane_stalled[None] = 1
        return passed + 1

    @ti.kernel
    def _advance_in_lanes(self, steps: ti.i32) -> ti.types.vector(2, ti.i32):
        """Up to `steps` steps in one launch on `lanes` threads: each lane runs every phase
        on its own share of the items (``_lane_share``), with a barrier before a phase that
        reads what other lanes wrote and at the end of each step; lane 0 runs the walls'
        phase. The arithmetic of ``_step`` in the same order, so the state is bitwise the
        one of the serial launch. Returns (steps done, 1 when the next step must rebuild)."""
        self.lane_arrivals[None] = 0
        self.lane_steps[None] = 0
        self.lane_rebuild[None] = 0
        self.lane_stalled[None] = 0
        for t in range(self.lanes * LANE_STRIDE):
            lane = t // LANE_STRIDE
            if t % LANE_STRIDE != 0:
                continue
            passed = 0
            for _ in range(steps):
                if self.lane_rebuild[None] == 0 and self.lane_stalled[None] == 0:
                    moved = 0.0  # this lane's largest squared displacement since the rebuild
                    if ti.static(self.n_members > 1):  # an ensemble's: per member, in lane_moved
                        for m in range(self.n_members):
                            self.lane_moved[lane, m] = 0.0
                    for p in ti.static(range(len(self.step_phases))):
                        phase = ti.static(self.step_phases[p])
                        if ti.static(phase.over == "once" and self.n_members == 1):
                            self.lane_moved[lane, 0] = moved
                        if ti.static(p > 0):
                            passed = self._lane_barrier(passed)
                        if ti.static(phase.over == "once"):
                            if lane == 0:
                                for m in range(self.n_members):
                                    for other in range(self.lanes):
                                        self.max_displacement_sq[m] = ti.max(self.max_displacement_sq[m],
                                                                             self.lane_moved[other, m])
                                self.lane_rebuild[None] = phase.item()
                                self.lane_steps[None] = self.lane_steps[None] + 1
                        else:
                            share = self._lane_share(lane, phase.over)
                            for k in range(share[0], share[1]):
                                if ti.static(phase.moves and self.n_members > 1):
                                    m = self.member[k]
                                    self.lane_moved[lane, m] = ti.max(self.lane_moved[lane, m], phase.item(k))
                                elif ti.static(phase.moves):
                                    moved = ti.max(moved, phase.item(k))
                                else:
                                    phase.item(k)
                    passed = self._lane_barrier(passed)
        return ti.Vector([self.lane_steps[None], self.lane_rebuild[None]])

    def _advance_steps(self, steps: int) -> None:
        while steps > 0:
            if self._need_rebuild.any():
                self._rebuild_flagged()
            if self.launch == "serial":
                done, rebuild = (int(v) for v in self._advance_serially(steps))
            elif self.launch == "lanes":
                done, rebuild = (int(v) for v in self._advance_in_lanes(steps))
                if self.lane_stalled[None]:
                    raise RuntimeError(f"the {self.lanes} stepping lanes stalled at step {self.step_count + done}: "
                                       "a thread did not reach a barrier (too few CPU threads?)")
            else:
                done, rebuild = 1, self._advance()
            for m, dt in enumerate(self.member_dt):
                if not self._frozen[m]:
                    self.member_steps[m] += done
                    for _ in range(done):
                        self.member_time[m] += dt
            self.step_count += done
            if rebuild:
                self._need_rebuild = (np.ones(1, bool) if self.n_members == 1 else
                                      self.rebuild_request.to_numpy().astype(bool))
            steps -= done

    @ti.kernel
    def _count_crossing(self, share: ti.i32) -> ti.types.vector(2, ti.i32):
        """(entries of the sphere table whose two spheres lie in different lanes' shares of
        `share` spheres, entries in all): counted in place, where reading the table back to
        numpy at every rebuild took 1.4 ms of a 1,628-sphere sample's 8.7 ms rebuild."""
        crossing, entries = 0, 0
        ti.loop_config(serialize=True)
        for i in range(self.n):
            for e in range(self.sphere_start[i], self.sphere_start[i] + self.sphere_count[i]):
                crossing += int(i // share != self.sphere_contacts.partner(e) // share)
                entries += 1
        return ti.Vector([crossing, entries])

    def _choose_launch(self) -> None:
        """Auto stepping on the CPU: lanes for a sample above SERIAL_MAX_SPHERES; below it,
        lanes only where each lane gets LANES_MIN_SPHERES spheres and the sphere order keeps
        contacts within a lane (at most LANES_MAX_CROSSING of the entries cross: a lane
        reading spheres that another lane has just moved waits for their cache lines),
        else one serial launch."""
        if self.n > SERIAL_MAX_SPHERES:
            self.launch = "lanes"  # the crossing is not measured (it would read the table back each rebuild)
            return
        crossing, entries = (int(v) for v in self._count_crossing(-(-self.n // self.lanes)))
        self.lane_crossing = crossing / entries if entries else 0.0
        enough = self.n >= LANES_MIN_SPHERES * self.lanes
        self.launch = "lanes" if enough and self.lane_crossing <= LANES_MAX_CROSSING else "serial"
