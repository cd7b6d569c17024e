"""Base attitude task, eq. (19)-(24): any subset of roll, pitch and yaw."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...compiled import njit, struct
from ...config import Section
from ...model.kinematics import Kinematics
from ...model.robot import Robot
from ...schema import Key, Schema
from ..references import VectorReference, read_vector_reference, vector_reference_keys
from .base import (
    ReferenceTask,
    advance,
    advance_reference,
    fill,
    read_axes,
    read_gain,
    register_task,
    task_error,
    task_keys,
)

AXES = ("roll", "pitch", "yaw")


@struct
@dataclass(frozen=True)
class BaseAttitudeState:
    axes: np.ndarray  # (d,) int64: 0 roll, 1 pitch, 2 yaw
    gain: np.ndarray  # (d,)
    reference: VectorReference  # Theta_d of the selected axes [rad]
    x: np.ndarray  # (d,) the selected angles (logged)


@njit(cache=True, fastmath=False)
def _error(t, kin, e):  # pragma: no cover - compiled
    """x_tilde = Theta_d - Theta, wrapped to [-pi, pi)."""
    for r in range(t.axes.shape[0]):
        t.x[r] = kin.rpy[t.axes[r]]
        e[r] = (t.reference.out[r] - t.x[r] + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True, fastmath=False)
def _fill(t, kin, J, c):  # pragma: no cover - compiled
    """Rows S T_nb(Theta) of J (eq. 21, 24) and c = Theta_d_dot + K x_tilde.
    Oracle: ``oracles.base_attitude_task`` (tests/test_control_tasks.py)."""
    phi, theta = kin.rpy[0], kin.rpy[1]
    sphi, cphi = np.sin(phi), np.cos(phi)
    cth, tth = np.cos(theta), np.tan(theta)
    _error(t, kin, c)
    for r in range(t.axes.shape[0]):
        for k in range(J.shape[1]):
            J[r, k] = 0.0
        axis = t.axes[r]
        if axis == 0:
            J[r, 3], J[r, 4], J[r, 5] = 1.0, sphi * tth, cphi * tth
        elif axis == 1:
            J[r, 3], J[r, 4], J[r, 5] = 0.0, cphi, -sphi
        else:
            J[r, 3], J[r, 4], J[r, 5] = 0.0, sphi / cth, cphi / cth
        c[r] = t.reference.xd[r] + t.gain[r] * c[r]


fill.register(BaseAttitudeState, _fill)
task_error.register(BaseAttitudeState, _error)
advance.register(BaseAttitudeState, advance_reference)


@register_task("base_attitude")
class BaseAttitude(ReferenceTask):
    """x_b = S Theta_nb with S selecting rows of [phi, theta, psi] (eq. 19, 22).

    J_b = [0, S T_nb(Theta_nb), 0] (eq. 21, 24): Theta_dot = T_nb omega with omega in the base
    frame. T_nb is singular at pitch = +-90 deg, which this task keeps the base away from.
    Errors are wrapped to [-pi, pi); the reference model filters the angles as given (a yaw
    set-point step from 350 to 10 deg turns the long way: give -10).
    """

    schema = Schema("Task base_attitude", task_keys("base_attitude", "len(axes)") + (
        Key("axes", "list", "Which of roll, pitch, yaw the task controls, distinct (eq. 19, 22).", "",
            items="string"),
    ) + vector_reference_keys("base_attitude", "Roll, pitch, yaw (ZYX) of the base on `axes`",
                              "rad", "len(axes)", "0: level, heading north"),
        "x_b = S Theta_nb (eq. 19-24): the base's roll, pitch and yaw.")

    def __init__(self, name: str, gain: np.ndarray, axes: list[str], reference: VectorReference) -> None:
        super().__init__(name, len(axes), gain)
        self.axes = [AXES.index(a) for a in axes]
        self.state = BaseAttitudeState(np.array(self.axes, dtype=np.int64), self.gain, reference,
                                       np.zeros(self.dim))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot, kin: Kinematics) -> BaseAttitude:
        idx = read_axes(sec, AXES)
        # no target: level (zero), as eq. (19)-(24) use the task; 'initial: true' holds the start
        ref = read_vector_reference(sec, len(idx), kin.rpy[idx], True, "a base attitude",
                                    default=np.zeros(len(idx)))
        return cls(sec.string("name", "base_attitude"), read_gain(sec, len(idx)), [AXES[i] for i in idx], ref)
