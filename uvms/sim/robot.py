"""One robot of a simulation: every stage's state, assembled from the mission's robot setup.

:class:`RobotLoop` is the compiled state of one robot (its plant, task stack, tasks, control
signals, controller, allocation and log channels); :class:`SimRobot` builds it and, for a robot
with a Python task or controller, runs the stages of :mod:`uvms.sim.step` one at a time with
the Python parts in between.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..compiled import njit, struct
from ..control.allocation import Allocation
from ..control.controllers.base import ControlSignals, DynamicController, control
from ..control.priority import TaskStack
from ..control.references import Schedule
from ..control.tasks.base import Task, advance, fill, task_error
from ..control.weights import JointLimitWeight
from ..exceptions import MissionError
from ..model.actuators import Fault, fault_schedule
from ..model.closed_chain import STABILISATION_STEPS
from ..model.dynamics import Plant
from ..model.kinematics import Kinematics, update
from ..model.robot import Mismatch, Robot
from ..model.water import Water
from .log import Channels, Log
from .sensing import Noise, Sensor, measure


@struct
@dataclass(frozen=True)
class NoTask:
    """Stands in for the compiled tasks of a robot that has none (a numba tuple cannot be empty)."""

    unused: int = 0


@njit(cache=True, fastmath=False)
def _no_task(t, kin, J, c):  # pragma: no cover - compiled
    pass


@njit(cache=True, fastmath=False)
def _no_task_error(t, kin, e):  # pragma: no cover - compiled
    pass


@njit(cache=True, fastmath=False)
def _no_task_advance(t, dt):  # pragma: no cover - compiled
    pass


fill.register(NoTask, _no_task)
task_error.register(NoTask, _no_task_error)
advance.register(NoTask, _no_task_advance)


@struct
@dataclass(frozen=True)
class PythonController:
    """Stands in for a controller written in Python: its compiled ``control`` does nothing (the
    Python loop calls the controller between the stages)."""

    unused: int = 0


@njit(cache=True, fastmath=False)
def _python_control(c, sig, dt):  # pragma: no cover - compiled
    pass


control.register(PythonController, _python_control)


@struct
@dataclass(frozen=True)
class RobotLoop:
    """The compiled state of one robot in the loop.

    ``tasks``: the compiled tasks' states in stack order, ``rows[k] = (row0, dim)`` of the k-th
    in the stacked J and c; ``diag[0]``: the offending value when the state diverges.
    """

    plant: Plant
    sensed: Kinematics  # what the controllers see: plant.kin itself without measurement noise
    sensor: Sensor
    stack: TaskStack
    tasks: tuple
    rows: np.ndarray  # (n, 2) int64
    signals: ControlSignals
    controller: object
    alloc: Allocation
    log: Channels
    diag: np.ndarray


@dataclass
class RobotSetup:
    """One robot of a mission, as read from its YAML (see :mod:`uvms.app.mission`)."""

    name: str
    robot: Robot
    q0: np.ndarray
    v0: np.ndarray
    levels: list[list[Task]]
    weight: JointLimitWeight
    controller: DynamicController
    mismatch: Mismatch = field(default_factory=Mismatch)
    faults: list[Fault] = field(default_factory=list)
    noise: Noise = field(default_factory=Noise)

    @property
    def tasks(self) -> list[Task]:
        return [t for level in self.levels for t in level]

    @property
    def cooperative_task(self) -> Task | None:
        """The task that takes a cooperation scheme's references (the end-effector task), or None."""
        return next((t for t in self.tasks if t.cooperative), None)


@dataclass
class ObjectSetup:
    """The carried object of a mission (:mod:`uvms.model.payload`), as read from its YAML.

    Attributes:
        grasps: robot name -> the object's link whose frame that robot's end effector holds,
            in the closed chain's order.
        frames: robot name -> that frame's placement (R, p) in the object's body frame.
        stabilisation_time: T_c of the constraint stabilisation [s]
            (:mod:`uvms.model.closed_chain`); None: 10 steps of the run.
    """

    payload: object  # Payload
    q0: np.ndarray  # (7,) [p, quaternion (x, y, z, w)]
    grasps: dict[str, str]
    frames: dict[str, tuple[np.ndarray, np.ndarray]]
    stabilisation_time: float | None

    def time_constant(self, dt: float, file: Path) -> float:
        """T_c of a run with step dt [s], checked: above 4 dt the stabilisation's explicit Euler
        step does not oscillate (docs/transport.md); ``file``: the mission, for the error."""
        T_c = self.stabilisation_time if self.stabilisation_time is not None else STABILISATION_STEPS * dt
        if T_c <= 4.0 * dt:
            raise MissionError(file, "object.stabilisation_time", f"{T_c:g} s is not more than 4 dt = "
                               f"{4 * dt:g} s (dt = {dt:g} s): the stabilisation's Euler step would "
                               "oscillate; give a longer stabilisation_time")
        return T_c

    @property
    def position(self) -> np.ndarray:
        return self.q0[:3].copy()

    @property
    def quaternion(self) -> np.ndarray:
        """The initial attitude, scalar first."""
        return np.array([self.q0[6], self.q0[3], self.q0[4], self.q0[5]])

    def end_effector_pose(self, robot: str) -> tuple[np.ndarray, np.ndarray]:
        """Where robot's end effector is at t = 0: its grasp frame's (R, p) in NED."""
        R_o = self.payload.base_rotation(self.q0)
        R_g, p_g = self.frames[robot]
        return R_o @ R_g, self.q0[:3] + R_o @ p_g


class SimRobot:
    """A robot of a running simulation: its state arrays and compiled state.

    Attributes:
        q, v: the state (the arrays the compiled stages advance).
        plant, stack, signals, alloc: the stages' states (see :class:`RobotLoop`).
        python_parts: names of the tasks and controller that have no compiled form; if any,
            :func:`uvms.sim.step.staged_step` runs the stages one by one (the slower path).
    """

    def __init__(self, setup: RobotSetup, water: Water) -> None:
        """``water``: the current the plant feels (shared with the other robots)."""
        self.setup = setup
        self.name = setup.name
        self.robot = rb = setup.robot
        self.q, self.v = setup.q0.copy(), setup.v0.copy()
        self.plant = rb.new_plant(self.q, self.v, mismatch=setup.mismatch, water=water)
        update(self.plant.kin.ref)
        self.sensor = Sensor.build(setup.noise, rb.n_joints)
        if self.sensor.active:
            self.q_m, self.v_m = self.q.copy(), self.v.copy()
            self.sensed = rb.new_kinematics(self.q_m, self.v_m)
        else:
            self.q_m, self.v_m, self.sensed = self.q, self.v, self.plant.kin
        self.faults = Schedule(*fault_schedule(self.plant.act.limits.copy(), setup.faults),
                               self.plant.act.limits) if setup.faults else None
        self.tasks = setup.tasks
        self.stack = TaskStack.build(setup.levels, rb.nv, setup.weight)
        self.alloc = Allocation.build(self.plant.act)
        self.signals = ControlSignals.build(self.q_m, self.v_m, self.stack.zeta_d, self.alloc.tau)
        self.controller = setup.controller
        comp = [(t, self.stack.rows(t)) for t in self.tasks if t.compiled]
        states = tuple(t.state for t, _ in comp) or (NoTask(),)
        rows = np.array([(r.start, r.stop - r.start) for _, r in comp] or [(0, 0)], dtype=np.int64)
        self.python_parts = [f"task '{t.name}' (type {t.type_name})" for t in self.tasks if not t.compiled]
        if not self.controller.compiled:
            self.python_parts.append(f"controller (type {self.controller.type_name})")
        self.diag = np.zeros(1)
        self._parts = (states, rows)
        self.loop = None  # after attach_log

    def attach_log(self, log: Log) -> None:
        """Allocate this robot's log channels and build its compiled state."""
        states, rows = self._parts
        self.loop = RobotLoop(self.plant, self.sensed, self.sensor, self.stack, states, rows, self.signals,
                              self.controller.state if self.controller.compiled else PythonController(),
                              self.alloc, log.channels(self.log_sources()), self.diag)

    @property
    def staged(self) -> bool:
        """True if the robot runs the loop stage by stage from Python (a Python task or controller)."""
        return bool(self.python_parts)

    def log_sources(self) -> dict[str, np.ndarray]:
        """Every logged array of this robot, by log key."""
        kin, al, sig = self.plant.kin, self.alloc, self.signals
        src = {"q": self.q, "v": self.v, "ee_pos": kin.ee_pos, "rpy": kin.rpy, "zeta_d": sig.zeta_d,
               "xi_err": sig.xi_err, "tau_c": sig.tau_c, "u_cmd": al.u_cmd, "u": al.u, "tau": al.tau}
        for t in self.tasks:
            src.update(t.signals())
        src.update(self.controller.signals())
        if self.sensor.active:
            src.update({"q_measured": self.q_m, "v_measured": self.v_m})
        return {f"{self.name}.{k}": a for k, a in src.items()}

    def measure(self) -> None:
        """Draw the sensed state from the true one now (the loop does it after every step)."""
        if self.sensor.active:
            measure(self.sensor.ref, self.plant.kin.ref, self.sensed.ref)

    def schedules(self) -> list:
        """The set-point schedules of the tasks, and the actuator faults."""
        out = [s for t in self.tasks for s in t.schedules() if s is not None]
        return out + ([self.faults] if self.faults is not None else [])

    def limits_at(self, t: np.ndarray) -> np.ndarray:
        """The actuator limits at the times ``t`` (rows), faults included."""
        nominal = self.robot.actuator_limits
        if self.faults is None:
            return np.broadcast_to(nominal, (len(t), nominal.size))
        idx = np.searchsorted(np.array(self.faults.times), np.asarray(t) + 1e-12, side="right") - 1
        return np.array(self.faults.values)[np.maximum(idx, 0)]
