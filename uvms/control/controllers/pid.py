"""PID dynamic controller (Fossen 2011, sec. 12.2): a baseline to compare AGSTA against.

On the same tracking errors as AGSTA (xi_tilde of eq. 30 in the base frame, zeta - zeta_d),
per degree of freedom i:

    tau_c,i = -K_p,i xi_tilde_i - K_d,i (zeta_i - zeta_d,i) - K_i,i I_i,   I_dot_i = xi_tilde_i

the body-frame form of Fossen's PID (the configuration error is already in the base frame, so
no J(eta)^T appears). Anti-windup by conditional integration at the actuator limits: when the
generalized force applied in the last step (tau = B u, after the actuators saturated) fell short
of the command in direction i, I_i is frozen while integrating would drive the command further
that way (Astrom and Hagglund 2006, sec. 3.5). The test is on tau_c - tau, in the generalized
coordinates the integrator lives in, rather than on u_cmd - u: it also holds the integrator in a
direction the allocation damps near a singularity, which the actuators do not deliver either.
Optionally ``integral_limit`` bounds |K_i I| per degree of freedom [N, Nm].

YAML: ``{type: pid, K_p: .., K_i: .., K_d: .., integral_limit: ..}``, each one number for all
degrees of freedom or 6 + n numbers; K_p, K_d > 0, K_i >= 0.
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


@struct
@dataclass(frozen=True)
class PidState:
    K_p: np.ndarray
    K_i: np.ndarray
    K_d: np.ndarray
    limit: np.ndarray  # bound of |K_i I| [N, Nm] (inf: none)
    integral: np.ndarray  # I = int xi_tilde dt
    frozen: np.ndarray  # 1.0 where the integrator was held in this step (logged)


@njit(cache=True, fastmath=False)
def _control(p, sig, dt):  # pragma: no cover - compiled
    """Oracle: ``oracles.Pid`` (tests/test_control_controllers.py)."""
    e, v, zd, tau_c, tau = sig.xi_err, sig.v, sig.zeta_d, sig.tau_c, sig.tau
    for i in range(e.shape[0]):
        # the last step's command (still in tau_c) against what the actuators delivered
        short = tau_c[i] - tau[i]
        saturated = abs(short) > 1e-6 * (1.0 + abs(tau_c[i]))
        winding = saturated and (-p.K_i[i] * e[i]) * short > 0.0
        if winding:
            p.frozen[i] = 1.0
        else:
            p.frozen[i] = 0.0
            p.integral[i] += dt * e[i]
            if p.K_i[i] > 0.0:
                bound = p.limit[i] / p.K_i[i]
                p.integral[i] = min(max(p.integral[i], -bound), bound)
        tau_c[i] = -p.K_p[i] * e[i] - p.K_d[i] * (v[i] - zd[i]) - p.K_i[i] * p.integral[i]


control.register(PidState, _control)


def pd_transition(M_inv: np.ndarray, K_p: np.ndarray, K_d: np.ndarray, dt: float,
                  integrator: str) -> np.ndarray:
    """The one-step map of [xi_tilde; zeta_tilde] under tau = -K_p xi_tilde - K_d zeta_tilde
    held over the step, on zeta_dot = M^-1 tau. ``euler`` (the loop's ``euler_step``: q moves with
    the old velocity, then v): [[I, h I], [-h A_p, I - h A_d]]; ``rk4`` integrates the held
    acceleration exactly: [[I - h^2/2 A_p, h I - h^2/2 A_d], [-h A_p, I - h A_d]], with
    A_p = M^-1 K_p, A_d = M^-1 K_d."""
    n = K_p.size
    I, h = np.eye(n), dt
    A_p, A_d = M_inv * K_p, M_inv * K_d
    if integrator == "rk4":
        return np.block([[I - 0.5 * h * h * A_p, h * I - 0.5 * h * h * A_d], [-h * A_p, I - h * A_d]])
    return np.block([[I, h * I], [-h * A_p, I - h * A_d]])


@register_controller("pid")
class Pid(DynamicController):
    """PID on xi_tilde and zeta - zeta_d with conditional-integration anti-windup; logs
    ``integral`` (I) and ``frozen`` (1 where the integrator was held)."""

    schema = Schema("Controller pid", (
        CONTROLLER_TYPE,
        gain_key("K_p", "Proportional gain on xi_tilde (eq. 30 in the base frame; its attitude rows are "
                 "eps_tilde, about half the angle, so Nm per unit of eps); > 0.", "N/m, Nm, Nm/rad"),
        gain_key("K_d", "Derivative gain on zeta - zeta_d; > 0.", "N s/m, Nm s/rad"),
        gain_key("K_i", "Integral gain on the integral of xi_tilde; >= 0.", "N/(m s), Nm/s, Nm/(rad s)", 0.0),
        gain_key("integral_limit", "Bound of |K_i I| per degree of freedom.", "N, Nm", float("inf")),
    ), "Fossen's PID (2011, sec. 12.2) with conditional-integration anti-windup at the actuator "
       "limits (docs/control.md). Each gain: one number for every degree of freedom, or 6 + n.")

    def __init__(self, K_p: np.ndarray, K_i: np.ndarray, K_d: np.ndarray, limit: np.ndarray) -> None:
        n = K_p.size
        self.state = PidState(np.asarray(K_p, float), np.asarray(K_i, float), np.asarray(K_d, float),
                              np.asarray(limit, float), np.zeros(n), np.zeros(n))

    def signals(self) -> dict[str, np.ndarray]:
        return {"integral": self.state.integral, "frozen": self.state.frozen}

    def check(self, plant: SampledPlant, run: dict[str, np.ndarray] | None = None) -> list[str]:
        """The PD part sampled with the controller held over the step (:func:`pd_transition`):
        per degree of freedom on its effective inertia, then coupled through the whole M^-1; a
        spectral radius above 1 is an unstable sampled loop. The gains are fixed (``run`` is not
        needed); K_i and the plant's damping are left out."""
        s, dt, m_inv = self.state, plant.dt, plant.m_inv
        out = []
        for i, name in enumerate(plant.dof_names):
            one = pd_transition(m_inv[i:i + 1, None], s.K_p[i:i + 1], s.K_d[i:i + 1], dt, plant.integrator)
            radius = spectral_radius(one)
            if radius > 1.0:
                out.append(f"dof '{name}': K_p = {s.K_p[i]:.3g}, K_d = {s.K_d[i]:.3g} make the sampled loop "
                           f"unstable at dt = {dt:g} s ({plant.integrator}) on an effective inertia of "
                           f"{1.0 / m_inv[i]:.3g} (spectral radius {radius:.4f} > 1)")
        radius = spectral_radius(pd_transition(plant.M_inv, s.K_p, s.K_d, dt, plant.integrator))
        if not out and radius > 1.0:
            out.append(f"the coupled degrees of freedom: the sampled PD loop is unstable at dt = {dt:g} s "
                       f"({plant.integrator}) through the off-diagonal terms of M^-1 (spectral radius "
                       f"{radius:.4f} > 1)")
        return out

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> Pid:
        K_p = dof_vector(sec, "K_p", robot)
        K_d = dof_vector(sec, "K_d", robot)
        K_i = dof_vector(sec, "K_i", robot, 0.0, positive=False)
        limit = dof_vector(sec, "integral_limit", robot, np.inf)
        return cls(K_p, K_i, K_d, limit)
