"""Joint posture task: hold the joints at a preferred configuration (a low-priority task)."""

from __future__ import annotations

import numpy as np

from ..config import Section
from ..kinematics import Kinematics
from ..robot import Robot
from ..step import TASK_JOINT_POSTURE
from .base import CompiledTask, Task, TaskReference, read_gain, register_task


@register_task("joint_posture")
class JointPosture(Task):
    """x = theta, J = [0, I_n]; target in ``target`` (or ``target_deg``), default the neutral."""

    def __init__(self, robot: Robot, name: str, gain: np.ndarray, target: np.ndarray) -> None:
        super().__init__(robot, name, gain)
        self.dim = robot.n_joints
        self.target = target
        self._J = np.zeros((self.dim, robot.nv))
        self._J[:, 6:] = np.eye(self.dim)

    def value(self, k: Kinematics) -> np.ndarray:
        return k.q[7:]

    def jacobian(self, k: Kinematics, ref: TaskReference | None = None) -> np.ndarray:
        return self._J

    def error(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        return ref.values - self.value(k)

    def command(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        return ref.rates + self.gain * self.error(k, ref)

    def compiled_form(self, ref: TaskReference) -> CompiledTask:
        return CompiledTask(TASK_JOINT_POSTURE, self.gain, np.arange(self.dim, dtype=np.int64),
                            np.asarray(ref.values, float), np.asarray(ref.rates, float))

    def default_reference(self, k: Kinematics) -> TaskReference:
        return TaskReference(values=self.target.copy(), rates=np.zeros(self.dim))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> JointPosture:
        n = robot.n_joints
        target = sec.vector("target", n, [0.0] * n)
        return cls(robot, sec.string("name", "joint_posture"), read_gain(sec, n), target)
