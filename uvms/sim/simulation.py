"""The closed loop at the control rate, for every robot and cooperation scheme of a mission.

Per step: the set-point schedules (at their event times only), then the compiled step of the
cooperation schemes and every robot whose tasks and controller are compiled (all the built-in
ones). One compiled call
(:func:`uvms.sim.step.mission_steps`) makes all the steps up to the next thing Python has to do:
a set-point change, a progress report (every 1000 steps), the end; with a Python part it makes
one step. A robot with a
Python task or controller (a plugin) runs the same compiled stages one call at a time, with its
Python parts in between (:func:`uvms.sim.step.staged_step`); the run says which and why. With
``rk4`` the integration runs after the control step, from Python, on the same compiled dynamics.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from ..control.cooperation.base import CooperationScheme
from ..exceptions import MissionError, SimulationDiverged, Terminated
from ..model.closed_chain import Grasps
from ..model.dynamics import acceleration_at
from ..model.kinematics import update
from . import integrate, sensing
from .log import Log, LogKeyError, available_memory
from .robot import SimRobot
from .step import (
    ANGULAR_SPEED,
    CONTROL_AND_ACCELERATION,
    CONTROL_ONLY,
    EULER_STEP,
    LINEAR_SPEED,
    MAX_ANGULAR_SPEED,
    MAX_LINEAR_SPEED,
    NON_FINITE,
    Carried,
    MissionLoop,
    NoObject,
    NoScheme,
    Team,
    finish_step,
    mission_steps,
    staged_step,
    team_advance,
    team_references,
)


def divergence_message(status: int, value: float) -> str:
    """What a status code of :func:`uvms.sim.step.state_status` says."""
    if status == NON_FINITE:
        return "non-finite configuration or velocity (NaN/Inf)"
    if status == LINEAR_SPEED:
        return f"base linear speed {value:.3g} m/s > {MAX_LINEAR_SPEED} m/s"
    if status == ANGULAR_SPEED:
        return f"angular or joint speed {value:.3g} rad/s > {MAX_ANGULAR_SPEED} rad/s"
    return f"status {status}"


@dataclass
class SimulationResult:
    log: dict[str, np.ndarray]
    status: str  # "completed", "diverged", "interrupted" or "terminated"
    message: str
    wall_time: float
    simulated_time: float


class Simulation:
    """Runs a :class:`~uvms.app.mission.Mission` (which it consumes: its tasks, controllers and
    schemes hold the states of this run).

    Attributes:
        robots: name -> :class:`~uvms.sim.robot.SimRobot`.
        log: the :class:`~uvms.sim.log.Log`.
        slow_path: one line per robot that runs stage by stage from Python, saying why.
    """

    def __init__(self, mission) -> None:
        if getattr(mission, "_consumed", False):
            raise RuntimeError("a Mission runs once: load it again for another Simulation")
        mission._consumed = True
        self.mission = mission
        self.dt = mission.dt
        self.n_steps = int(round(mission.duration / mission.dt))
        # every log_every-th step, and the final state whether or not log_every divides the steps
        self.n_log = self.n_steps // mission.log_every + 1 + (self.n_steps % mission.log_every != 0)
        self.log = Log(self.n_log)
        try:
            self._build(mission)
        except LogKeyError as exc:
            robot = exc.key.split(".")[0] if exc.key.split(".")[0] in mission.robots else None
            where = f"robots.{robot}" if robot else "cooperation"
            raise MissionError(mission.file, where, f"{exc.why} ('{exc.key}')") from None
        self.slow_path = [f"robot '{r.name}' runs the loop stage by stage from Python, slower than the "
                          f"compiled step (docs/extending.md): {', '.join(r.python_parts)} "
                          "has no compiled form" for r in self.robots.values() if r.staged]
        self._mission = None  # MissionLoop and the compiled entry point, from prepare()
        self._at = np.zeros(2, dtype=np.int64)  # the next step and log row (uvms.sim.step.mission_steps)

    def _build(self, mission) -> None:
        """Every robot's compiled state, the schemes bound to their robots, the log channels."""
        # stream 0 of the run's seed: the current (further streams for other random processes)
        self.water = mission.current.water(mission.duration, np.random.default_rng([mission.seed, 0]))
        self.robots = {name: SimRobot(s, self.water) for name, s in mission.robots.items()}
        self.grasps = self._grasps(mission)
        self.schemes = list(mission.schemes)
        for scheme in self.schemes:
            ee = [self.robots[n].sensed.ee_pos for n in scheme.robots]
            tasks = [mission.robots[n].cooperative_task for n in scheme.robots]
            targets = [t.attach_cooperation(attitude=True) if scheme.attitude else t.attach_cooperation()
                       for t in tasks]
            if scheme.needs_object:
                scheme.attach_object(self.grasps)
            scheme.attach(ee, targets)
            if not scheme.compiled and type(scheme).references is CooperationScheme.references:
                raise MissionError(mission.file, "cooperation.type", f"cooperation type "
                                   f"'{scheme.type_name}' has neither a compiled state nor a references() "
                                   "method (docs/extending.md)")
        self.clock = np.zeros(1)
        team_sources = {"t": self.clock, "current": self.water.vc}
        for s in self.schemes:
            team_sources.update(s.signals())
        object_sources = self._object_sources()
        self._check_log_size(mission, [r.log_sources() for r in self.robots.values()]
                             + [team_sources, object_sources])
        for r in self.robots.values():
            r.attach_log(self.log)
        compiled_schemes = tuple(s.state for s in self.schemes if s.compiled)
        carried = NoObject() if self.grasps is None else \
            Carried(self.grasps, self.log.channels(object_sources), np.zeros(1))
        self.team = Team(self.water, compiled_schemes or (NoScheme(),),
                         self.log.channels(team_sources, scalar=("t",)), self.clock, carried)

    def _grasps(self, mission) -> Grasps | None:
        """The closed chain of the mission's object (:mod:`uvms.model.closed_chain`), or None."""
        obj = mission.object
        if obj is None:
            return None
        staged = [n for n in obj.grasps if self.robots[n].staged]
        if staged:
            raise MissionError(mission.file, f"robots.{staged[0]}", "a robot that holds the object needs "
                               "compiled tasks and controller (the closed chain is solved inside the "
                               f"compiled step): {', '.join(self.robots[staged[0]].python_parts)} has none")
        self.object_q, self.object_v = obj.q0.copy(), np.zeros(6)
        self.object_plant = obj.payload.new_plant(self.object_q, self.object_v, water=self.water)
        update(self.object_plant.kin.ref)
        names = list(obj.grasps)
        T_c = obj.time_constant(mission.dt, mission.file)  # again: --dt may have changed the step
        return Grasps.build(self.object_plant, [self.robots[n].plant for n in names],
                            [obj.frames[n] for n in names], names, T_c)

    def _object_sources(self) -> dict[str, np.ndarray]:
        """The carried object's logged arrays (none without one)."""
        g = self.grasps
        if g is None:
            return {}
        kin = self.object_plant.kin
        src = {"object.pos": kin.ee_pos, "object.quat": kin.ee_quat, "object.nu": kin.v,
               "constraint_error": g.error, "constraint_angle": g.angle, "internal_force": g.internal}
        src.update({f"{n}.grasp_wrench": g.wrench[i] for i, n in enumerate(g.names)})
        return src

    def _check_log_size(self, mission, sources: list[dict]) -> None:
        """Refuse, before allocating it, a log that would not fit in the memory available."""
        need = sum(self.log.size(s) for s in sources)
        self.log_bytes = need  # the whole log, uncompressed (an upper bound of log.npz on disk)
        have = available_memory()
        if need > 0.8 * have:
            values = need // (8 * self.n_log)
            raise MissionError(mission.file, "simulation", f"the log would take {need / 2**30:.3g} GiB "
                               f"({self.n_log} rows of {values} values), more than 80 % of the "
                               f"{have / 2**30:.3g} GiB of memory available: raise simulation.log_every "
                               f"(now {mission.log_every}) or shorten simulation.duration")

    def schedules(self) -> list:
        out = [s for r in self.robots.values() for s in r.schedules()]
        return out + [s for sc in self.schemes for s in sc.schedules() if s is not None]

    def event_times(self) -> list[float]:
        """Times of every set-point change after t = 0."""
        return sorted({t for s in self.schedules() for t in s.events})

    def prepare(self) -> float:
        """Compile, or load from numba's cache, the loop's compiled step for this mission's
        robots, without stepping anything; returns the seconds it took (half a minute on the
        first run after installation, some seconds for a new combination of robot, task and
        controller types, a fraction of a second afterwards). :meth:`run` calls it before its
        clock starts, so wall time and real-time factor measure the simulation."""
        if self._mission is not None:
            return 0.0
        t0 = time.perf_counter()
        i64, f64 = numba.types.int64, numba.types.float64
        compiled = [r for r in self.robots.values() if not r.staged]
        entry = ms = None
        if compiled:
            ms = MissionLoop(self.team, tuple(r.loop for r in compiled)).ref
            # compile() returns the compiled overload's own entry point: calling it skips the
            # dispatcher's type resolution, which for a StructRef argument is Python code costing
            # about a microsecond per call, a few percent of a whole mission step
            entry = mission_steps.compile((numba.typeof(ms), f64, i64, i64, i64, numba.typeof(self._at)))
        else:
            team = numba.typeof(self.team.ref)
            team_references.compile((team, i64))
            team_advance.compile((team, f64))
        for r in self.robots.values():
            if r.staged or self.mission.integrator != "euler":
                finish_step.compile((numba.typeof(r.loop.ref), f64))
        self._mission = (compiled, ms, entry)
        return time.perf_counter() - t0

    def _rk4(self, r: SimRobot, dt: float) -> int:
        """The rk4 step of one robot after its control step left zeta_dot in ``plant.acc``,
        then :func:`~uvms.sim.step.finish_step`; returns its status."""
        plant, tau = r.plant, r.alloc.tau
        pref = plant.ref

        def accel(q, v):
            acceleration_at(pref, q, v, tau)
            return plant.acc.copy()

        q, v = integrate.step(plant.model, r.q, r.v, accel, dt, "rk4", a0=plant.acc.copy())
        r.q[:] = q
        r.v[:] = v
        return finish_step(r.loop.ref, dt)

    def _steps(self, k: int, k_end: int, mode: int, log_every: int) -> tuple[int, SimulationDiverged | None]:
        """Steps k, ..., k_end - 1 (one unless nothing runs in Python): control (and, with Euler,
        the whole step) of every robot; the Python schemes' references, the compiled call, the
        staged robots, logging every ``log_every``-th step. Returns the next step and the
        divergence of the last one, if any."""
        compiled, ms, entry = self._mission
        dt, lg = self.dt, self.log
        row = lg.n if k % log_every == 0 else -1
        for s in self._python_schemes:
            s.references()
        failed = None
        if entry is not None:
            at = self._at
            at[0], at[1] = k, lg.n
            code = entry(ms, dt, k_end, log_every, mode, at)
            k_next, lg.n = int(at[0]), int(at[1])
            if code >= 0:
                failed = self._diverged(compiled[code // 16] if code // 16 < len(compiled) else None,
                                        code % 16, k_next * dt)
            if not self._staged:
                return k_next, failed
        else:
            team_references(self.team.ref, row)
            lg.n += 1 if row >= 0 else 0
        for r in self._staged:
            code = staged_step(r, dt, row, mode)
            if code and failed is None:
                failed = self._diverged(r, code, (k + 1) * dt)
        return k + 1, failed

    def _advance(self, t: float) -> None:
        """After the control step: rk4 (if chosen), the Python parts' references, the schemes
        without a compiled robot to step them."""
        dt = self.dt
        if self.mission.integrator != "euler":
            for r in self.robots.values():
                code = self._rk4(r, dt)
                if code:
                    raise self._diverged(r, code, t + dt)
                for task in r.tasks:
                    if not task.compiled:
                        task.step(dt)
        for s in self._python_schemes:
            s.step(dt)
        if self._mission[2] is None:
            team_advance(self.team.ref, dt)

    def run(self, progress: Callable[[float, float], None] | None = None,
            on_sample: Callable[[float, Simulation], None] | None = None) -> SimulationResult:
        """Run to the end, or until divergence or Ctrl-C; the log up to then is kept.

        ``on_sample(t, sim)`` runs after each logged instant t; it should read that instant from
        the log's last row (``sim.log.data[key][sim.log.n - 1]``): the robots' state arrays
        have by then already advanced to t + dt.
        """
        self.prepare()
        # stream 1 of the run's seed: measurement noise (numba's generator, one for every robot)
        sensing.seed(int(np.random.SeedSequence([self.mission.seed, 1]).generate_state(1)[0]))
        for r in self.robots.values():
            r.measure()
        self._staged = [r for r in self.robots.values() if r.staged]
        self._python_schemes = [s for s in self.schemes if not s.compiled]
        euler = self.mission.integrator == "euler"
        # Python work at every step: then each compiled call makes one step
        extra = bool(self._staged or self._python_schemes or not euler or self._mission[2] is None)
        per_step = extra or on_sample is not None
        mode = EULER_STEP if euler else CONTROL_AND_ACCELERATION
        schedules = self.schedules()
        next_event = min(sc.next_t for sc in schedules) if schedules else np.inf
        clock, log_every, n_steps, dt = self.clock, self.mission.log_every, self.n_steps, self.dt
        k_event = _first_step_at(next_event, dt, n_steps)
        status, message = "completed", ""
        start = time.perf_counter()
        k, t = 0, 0.0
        try:
            while True:
                t = k * dt
                clock[0] = t
                if k >= k_event:
                    next_event = _update_schedules(schedules, t)
                    k_event = _first_step_at(next_event, dt, n_steps)
                last = k == n_steps
                if last or per_step:
                    k_end = k + 1
                else:  # up to the next event, the next progress report (every 1000 steps), the end
                    report = k if k % 1000 == 0 else k + 1000 - k % 1000
                    k_end = max(k + 1, min(report + 1, n_steps, k_event))
                # the final state is logged whatever log_every is (a step of its own: k_end = k + 1)
                k_next, failed = self._steps(k, k_end, CONTROL_ONLY if last else mode,
                                             1 if last else log_every)
                t = (k_next - 1) * dt
                if on_sample is not None and (last or (k_next - 1) % log_every == 0):
                    on_sample(t, self)
                if failed is not None:
                    raise failed
                if last:
                    break
                if extra:
                    self._advance(t)
                if progress is not None and (k_next - 1) % 1000 == 0:
                    progress(t, time.perf_counter() - start)
                k = k_next
        except SimulationDiverged as exc:
            status, message = "diverged", str(exc)
        except (KeyboardInterrupt, Terminated) as exc:
            t = self._interrupted(per_step, t)
            status, message = (("interrupted", f"interrupted by the user at t = {t:.3f} s")
                               if isinstance(exc, KeyboardInterrupt) else
                               ("terminated", f"terminated (SIGTERM) at t = {t:.3f} s"))
        wall = time.perf_counter() - start
        if progress is not None:
            progress(t, wall)
        return SimulationResult(self.log.trimmed(), status, message, wall, t)

    def _interrupted(self, per_step: bool, t: float) -> float:
        """After a signal: with many steps per call, the log keeps every row that the call wrote
        before the signal stopped it (``_at``; the steps before the last counted one are whole);
        returns the time of the last step made (the loop's own t with one step per call)."""
        if per_step:
            return t
        self.log.n = int(self._at[1])
        return max(int(self._at[0]) - 1, 0) * self.dt

    def _diverged(self, r: SimRobot | None, status: int, t: float) -> SimulationDiverged:
        """The divergence of robot r (None: the carried object)."""
        if r is None:
            why = divergence_message(status, float(self.team.carried.diag[0]))
            return SimulationDiverged(t, "object", why)
        return SimulationDiverged(t, r.name, divergence_message(status, float(r.diag[0])))


def _first_step_at(t_event: float, dt: float, n_steps: int) -> int:
    """The first step k whose time k dt reaches t_event, as the loop has always tested it
    (k dt + 1e-12 >= t_event); n_steps + 1 if none does."""
    if not t_event <= (n_steps + 1) * dt:
        return n_steps + 1
    k = max(int(np.floor((t_event - 1e-12) / dt)) - 1, 0)
    while k * dt + 1e-12 < t_event:
        k += 1
    return k


def _update_schedules(schedules: list, t: float) -> float:
    """Set-points that change at t; returns the time of the next change."""
    for sc in schedules:
        if t + 1e-12 >= sc.next_t:
            sc.update(t)
    return min(sc.next_t for sc in schedules)


def ee_attitude_error_deg(quat: np.ndarray, quat_d: np.ndarray) -> np.ndarray:
    """Angle between two attitudes [deg], rows of scalar-first quaternions."""
    dots = np.abs(np.sum(quat * quat_d, axis=-1))
    return np.rad2deg(2.0 * np.arccos(np.clip(dots, -1.0, 1.0)))


__all__ = ["Simulation", "SimulationResult", "ee_attitude_error_deg"]
