"""Task interface and registry (CartesI/O-style: YAML names a ``type``, the registry builds it).

A task is a small class: its value x = f(xi) (eq. 10), its Jacobian J mapping zeta (eq. 11),
and its commanded task velocity ``x_dot_d + K x_tilde`` (the bracket of eq. 13/25) from a
reference and a gain. New task types need only ``@register_task("name")``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..config import Section, closest
from ..kinematics import Kinematics
from ..robot import Robot

TASK_TYPES: dict[str, type[Task]] = {}


def register_task(name: str) -> Callable[[type[Task]], type[Task]]:
    def deco(cls: type[Task]) -> type[Task]:
        cls.type_name = name
        TASK_TYPES[name] = cls
        return cls

    return deco


@dataclass
class TaskReference:
    """What a task should track at this instant; fields a task does not use stay None.

    position/velocity: end-effector position [m] and linear velocity [m/s] in NED.
    position_feedback_included: True when ``velocity`` already contains position feedback
        (the cooperative layer's), so the task must not add K_pos (p_d - p) again.
    quaternion/omega: desired end-effector attitude (scalar first) and its angular velocity in
        its own axes [rad/s].
    values/rates: generic task value and its derivative (e.g. base attitude angles).
    """

    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    position_feedback_included: bool = False
    quaternion: np.ndarray | None = None
    omega: np.ndarray | None = None
    values: np.ndarray | None = None
    rates: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class CompiledTask:
    """A task as rows of the compiled step's tables (:mod:`uvms.step`).

    kind: one of uvms.step.TASK_*; per row: gain, index (base axis or joint, else 0), value and
    rate of the reference (unused by the end-effector task, whose references are vectors).
    """

    kind: int
    gain: np.ndarray
    index: np.ndarray
    value: np.ndarray
    rate: np.ndarray


class Task:
    """Base class. Subclasses set ``dim`` and implement :meth:`jacobian` and :meth:`command`."""

    type_name = "task"
    dim: int
    gain: np.ndarray

    def __init__(self, robot: Robot, name: str, gain: np.ndarray) -> None:
        self.robot = robot
        self.name = name
        self.gain = np.asarray(gain, dtype=float)

    def jacobian(self, k: Kinematics, ref: TaskReference | None = None) -> np.ndarray:
        """J (dim x nv) mapping zeta to the task velocity."""
        raise NotImplementedError

    def value(self, k: Kinematics) -> np.ndarray:
        """x = f(xi)."""
        raise NotImplementedError

    def error(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        """x_tilde = x_d - x (or its attitude equivalent)."""
        raise NotImplementedError

    def command(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        """x_dot_d + K x_tilde."""
        raise NotImplementedError

    def fill(self, k: Kinematics, ref: TaskReference, J: np.ndarray, c: np.ndarray) -> None:
        """Write the Jacobian and the command into J (dim x nv) and c (dim): the solver's path.

        Subclasses may override it with a fused (compiled) version of :meth:`jacobian` and
        :meth:`command`; a test checks the two agree.
        """
        J[:] = self.jacobian(k, ref)
        c[:] = self.command(k, ref)

    def compiled_form(self, ref: TaskReference) -> CompiledTask | None:
        """This task in the compiled step's tables, or None (then the robot runs the per-stage
        reference loop, which only needs :meth:`fill`: new task types work without this)."""
        return None

    def default_reference(self, k: Kinematics) -> TaskReference:
        """Reference used when no other layer provides one (hold the current value)."""
        return TaskReference(values=self.value(k).copy(), rates=np.zeros(self.dim))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> Task:
        raise NotImplementedError


def read_gain(sec: Section, dim: int) -> np.ndarray:
    """``gain`` as a number (K = k I) or a list of ``dim`` numbers, all > 0."""
    raw = sec.raw("gain")
    if isinstance(raw, list) and len(raw) != dim:
        raise sec.fail("gain", f"expected {dim} numbers (the task's dimension), found {len(raw)}")
    g = sec.vector("gain", dim, broadcast=True)
    if np.any(g <= 0):
        raise sec.fail("gain", f"expected positive gains, found {g.tolist()}")
    return g


def build_task(sec: Section, robot: Robot) -> Task:
    kind = sec.string("type")
    if kind not in TASK_TYPES:
        raise sec.fail("type", f"unknown task type '{kind}'{closest(kind, TASK_TYPES)}; valid "
                       f"types: {sorted(TASK_TYPES)}")
    task = TASK_TYPES[kind].from_yaml(sec, robot)
    sec.finish()
    return task
