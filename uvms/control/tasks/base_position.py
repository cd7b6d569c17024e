"""Base position task: the vehicle's position in NED, any subset of north, east and down."""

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

AXES = ("north", "east", "down")


@struct
@dataclass(frozen=True)
class BasePositionState:
    axes: np.ndarray  # (d,) int64: 0 north, 1 east, 2 down
    gain: np.ndarray  # (d,)
    reference: VectorReference  # p_d of the selected axes [m]
    x: np.ndarray  # (d,) the selected coordinates of p [m]


@njit(cache=True, fastmath=False)
def _error(t, kin, e):  # pragma: no cover - compiled
    for r in range(t.axes.shape[0]):
        t.x[r] = kin.q[t.axes[r]]
        e[r] = t.reference.out[r] - t.x[r]


@njit(cache=True, fastmath=False)
def _fill(t, kin, J, c):  # pragma: no cover - compiled
    """p_dot = R_nb v (eq. 1): J = the selected rows of [R_nb, 0, 0]; c = p_d_dot + K (p_d - p).
    Oracle: ``oracles.base_position_task`` (tests/test_control_tasks.py)."""
    R = kin.R_world[0]
    for r in range(t.axes.shape[0]):
        a = t.axes[r]
        for k in range(J.shape[1]):
            J[r, k] = 0.0
        J[r, 0], J[r, 1], J[r, 2] = R[a, 0], R[a, 1], R[a, 2]
        t.x[r] = kin.q[a]
        c[r] = t.reference.xd[r] + t.gain[r] * (t.reference.out[r] - kin.q[a])


fill.register(BasePositionState, _fill)
task_error.register(BasePositionState, _error)
advance.register(BasePositionState, advance_reference)


@register_task("base_position")
class BasePosition(ReferenceTask):
    """x = S p_nb^n, the base origin's position in NED (``axes`` among north, east, down; all
    by default); p_dot = R_nb v, so J = S [R_nb, 0, 0]. The reference (``target`` or a schedule,
    [m]) defaults to the initial position: station keeping."""

    schema = Schema("Task base_position", task_keys("base_position", "len(axes)") + (
        Key("axes", "list", "Which of north, east, down the task controls, distinct.", "",
            list(AXES), items="string"),
    ) + vector_reference_keys("base_position", "The base origin's position in NED on `axes`", "m",
                              "len(axes)",
                              "hold the initial position (station keeping)"),
        "x = S p_nb: the base origin's position in NED.")

    def __init__(self, name: str, gain: np.ndarray, axes: list[str], reference: VectorReference) -> None:
        super().__init__(name, len(axes), gain)
        self.axes = [AXES.index(a) for a in axes]
        self.state = BasePositionState(np.array(self.axes, dtype=np.int64), self.gain, reference,
                                       np.zeros(len(self.axes)))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot, kin: Kinematics) -> BasePosition:
        idx = read_axes(sec, AXES, list(AXES))
        ref = read_vector_reference(sec, len(idx), kin.q[idx], False, "a base position")
        return cls(sec.string("name", "base_position"), read_gain(sec, len(idx)), [AXES[i] for i in idx], ref)
