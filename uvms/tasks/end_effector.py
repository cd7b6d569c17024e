"""End-effector configuration task, eq. (15)-(18)."""

from __future__ import annotations

import numpy as np

from .. import kernels
from ..config import Section
from ..conventions import T_eps, quat_error_world
from ..kinematics import Kinematics
from ..robot import Robot
from ..step import TASK_END_EFFECTOR
from .base import CompiledTask, Task, TaskReference, read_gain, register_task

_ZERO3 = np.zeros(3)


@register_task("end_effector_configuration")
class EndEffectorConfiguration(Task):
    """x_a = [p_ne^n; eps_e] (eq. 15), x_a_dot = J_a zeta (eq. 16-17).

    J_a = [J_lin (world axes); T_eps(q_e) J_ang (end-effector axes)], with T_eps of eq. (18):
    eps_e_dot = T_eps(q_e) omega_e expressed in the end-effector frame. The attitude error is the
    vector part of q_d (x) q_e^* (eq. 14). T_eps is singular where eta_e = 0 (a half-turn from
    the world axes): keep end-effector set-points away from it.

    Gains: K_a = diag(gain) (6 numbers; the first three act on position unless the reference
    already carries the cooperative layer's position feedback, see :mod:`uvms.cooperation`).
    """

    dim = 6

    def _quat(self, k: Kinematics, ref: TaskReference | None) -> np.ndarray:
        q = k.ee_quat
        if ref is not None and ref.quaternion is not None and q @ ref.quaternion < 0:
            return -q
        return q

    def value(self, k: Kinematics, ref: TaskReference | None = None) -> np.ndarray:
        return np.concatenate((k.ee_pos, self._quat(k, ref)[1:]))

    def jacobian(self, k: Kinematics, ref: TaskReference | None = None) -> np.ndarray:
        J = np.empty((6, self.robot.nv))
        J[:3] = k.J_ee_world[:3]
        J[3:] = T_eps(self._quat(k, ref)) @ k.J_ee_local_ang
        return J

    def error(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        return np.concatenate((ref.position - k.ee_pos,
                               quat_error_world(ref.quaternion, self._quat(k, ref))))

    def command(self, k: Kinematics, ref: TaskReference) -> np.ndarray:
        e = self.error(k, ref)
        cmd = np.empty(6)
        v = ref.velocity if ref.velocity is not None else np.zeros(3)
        cmd[:3] = v if ref.position_feedback_included else v + self.gain[:3] * e[:3]
        w = ref.omega if ref.omega is not None else np.zeros(3)
        cmd[3:] = T_eps(ref.quaternion) @ w + self.gain[3:] * e[3:]
        return cmd

    def fill(self, k: Kinematics, ref: TaskReference, J: np.ndarray, c: np.ndarray) -> None:
        v = ref.velocity if ref.velocity is not None else _ZERO3
        w = ref.omega if ref.omega is not None else _ZERO3
        kernels.ee_task(k.ee_pos, self._quat(k, ref), k.J_ee_world, k.ee_R, ref.position, v,
                        ref.position_feedback_included, ref.quaternion, w, self.gain, J, c)

    def compiled_form(self, ref: TaskReference) -> CompiledTask:
        z = np.zeros(6)
        return CompiledTask(TASK_END_EFFECTOR, self.gain, np.zeros(6, dtype=np.int64), z, z)

    def default_reference(self, k: Kinematics) -> TaskReference:
        return TaskReference(position=k.ee_pos.copy(), velocity=np.zeros(3),
                             quaternion=k.ee_quat.copy(), omega=np.zeros(3))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> EndEffectorConfiguration:
        return cls(robot, sec.string("name", "end_effector"), read_gain(sec, 6))
