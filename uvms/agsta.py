"""Adaptive generalized super-twisting algorithm (AGSTA), eq. (26)-(34), Borlaug et al. (2020).

Per degree of freedom i (element-wise on vectors of size 6 + n):

    u = -k1 phi1(sigma) + z,          z_dot = -k2 phi2(sigma)                     (eq. 26)
    phi1 = |sigma|^1/2 sgn(sigma) + beta sigma                                     (eq. 27)
    phi2 = 1/2 sgn(sigma) + 3/2 beta |sigma|^1/2 sgn(sigma) + beta^2 sigma         (eq. 28)
    k1_dot = omega1 sqrt(gamma1 / 2) if |sigma| > alpha_m else 0                   (eq. 34a)
    k2 = 2 epsilon k1 + lambda + 4 epsilon^2,  epsilon = omega2/(2 omega1) sqrt(gamma2/gamma1)  (34b)

The sliding surface (eq. 31) is sigma = zeta - zeta_r with zeta_r = zeta_d - Lambda xi_tilde, the
reference configuration xi_d obtained by integrating zeta_d through eq. (1). All of zeta is in
the base frame, so every term of Lambda xi_tilde is too:

    position:  K_p R_nb^T (p_nb - p_nb,d)        NED error rotated into the base frame
    attitude:  K_o sgn(eta_tilde) eps_tilde,     q_tilde = q_d^* (x) q (the actual attitude
               relative to the desired one; its axis is the same in both frames)
    joints:    K_theta (theta - theta_d)

Sign note: eq. (30) prints eps_tilde = eta eps_d - eta_d eps + eps_d x eps, the vector part of
q^* (x) q_d, i.e. the rotation from the actual to the desired attitude, while the position and
joint errors are actual minus desired. Used as printed it would push the attitude away from its
reference; uvms uses q_d^* (x) q (= minus the printed vector) so every component of Lambda xi_tilde
has the same sense, and a test checks that a displaced robot is pushed back. The paper gives no
numbers for K_p, K_theta (and uses K_o = I); they are mission parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels
from .conventions import quat_conjugate, quat_from_pin, quat_multiply


@dataclass(frozen=True)
class AgstaGains:
    """Table 1 gains, every one a vector of size 6 + n."""

    beta: np.ndarray
    lam: np.ndarray
    gamma1: np.ndarray
    omega1: np.ndarray
    gamma2: np.ndarray
    omega2: np.ndarray
    alpha_m: np.ndarray
    k1_initial: np.ndarray
    K_p: np.ndarray  # (3,)
    K_o: np.ndarray  # (3,)
    K_theta: np.ndarray  # (n,)

    @property
    def epsilon(self) -> np.ndarray:
        return self.omega2 / (2.0 * self.omega1) * np.sqrt(self.gamma2 / self.gamma1)


def configuration_error(q: np.ndarray, q_d: np.ndarray) -> tuple[np.ndarray, float]:
    """Lambda-free xi_tilde of eq. (30) in the base frame, and sgn(eta_tilde).

    Returns ([R^T (p - p_d); eps_tilde; theta - theta_d], sgn(eta_tilde)).
    """
    from .conventions import quat_to_matrix

    quat = quat_from_pin(q[3:7])
    quat_d = quat_from_pin(q_d[3:7])
    qt = quat_multiply(quat_conjugate(quat_d), quat)
    R = quat_to_matrix(quat)
    e = np.empty(q.size - 1)
    e[:3] = R.T @ (q[:3] - q_d[:3])
    e[3:6] = qt[1:]
    e[6:] = q[7:] - q_d[7:]
    return e, (1.0 if qt[0] >= 0 else -1.0)


class Agsta:
    """AGSTA dynamic controller of one robot; states z and k1."""

    def __init__(self, gains: AgstaGains) -> None:
        self.g = gains
        self.eps = gains.epsilon
        self.k1_rate = gains.omega1 * np.sqrt(gains.gamma1 / 2.0)
        self.z = np.zeros_like(gains.beta)
        self.k1 = gains.k1_initial.astype(float).copy()
        self.Lambda = np.concatenate((gains.K_p, gains.K_o, gains.K_theta))  # of eq. (31)

    def sliding_surface(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray,
                        zeta_d: np.ndarray) -> np.ndarray:
        """sigma = zeta - zeta_r, zeta_r = zeta_d - Lambda xi_tilde (eq. 31)."""
        e = np.empty(v.size)
        sgn = kernels.configuration_error(q, q_d, e)
        lam_e = self.Lambda * e
        lam_e[3:6] *= sgn
        return v - (zeta_d - lam_e)

    def control(self, sigma: np.ndarray, dt: float) -> np.ndarray:
        """u of eq. (26); advances z and k1 by dt [s] (compiled; see control_reference)."""
        g = self.g
        return kernels.agsta_step(sigma, self.k1, self.z, g.beta, g.lam, self.eps, self.k1_rate,
                                  g.alpha_m, dt)

    def control_reference(self, sigma: np.ndarray, dt: float) -> np.ndarray:
        """:meth:`control` in numpy, the reference the kernel is tested against."""
        g = self.g
        root = np.sqrt(np.abs(sigma))
        sgn = np.sign(sigma)
        phi1 = root * sgn + g.beta * sigma
        phi2 = 0.5 * sgn + 1.5 * g.beta * root * sgn + g.beta**2 * sigma
        k2 = 2.0 * self.eps * self.k1 + g.lam + 4.0 * self.eps**2
        u = -self.k1 * phi1 + self.z
        self.z = self.z - dt * k2 * phi2
        self.k1 = self.k1 + dt * np.where(np.abs(sigma) > g.alpha_m, self.k1_rate, 0.0)
        return u
