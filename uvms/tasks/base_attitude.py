"""Base attitude task, eq. (19)-(24): any subset of roll, pitch and yaw."""

from __future__ import annotations

import numpy as np

from ..config import Section
from ..conventions import T_nb
from ..kinematics import Kinematics
from ..robot import Robot
from ..step import TASK_BASE_ATTITUDE
from .base import CompiledTask, Task, TaskReference, read_gain, register_task

AXES = ("roll", "pitch", "yaw")


@register_task("base_attitude")
class BaseAttitude(Task):
    """x_b = S Theta_nb with S selecting rows of [phi, theta, psi] (eq. 19, 22).

    J_b = [0, S T_nb(Theta_nb), 0] (eq. 21, 24): Theta_dot = T_nb omega with omega in the base
    frame. T_nb is singular at pitch = +-90 deg, which this task keeps the base away from.
    Yaw errors are wrapped to [-pi, pi).
    """

    def __init__(self, robot: Robot, name: str, gain: np.ndarray, axes: list[str],
                 target: np.ndarray) -> None:
        super().__init__(robot, name, gain)
        self.axes = [AXES.index(a) for a in axes]
        self.dim = len(self.axes)
        self.target = target

    def value(self, k: Kinematics) -> np.ndarray:
        return k.rpy[self.axes]

    def jacobian(self, k: Kinematics, ref: TaskReference | None = None) -> np.ndarray:
        J = np.zeros((self.dim, self.robot.nv))
        J[:, 3:6] = T_nb(k.rpy)[self.axes]
        return J

    def error(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        e = ref.values - self.value(k)
        return (e + np.pi) % (2 * np.pi) - np.pi

    def command(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        return ref.rates + self.gain * self.error(k, ref)

    def compiled_form(self, ref: TaskReference) -> CompiledTask:
        return CompiledTask(TASK_BASE_ATTITUDE, self.gain, np.array(self.axes, dtype=np.int64),
                            np.asarray(ref.values, float), np.asarray(ref.rates, float))

    def default_reference(self, k: Kinematics) -> TaskReference:
        return TaskReference(values=self.target.copy(), rates=np.zeros(self.dim))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> BaseAttitude:
        axes = sec.list("axes")
        for a in axes:
            if a not in AXES:
                raise sec.fail("axes", f"'{a}' is not one of {list(AXES)}")
        if not axes or len(set(axes)) != len(axes):
            raise sec.fail("axes", f"expected distinct axes among {list(AXES)}, found {axes}")
        target = sec.vector("target", len(axes), [0.0] * len(axes))
        return cls(robot, sec.string("name", "base_attitude"), read_gain(sec, len(axes)), axes, target)
