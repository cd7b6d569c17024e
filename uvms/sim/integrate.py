"""Fixed-step integration of eq. (1)-(2) on the configuration manifold.

The configuration moves by the exponential map of the free-flyer
(:func:`uvms.model.kinematics.integrate_configuration`), so the base quaternion stays on the
unit sphere whatever the step. ``euler`` is the paper's ODE1
(explicit Euler); ``rk4`` is the Runge-Kutta-Munthe-Kaas form of the classical scheme: every
stage's configuration is reached from q by the exponential of a tangent vector, and stage
velocities are mapped back to that tangent space with dexp^-1 (``pin.dIntegrate``), so the scheme
is fourth order on the manifold (a test checks the error ratio 16 on halving dt). Inputs are held
over the step. The simulation's Euler step runs inside the compiled robot step
(:func:`uvms.sim.step.conclude`) with the same exponential.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..compiled import njit
from ..model.kinematics import integrate_configuration

METHODS = ("euler", "rk4")
Accel = Callable[[np.ndarray, np.ndarray], np.ndarray]


def exp(q: np.ndarray, u: np.ndarray, h: float = 1.0) -> np.ndarray:
    """q (+) u h: the configuration reached from q along the tangent vector u h."""
    out = np.empty_like(q)
    integrate_configuration(q, np.asarray(u, dtype=float), float(h), out)
    return out


@njit(cache=True, fastmath=False)
def euler_step(q, v, a, dt):  # pragma: no cover - compiled
    """Explicit Euler on the manifold, in place: q <- q (+) v dt, then v <- v + a dt (eq. 1-2,
    the paper's ODE1)."""
    integrate_configuration(q, v, dt, q)
    for i in range(v.shape[0]):
        v[i] += a[i] * dt


def step(model: pin.Model, q: np.ndarray, v: np.ndarray, accel: Accel, dt: float,
         method: str = "euler", a0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Advance (q, v) by dt [s] with ``accel(q, v) -> zeta_dot``.

    Args:
        a0: The acceleration at (q, v) if the caller already has it (saves one evaluation).
    """
    k1 = accel(q, v) if a0 is None else a0
    if method == "euler":
        q1, v1 = np.array(q, dtype=float), np.array(v, dtype=float)
        euler_step(q1, v1, np.asarray(k1, dtype=float), float(dt))
        return q1, v1
    if method != "rk4":
        raise ValueError(f"unknown integration method '{method}'; expected one of {METHODS}")
    # Runge-Kutta-Munthe-Kaas: stages live in the tangent space at q. A stage at
    # q_i = integrate(q, u_i) moves with velocity v_i; its tangent-space rate is
    # dexp^-1 v_i = dIntegrate(q, u_i)^-1 v_i (the identity for the joints and at u_i = 0).
    def rate(u: np.ndarray, vi: np.ndarray) -> np.ndarray:
        return np.linalg.solve(pin.dIntegrate(model, q, u, pin.ARG1), vi)

    h = 0.5 * dt
    u1 = v  # dexp^-1 at u = 0 is the identity
    u2 = v * h
    v2 = v + h * k1
    k2 = accel(exp(q, u2), v2)
    r2 = rate(u2, v2)
    u3 = r2 * h
    v3 = v + h * k2
    k3 = accel(exp(q, u3), v3)
    r3 = rate(u3, v3)
    u4 = r3 * dt
    v4 = v + dt * k3
    k4 = accel(exp(q, u4), v4)
    r4 = rate(u4, v4)
    q_next = exp(q, (u1 + 2.0 * r2 + 2.0 * r3 + r4) * (dt / 6.0))
    return q_next, v + (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (dt / 6.0)
