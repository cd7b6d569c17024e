"""What the controllers see: the true state, or the true state plus seeded white noise.

A robot with ``measurement_noise`` gets a sensed state (q_m, v_m) of its own, drawn after every
step from the true one (:func:`measure`):

    p_m = p + n_p,   quat_m = quat (x) exp(n_a / 2) (n_a a rotation vector in the base frame),
    theta_m = theta + n_theta,   zeta_m = zeta + n_zeta,

every n a zero-mean Gaussian with the given standard deviation per component, independent
between components and steps. Its kinematics (placements, Jacobians, end-effector pose) are the
ones the task priority, the tracking errors, the controller, the allocation's B(theta) and the
cooperation schemes read; the plant integrates the true state, and the applied forces are
tau = B(theta) u with the true B. A robot without noise reads its true kinematics (one set).

The noise comes from numba's generator, seeded once per run from ``simulation.seed``
(:func:`seed`): the draws are the same for the same seed, and they are logged
(``<robot>.q_measured``, ``<robot>.v_measured``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import njit, struct
from ..model.conventions import base_quat, qmul, set_base_quat
from ..model.kinematics import update


@dataclass(frozen=True)
class Noise:
    """Standard deviations of the measurement noise, per component.

    Attributes:
        position: base position in NED [m].
        attitude: base attitude, a rotation vector [rad].
        joints: joint angles [rad].
        linear_velocity: v in the base frame [m/s].
        angular_velocity: omega in the base frame [rad/s].
        joint_velocity: theta_dot [rad/s].
    """

    position: float = 0.0
    attitude: float = 0.0
    joints: float = 0.0
    linear_velocity: float = 0.0
    angular_velocity: float = 0.0
    joint_velocity: float = 0.0

    @property
    def active(self) -> bool:
        return any(x > 0 for x in self.__dict__.values())


@struct
@dataclass(frozen=True)
class Sensor:
    """``q_std`` = [position (3), attitude, joints (n)], ``v_std`` per entry of zeta; ``active``
    False for a robot that reads its true state."""

    q_std: np.ndarray
    v_std: np.ndarray
    active: bool

    @classmethod
    def build(cls, noise: Noise | None, n_joints: int) -> Sensor:
        noise = noise or Noise()
        q_std = np.concatenate(([noise.position] * 3, [noise.attitude], [noise.joints] * n_joints))
        v_std = np.concatenate(([noise.linear_velocity] * 3, [noise.angular_velocity] * 3,
                                [noise.joint_velocity] * n_joints))
        return cls(q_std.astype(float), v_std.astype(float), noise.active)


@njit(cache=True, fastmath=False)
def seed(value):  # pragma: no cover - compiled
    """Seed numba's generator, which :func:`measure` draws from."""
    np.random.seed(value)


@njit(cache=True, fastmath=False)
def measure(sensor, kin, sensed):  # pragma: no cover - compiled
    """The sensed state from the true one (module doc), then its placements (``update``)."""
    q, v, qm, vm = kin.q, kin.v, sensed.q, sensed.v
    qs, vs = sensor.q_std, sensor.v_std
    for i in range(3):
        qm[i] = q[i] + qs[i] * np.random.standard_normal()
    ax = qs[3] * np.random.standard_normal()
    ay = qs[3] * np.random.standard_normal()
    az = qs[3] * np.random.standard_normal()
    angle = np.sqrt(ax * ax + ay * ay + az * az)
    w, x, y, z = base_quat(q)
    if angle > 0.0:
        s = np.sin(0.5 * angle) / angle
        w, x, y, z = qmul(w, x, y, z, np.cos(0.5 * angle), s * ax, s * ay, s * az)
    set_base_quat(qm, w, x, y, z)
    for i in range(7, q.shape[0]):
        qm[i] = q[i] + qs[i - 3] * np.random.standard_normal()
    for i in range(v.shape[0]):
        vm[i] = v[i] + vs[i] * np.random.standard_normal()
    update(sensed)
