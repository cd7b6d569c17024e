"""Reference models (section 6.2): smooth references from set-point steps.

Both are third order, a first-order low-pass in series with a critically (or otherwise) damped
mass-spring-damper (Fossen 2011, sec. 12.1.1):

    x_ddd = omega^3 (r - x) - (2 zeta + 1) omega x_dd - (2 zeta + 1) omega^2 x_d

The quaternion model applies the same law on SO(3): the "position error" is the rotation vector
e = log(q_d^* (x) q_set) in the desired frame, the states are the desired attitude q_d, its body
rate omega_d and angular acceleration alpha_d; q_d moves by the exponential map, so it stays unit.
Both are advanced with explicit Euler at the control rate (they are discrete-time filters of the
controller, not part of the plant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import kernels
from .conventions import matrix_to_quat, normalize_quat, quat_conjugate, quat_multiply, quat_to_matrix


@dataclass(frozen=True)
class ReferenceModelParams:
    natural_frequency: float  # omega [rad/s]
    damping: float = 1.0  # zeta [-]


class PositionReferenceModel:
    """Third-order reference model for a vector (here rho_d = [P_d; L_d])."""

    def __init__(self, params: ReferenceModelParams, x0: np.ndarray) -> None:
        self.p = params
        self.x = np.array(x0, dtype=float)
        self.xd = np.zeros_like(self.x)
        self.xdd = np.zeros_like(self.x)

    def step(self, r: np.ndarray, dt: float) -> None:
        """One Euler step, in place: the compiled cooperative layer holds views of x, xd, xdd."""
        w, z = self.p.natural_frequency, self.p.damping
        xddd = w**3 * (r - self.x) - (2 * z + 1) * w * self.xdd - (2 * z + 1) * w * w * self.xd
        self.x += dt * self.xd
        self.xd += dt * self.xdd
        self.xdd += dt * xddd


class QuaternionReferenceModel:
    """Third-order attitude reference model keeping q_d unit (scalar-first quaternions)."""

    def __init__(self, params: ReferenceModelParams, q0: np.ndarray) -> None:
        self.p = params
        self.q = np.array(normalize_quat(q0), dtype=float)
        self.omega = np.zeros(3)  # body rate of the desired frame [rad/s]
        self.alpha = np.zeros(3)

    def step(self, q_set: np.ndarray, dt: float) -> None:
        """Advance by dt [s] towards the set-point q_set (compiled; see step_reference)."""
        kernels.quaternion_reference_step(self.q, self.omega, self.alpha, np.asarray(q_set, float),
                                          self.p.natural_frequency, self.p.damping, dt)

    def step_reference(self, q_set: np.ndarray, dt: float) -> None:
        """:meth:`step` in numpy with Pinocchio's log3/exp3 (the kernel is tested against it)."""
        w, z = self.p.natural_frequency, self.p.damping
        q_err = quat_multiply(quat_conjugate(self.q), q_set)
        if q_err[0] < 0:  # the shorter way round
            q_err = -q_err
        e = pin.log3(quat_to_matrix(q_err))
        jerk = w**3 * e - (2 * z + 1) * w * self.alpha - (2 * z + 1) * w * w * self.omega
        q_new = matrix_to_quat(quat_to_matrix(self.q) @ pin.exp3(self.omega * dt))
        q_new /= np.linalg.norm(q_new)  # round-off only: exp3 is a rotation
        self.q = q_new if q_new @ self.q >= 0 else -q_new
        self.omega = self.omega + dt * self.alpha
        self.alpha = self.alpha + dt * jerk
