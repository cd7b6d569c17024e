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

from ...compiled import njit, struct
from ...config import Section
from ...model.robot import Robot
from ...schema import Schema
from .base import (
    CONTROLLER_TYPE,
    DynamicController,
    SampledPlant,
    control,
    dof_vector,
    gain_key,
    register_controller,
    spectral_radius,
)


@dataclass(frozen=True)
class AgstaGains:
    """Table 1 gains, every one a vector of size 6 + n, and Lambda of eq. (31)."""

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


def k1_limit(beta: np.ndarray, alpha_m: np.ndarray, m_inv: np.ndarray, dt: float) -> np.ndarray:
    """Per degree of freedom, the largest k1 with which the sampled loop settles inside alpha_m.

    On an effective inertia 1/(M^-1)_ii, sampled at dt with zero-order hold, eq. (26)-(27) without
    z map sigma -> sigma - c (|sigma|^1/2 sgn(sigma) + beta sigma), c = k1 dt (M^-1)_ii. Its
    period-2 orbit sigma -> -sigma has |sigma| = (c / (2 - c beta))^2: the chattering floor of the
    square-root term, which grows without bound as c beta -> 2 (the linear part's stability
    limit). sigma settles inside alpha_m only if that floor is below alpha_m, i.e.
    c < 2 sqrt(alpha_m) / (1 + beta sqrt(alpha_m)); above it eq. (34a) makes k1 grow until the loop
    chatters between the actuator limits (docs/control.md, sampled stability).

    Args:
        beta: eq. 27's beta per degree of freedom.
        alpha_m: eq. 34's boundary-layer half-width per degree of freedom [m/s, rad/s].
        m_inv: (M^-1)_ii, 1 / the effective inertia per degree of freedom [1/kg, 1/(kg m^2)].
        dt: control step [s].

    Returns:
        2 sqrt(alpha_m) / ((1 + beta sqrt(alpha_m)) dt (M^-1)_ii) per degree of freedom.
    """
    root = np.sqrt(np.asarray(alpha_m, dtype=float))
    return 2.0 * root / ((1.0 + np.asarray(beta) * root) * dt * np.asarray(m_inv, dtype=float))


@struct
@dataclass(frozen=True)
class AgstaState:
    """Gains and states of one robot's AGSTA (vectors of size 6 + n)."""

    beta: np.ndarray
    lam: np.ndarray
    eps: np.ndarray  # epsilon of eq. (34b)
    k1_rate: np.ndarray  # omega1 sqrt(gamma1 / 2), eq. (34a)
    alpha_m: np.ndarray
    Lambda: np.ndarray  # [K_p, K_o, K_theta] of eq. (31)
    z: np.ndarray  # integral state of eq. (26)
    k1: np.ndarray  # adaptive gain
    sigma: np.ndarray  # the sliding surface of this step (eq. 31)

    @classmethod
    def build(cls, g: AgstaGains) -> AgstaState:
        f = lambda a: np.array(a, dtype=float)  # noqa: E731
        return cls(f(g.beta), f(g.lam), f(g.epsilon), f(g.omega1 * np.sqrt(g.gamma1 / 2.0)), f(g.alpha_m),
                   np.concatenate((g.K_p, g.K_o, g.K_theta)).astype(float), np.zeros_like(f(g.beta)),
                   f(g.k1_initial), np.zeros_like(f(g.beta)))


@njit(cache=True, fastmath=False)
def agsta_step(a, sigma, dt, u):  # pragma: no cover - compiled
    """u of eq. (26)-(28) for the sliding surface sigma; advances z and k1 (eq. 34).
    Oracle: ``oracles.Agsta`` (tests/test_control_controllers.py)."""
    beta, lam, eps, k1_rate, alpha_m, k1, z = a.beta, a.lam, a.eps, a.k1_rate, a.alpha_m, a.k1, a.z
    for i in range(sigma.shape[0]):
        s = sigma[i]
        root = np.sqrt(abs(s))
        sg = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
        phi1 = root * sg + beta[i] * s
        phi2 = 0.5 * sg + 1.5 * beta[i] * root * sg + beta[i] * beta[i] * s
        k2 = 2.0 * eps[i] * k1[i] + lam[i] + 4.0 * eps[i] * eps[i]
        u[i] = -k1[i] * phi1 + z[i]
        z[i] -= dt * k2 * phi2
        if abs(s) > alpha_m[i]:
            k1[i] += dt * k1_rate[i]


@njit(cache=True, fastmath=False)
def _control(a, sig, dt):  # pragma: no cover - compiled
    """sigma = zeta - zeta_r, zeta_r = zeta_d - Lambda xi_tilde (eq. 29-31), then eq. (26)."""
    for i in range(sig.v.shape[0]):
        a.sigma[i] = sig.v[i] - (sig.zeta_d[i] - a.Lambda[i] * sig.xi_err[i])
    agsta_step(a, a.sigma, dt, sig.tau_c)


control.register(AgstaState, _control)


@register_controller("agsta")
class Agsta(DynamicController):
    """AGSTA dynamic controller of one robot (eq. 26-34); logs ``sigma`` and ``k1``."""

    schema = Schema("Controller agsta", (
        CONTROLLER_TYPE,
        gain_key("beta", "beta of eq. (27)-(28) (Table 1)."),
        gain_key("lambda", "lambda of eq. (34b) (Table 1)."),
        gain_key("gamma1", "gamma1 of eq. (34a)-(34b) (Table 1)."),
        gain_key("omega1", "omega1 of eq. (34a)-(34b): k1 grows at omega1 sqrt(gamma1 / 2) per second "
                 "while |sigma| > alpha_m (Table 1)."),
        gain_key("gamma2", "gamma2 of eq. (34b) (Table 1)."),
        gain_key("omega2", "omega2 of eq. (34b) (Table 1)."),
        gain_key("alpha_m", "The boundary layer of eq. (34a): k1 adapts while |sigma| > alpha_m "
                 "(Table 1).", "m/s, rad/s"),
        gain_key("k1_initial", "k1 at t = 0 (Table 1); `uvms info --mission` prints its sampled limit "
                 "(docs/control.md)."),
        gain_key("K_p", "Lambda's position gain in eq. (31), one per axis.", "1/s", 1.0, "3"),
        gain_key("K_o", "Lambda's attitude gain in eq. (31) (the paper's 33b: 1).", "1/s", 1.0, "3"),
        gain_key("K_theta", "Lambda's joint gain in eq. (31).", "1/s", 1.0, "n"),
    ), "The adaptive generalized super-twisting algorithm (eq. 26-34) on the sliding surface "
       "sigma = zeta - zeta_r of eq. (31). Each gain: one number for every degree of freedom, or "
       "6 + n numbers (base u v w p q r, then the joints).")

    def __init__(self, gains: AgstaGains) -> None:
        self.gains = gains
        self.state = AgstaState.build(gains)

    def signals(self) -> dict[str, np.ndarray]:
        return {"sigma": self.state.sigma, "k1": self.state.k1}

    def check(self, plant: SampledPlant, run: dict[str, np.ndarray] | None = None) -> list[str]:
        """k1 (k1_initial, or with ``run`` the largest k1 eq. 34a reached) against
        :func:`k1_limit` per degree of freedom, and the coupled linear part of eq. (26)-(27),
        sigma <- (I - dt M^-1 diag(k1 beta)) sigma, against spectral radius 1 (the hold is exact
        on sigma, a velocity, for either integrator)."""
        g, dt, m_inv = self.gains, plant.dt, plant.m_inv
        k1_max = k1_limit(g.beta, g.alpha_m, m_inv, dt)
        reached = run is not None and run.get("k1") is not None and len(run["k1"]) > 0
        k1s = np.max(run["k1"], axis=0) if reached else g.k1_initial
        what = "k1 reached" if reached else "k1_initial ="
        out = [f"dof '{name}': {what} {k1s[i]:.3g}, above {k1_max[i]:.3g}, the largest k1 with which "
               f"sigma settles inside alpha_m at dt = {dt:g} s on an effective inertia of "
               f"{1.0 / m_inv[i]:.3g} (docs/control.md, sampled stability)"
               for i, name in enumerate(plant.dof_names) if k1s[i] > k1_max[i]]
        radius = spectral_radius(np.eye(m_inv.size) - dt * plant.M_inv * (k1s * g.beta))
        if radius > 1.0:
            out.append(f"the coupled degrees of freedom: with {what.replace(' =', '')} the linear part of "
                       f"eq. (27) is unstable at dt = {dt:g} s (spectral radius {radius:.3f} > 1 through "
                       "the off-diagonal terms of M^-1; docs/control.md, sampled stability)")
        return out

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> Agsta:
        n = robot.n_joints

        def vec(key: str, size: int | None = None, default=None) -> np.ndarray:
            return dof_vector(sec, key, robot, default, size=size)

        return cls(AgstaGains(beta=vec("beta"), lam=vec("lambda"), gamma1=vec("gamma1"), omega1=vec("omega1"),
                              gamma2=vec("gamma2"), omega2=vec("omega2"), alpha_m=vec("alpha_m"),
                              k1_initial=vec("k1_initial"), K_p=vec("K_p", 3, 1.0), K_o=vec("K_o", 3, 1.0),
                              K_theta=vec("K_theta", n, 1.0)))
