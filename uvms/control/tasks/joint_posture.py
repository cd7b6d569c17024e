"""Joint posture task: hold the joints at a preferred configuration (a low-priority task)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...compiled import njit, struct
from ...config import Section
from ...model.kinematics import Kinematics
from ...model.robot import Robot
from ...schema import Computed, Key, Schema
from ..references import VectorReference, read_vector_reference, vector_reference_keys
from .base import (
    ReferenceTask,
    advance,
    advance_reference,
    fill,
    read_gain,
    register_task,
    task_error,
    task_keys,
)


@struct
@dataclass(frozen=True)
class JointPostureState:
    joints: np.ndarray  # (d,) int64: index of each row's joint
    gain: np.ndarray  # (d,)
    reference: VectorReference  # theta_d [rad or m]
    x: np.ndarray  # (d,) theta of the rows' joints


@njit(cache=True, fastmath=False)
def _error(t, kin, e):  # pragma: no cover - compiled
    for r in range(t.joints.shape[0]):
        t.x[r] = kin.q[7 + t.joints[r]]
        e[r] = t.reference.out[r] - t.x[r]


@njit(cache=True, fastmath=False)
def _fill(t, kin, J, c):  # pragma: no cover - compiled
    """J = the joints' rows of [0, I_n]; c = theta_d_dot + K (theta_d - theta).
    Oracle: ``oracles.joint_posture_task`` (tests/test_control_tasks.py)."""
    for r in range(t.joints.shape[0]):
        for k in range(J.shape[1]):
            J[r, k] = 0.0
        j = t.joints[r]
        J[r, 6 + j] = 1.0
        t.x[r] = kin.q[7 + j]
        c[r] = t.reference.xd[r] + t.gain[r] * (t.reference.out[r] - kin.q[7 + j])


fill.register(JointPostureState, _fill)
task_error.register(JointPostureState, _error)
advance.register(JointPostureState, advance_reference)


@register_task("joint_posture")
class JointPosture(ReferenceTask):
    """x = theta (all joints, or those named in ``joints``), J = [0, I]; the reference is
    ``target`` (or ``target_deg``; default the neutral, zero) or a schedule."""

    schema = Schema("Task joint_posture", task_keys("joint_posture", "len(joints)") + (
        Key("joints", "list", "Names of the joints the task holds, distinct.", "",
            Computed("every joint of the robot"), items="string"),
    ) + vector_reference_keys("joint_posture", "The angles of `joints`", "rad", "len(joints)",
                              "0 (the neutral posture)"),
        "x = theta of the chosen joints: a preferred posture (usually the lowest priority).")

    def __init__(self, name: str, gain: np.ndarray, joints: list[int], reference: VectorReference) -> None:
        super().__init__(name, len(joints), gain)
        self.joints = list(joints)
        self.state = JointPostureState(np.array(joints, dtype=np.int64), self.gain, reference,
                                       np.zeros(len(joints)))

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot, kin: Kinematics) -> JointPosture:
        names = sec.list("joints", list(robot.joint_names))
        for n in names:
            if n not in robot.joint_names:
                raise sec.fail("joints", f"'{n}' is not a joint of {robot.name}; joints: {robot.joint_names}")
        if not names or len(set(names)) != len(names):
            raise sec.fail("joints", f"expected distinct joint names, found {names}")
        idx = [robot.joint_names.index(n) for n in names]
        ref = read_vector_reference(sec, len(idx), kin.q[7:][idx], True, "a joint posture",
                                    default=np.zeros(len(idx)))
        return cls(sec.string("name", "joint_posture"), read_gain(sec, len(idx)), idx, ref)
