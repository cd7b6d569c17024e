"""End-effector configuration task, eq. (14)-(18)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...compiled import njit, struct
from ...config import Section
from ...model.kinematics import Kinematics
from ...model.robot import Robot
from ...schema import Computed, Key, Schema
from ..references import (
    QuaternionReference,
    Schedule,
    VectorReference,
    attitude_reference_keys,
    quaternion_reference_step,
    read_pose_reference,
    vector_reference_keys,
    vector_reference_step,
)
from .base import CompiledTask, advance, fill, read_gain, register_task, task_error, task_keys

ETA_MIN = 0.1  # |eta| of an attitude set-point: farther than 168.5 deg from the NED axes is refused


@struct
@dataclass(frozen=True)
class EndEffectorState:
    """Gains, references and outputs of the end-effector task.

    ``external[0] = 1``: the position reference ``p_d`` and the velocity ``v_d`` come from a
    cooperation scheme, whose velocity command already contains the position feedback (eq. 9);
    else they are the ``position`` reference model's output. ``external[0] = 2``: the attitude
    reference too, ``q_x`` (scalar first) and its body rate ``w_x`` (a scheme that carries an
    object: the grasp fixes the end effector's attitude).
    """

    gain: np.ndarray  # (6,)
    position: VectorReference
    attitude: QuaternionReference
    external: np.ndarray  # (1,) int64
    p_d: np.ndarray  # (3,)
    v_d: np.ndarray  # (3,)
    q_d: np.ndarray  # (4,) the attitude reference with eta_d >= 0
    q_e: np.ndarray  # (4,) end-effector attitude with q_e . q_d >= 0
    log_q: np.ndarray  # (4,) logged attitude (eta >= 0) and reference (same hemisphere)
    log_qd: np.ndarray
    x: np.ndarray  # (6,) the task value [p_e; eps_e] of eq. (15)
    q_x: np.ndarray  # (4,) the scheme's attitude reference (external[0] = 2)
    w_x: np.ndarray  # (3,) the angular velocity command, world axes [rad/s]


@njit(cache=True, fastmath=False)
def _attitude_error(q_e, q_d):  # pragma: no cover - compiled
    """Eq. (14): eta eps_d - eta_d eps + eps x eps_d, the vector part of q_d (x) q_e^* (the
    rotation still to go, in world axes)."""
    eta, e1, e2, e3 = q_e[0], q_e[1], q_e[2], q_e[3]
    d0, d1, d2, d3 = q_d[0], q_d[1], q_d[2], q_d[3]
    return (eta * d1 - d0 * e1 + e2 * d3 - e3 * d2,
            eta * d2 - d0 * e2 + e3 * d1 - e1 * d3,
            eta * d3 - d0 * e3 + e1 * d2 - e2 * d1)


@njit(cache=True, fastmath=False)
def _prepare(t, kin):  # pragma: no cover - compiled
    """References of this instant into p_d, v_d; q_d with eta_d >= 0 and q_e with its sign; the
    logged pair.

    Why both signs matter: the error of eq. (14) is the vector part of q_d (x) q_e^*, unchanged
    when both quaternions change sign, while the rows T_eps(q_e) J_ang of eq. (16) change sign
    with q_e. Eq. (14) approximates eps_d - eps_e where eta_d, eta_e > 0, so q_d is taken with
    eta_d >= 0 and q_e in its hemisphere (a set-point given with eta < 0 would otherwise push the
    attitude away from it).
    """
    if t.external[0] == 0:
        pos = t.position
        for a in range(3):
            t.p_d[a] = pos.out[a]
            t.v_d[a] = pos.xd[a]
    qr = t.q_x if t.external[0] == 2 else t.attitude.out
    qa = kin.ee_quat
    s0 = -1.0 if qr[0] < 0.0 else 1.0
    qd = t.q_d
    for a in range(4):
        qd[a] = s0 * qr[a]
    sg = -1.0 if qa[0] * qd[0] + qa[1] * qd[1] + qa[2] * qd[2] + qa[3] * qd[3] < 0.0 else 1.0
    sl = 1.0 if qa[0] >= 0.0 else -1.0
    sd = 1.0 if sl * (qr[0] * qa[0] + qr[1] * qa[1] + qr[2] * qa[2] + qr[3] * qa[3]) >= 0.0 else -1.0
    for a in range(4):
        t.q_e[a] = sg * qa[a]
        t.log_q[a] = sl * qa[a]
        t.log_qd[a] = sd * qr[a]
    for a in range(3):
        t.x[a] = kin.ee_pos[a]
        t.x[3 + a] = t.q_e[1 + a]


@njit(cache=True, fastmath=False)
def _fill(t, kin, J, c):  # pragma: no cover - compiled
    """J_a = [J_lin (world axes); T_eps(q_e) J_ang (end-effector axes)] (eq. 16-18) and
    c = [v_d + K_p (p_d - p); T_eps(q_d) w_d + K_o eps_err] (eq. 13-14), into J and c.
    Oracle: ``oracles.ee_task`` (tests/test_control_tasks.py)."""
    _prepare(t, kin)
    q_e, q_d, w_d, gain, J_world, R_e = t.q_e, t.q_d, t.attitude.omega, t.gain, kin.ee_J, kin.ee_R
    nv = J_world.shape[1]
    eta, e1, e2, e3 = q_e[0], q_e[1], q_e[2], q_e[3]
    # T_eps(q_e) = 1/2 (eta I + S(eps)), in scalars (no temporary array in the loop)
    t00, t01, t02 = 0.5 * eta, -0.5 * e3, 0.5 * e2
    t10, t11, t12 = 0.5 * e3, 0.5 * eta, -0.5 * e1
    t20, t21, t22 = -0.5 * e2, 0.5 * e1, 0.5 * eta
    for k in range(nv):
        J[0, k] = J_world[0, k]
        J[1, k] = J_world[1, k]
        J[2, k] = J_world[2, k]
        # angular velocity in end-effector axes: R_e^T J_ang
        a0 = R_e[0, 0] * J_world[3, k] + R_e[1, 0] * J_world[4, k] + R_e[2, 0] * J_world[5, k]
        a1 = R_e[0, 1] * J_world[3, k] + R_e[1, 1] * J_world[4, k] + R_e[2, 1] * J_world[5, k]
        a2 = R_e[0, 2] * J_world[3, k] + R_e[1, 2] * J_world[4, k] + R_e[2, 2] * J_world[5, k]
        J[3, k] = t00 * a0 + t01 * a1 + t02 * a2
        J[4, k] = t10 * a0 + t11 * a1 + t12 * a2
        J[5, k] = t20 * a0 + t21 * a1 + t22 * a2
    feedback_included = t.external[0] != 0
    for i in range(3):
        c[i] = t.v_d[i] if feedback_included else t.v_d[i] + gain[i] * (t.p_d[i] - kin.ee_pos[i])
    if t.external[0] == 2:
        # the scheme's angular velocity command (world axes, feedback included): eps_e_dot of
        # that rotation, T_eps(q_e) R_e^T omega, so that the task asks J_ang zeta = omega exactly
        w = t.w_x
        a0 = R_e[0, 0] * w[0] + R_e[1, 0] * w[1] + R_e[2, 0] * w[2]
        a1 = R_e[0, 1] * w[0] + R_e[1, 1] * w[1] + R_e[2, 1] * w[2]
        a2 = R_e[0, 2] * w[0] + R_e[1, 2] * w[1] + R_e[2, 2] * w[2]
        c[3] = t00 * a0 + t01 * a1 + t02 * a2
        c[4] = t10 * a0 + t11 * a1 + t12 * a2
        c[5] = t20 * a0 + t21 * a1 + t22 * a2
        return
    err0, err1, err2 = _attitude_error(q_e, q_d)
    d0, d1, d2, d3 = q_d[0], q_d[1], q_d[2], q_d[3]
    # T_eps(q_d) w_d
    f0 = 0.5 * (d0 * w_d[0] - d3 * w_d[1] + d2 * w_d[2])
    f1 = 0.5 * (d3 * w_d[0] + d0 * w_d[1] - d1 * w_d[2])
    f2 = 0.5 * (-d2 * w_d[0] + d1 * w_d[1] + d0 * w_d[2])
    c[3] = f0 + gain[3] * err0
    c[4] = f1 + gain[4] * err1
    c[5] = f2 + gain[5] * err2


@njit(cache=True, fastmath=False)
def _error(t, kin, e):  # pragma: no cover - compiled
    _prepare(t, kin)
    for i in range(3):
        e[i] = t.p_d[i] - kin.ee_pos[i]
    e[3], e[4], e[5] = _attitude_error(t.q_e, t.q_d)


@njit(cache=True, fastmath=False)
def _advance(t, dt):  # pragma: no cover - compiled
    if t.external[0] == 0:
        vector_reference_step(t.position, dt)
    if t.external[0] != 2:
        quaternion_reference_step(t.attitude, dt)


fill.register(EndEffectorState, _fill)
task_error.register(EndEffectorState, _error)
advance.register(EndEffectorState, _advance)


@register_task("end_effector_configuration")
class EndEffectorConfiguration(CompiledTask):
    """x_a = [p_ne^n; eps_e] (eq. 15), x_a_dot = J_a zeta (eq. 16-17).

    J_a = [J_lin (world axes); T_eps(q_e) J_ang (end-effector axes)], with T_eps of eq. (18):
    eps_e_dot = T_eps(q_e) omega_e expressed in the end-effector frame. The attitude error is the
    vector part of q_d (x) q_e^* (eq. 14). T_eps is singular where eta_e = 0 (a half-turn from
    the world axes): keep end-effector set-points away from it.

    Gains: K_a = diag(gain) (6 numbers; the first three act on position unless a cooperation
    scheme provides the position reference with its own feedback, eq. 9). References: the
    ``position`` and ``orientation`` sections (set-point schedules with reference models,
    :mod:`uvms.control.references`); without one, the initial value is held.
    """

    cooperative = True
    schema = Schema("Task end_effector_configuration", task_keys("end_effector", "6") + (
        Key("position", "mapping", "The end-effector position reference p_d in NED (eq. 14): "
            "`target` [m] or `reference_model` + `schedule` (entries `target` or `initial`). Not "
            "with a cooperation scheme, which provides it (eq. 7-9).", "",
            Computed("hold the initial position, or the cooperation scheme's"),
            schema=Schema("End-effector position", vector_reference_keys(
                "the end-effector position", "The end-effector position in NED", "m", "3",
                "hold the initial position"))),
        Key("orientation", "mapping", "The end-effector attitude reference q_d (eq. 14): `rpy` / "
            "`rpy_deg` / `quaternion` / `initial`, or `reference_model` + `schedule`; within 168 deg "
            "of the NED axes (T_eps of eq. 18 is singular at a half-turn).", "",
            Computed("hold the initial attitude"),
            schema=Schema("End-effector orientation", attitude_reference_keys(
                "The end-effector attitude", "hold the initial attitude"))),
    ), "x_a = [p_e; eps_e] (eq. 14-18): the end effector's position in NED and its attitude.")

    def __init__(self, name: str, gain: np.ndarray, position: VectorReference,
                 attitude: QuaternionReference, position_given: bool = False,
                 orientation_given: bool = False) -> None:
        super().__init__(name, 6, gain)
        self.position_given, self.orientation_given = position_given, orientation_given
        self.state = EndEffectorState(self.gain, position, attitude, np.zeros(1, dtype=np.int64),
                                      np.zeros(3), np.zeros(3), np.zeros(4), np.zeros(4), np.zeros(4),
                                      np.zeros(4), np.zeros(6), attitude.out.copy(), np.zeros(3))

    def attach_cooperation(self, attitude: bool = False) -> tuple[np.ndarray, ...]:
        """Take the position reference (and with ``attitude`` the attitude reference) from a
        cooperation scheme: returns the arrays it writes, (p_d, v_d) or (p_d, v_d, q_d, w_d)."""
        s = self.state
        s.external[0] = 2 if attitude else 1
        return (s.p_d, s.v_d, s.q_x, s.w_x) if attitude else (s.p_d, s.v_d)

    @property
    def cooperating(self) -> bool:
        return bool(self.state.external[0])

    def schedules(self) -> list[Schedule]:
        s = self.state
        own = (() if self.cooperating else (s.position,)) + ((s.attitude,) if s.external[0] != 2 else ())
        return [r.schedule for r in own]

    def signals(self) -> dict[str, np.ndarray]:
        s = self.state
        return {"ee_pos_d": s.p_d, "ee_quat": s.log_q, "ee_quat_d": s.log_qd}

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot, kin: Kinematics) -> EndEffectorConfiguration:
        gain = read_gain(sec, 6)
        pos_given = "position" in sec
        position, attitude = read_pose_reference(sec, kin.ee_pos, kin.ee_quat, "an end-effector")
        for t, q in zip(attitude.schedule.times, attitude.schedule.values, strict=True):
            if abs(q[0]) < ETA_MIN:
                angle = np.degrees(2 * np.arccos(min(1.0, abs(q[0]))))
                raise sec.fail("orientation", f"the end-effector attitude at t = {t:g} s is {angle:.0f} deg "
                               "from the NED axes, near the half-turn where T_eps of eq. (18) is singular "
                               f"(|eta| = {abs(q[0]):.3f} < {ETA_MIN}): turn the robot's heading by 90 deg")
        return cls(sec.string("name", "end_effector"), gain, position, attitude, pos_given,
                   "orientation" in sec)
