"""The paper's cooperation scheme: operation point P and virtual line L, eq. (3)-(9).

    P = (p_e^a + p_e^b) / 2,    L = p_e^a - p_e^b                      (eq. 3-4)
    rho = [P; L],  rho_dot = J_PL [p_dot^a; p_dot^b],  J_PL = [[I/2, I/2], [I, -I]]  (eq. 5-7)

The scheme turns the smoothed rho_d, rho_d_dot (a third-order reference model on the set-points
of P and L, :mod:`uvms.control.references`) into each robot's end-effector linear velocity
command with feedback on the P and L errors,

    [p_dot^a; p_dot^b]_cmd = J_PL^-1 (rho_d_dot + K_rho (rho_d - rho)),  K_rho = diag(K_P, K_L),
    J_PL^-1 = [[I, I/2], [I, -I/2]],

and the end-effector position references p_d^a = P_d + L_d/2, p_d^b = P_d - L_d/2. The robots'
task-priority controllers track these through their end-effector task (eq. 9): the references
are state-dependent (they use both robots' actual end-effector positions), which couples the
robots.

Note: with K_P = K_L = k I the map J_PL^-1 K_rho J_PL equals k I, so each robot then only feels its
own error and the robots decouple; the kinematic coupling of section 3 needs K_P != K_L.

YAML: ``type: operation_point_virtual_line``, ``robots: [a, b]``, ``gain_P``, ``gain_L`` [1/s],
``line_direction`` (L_d points along it), ``reference_model`` and ``schedule`` entries
``{t, P: [..], L_length: ..}`` (a missing P or L_length keeps the previous one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...compiled import njit, struct
from ...config import Section
from ...schema import Computed, Key, Schema
from ..references import (
    Schedule,
    VectorReference,
    vector_reference_step,
)
from .base import (
    GAIN_P,
    KEPT,
    CooperationScheme,
    advance,
    check_robots,
    read_rho_reference,
    references,
    register_cooperation,
    schedule_key,
    scheme_keys,
)


@struct
@dataclass(frozen=True)
class VirtualLineState:
    p_a: np.ndarray  # end-effector positions of robots a and b (the robots' own arrays)
    p_b: np.ndarray
    pd_a: np.ndarray  # their end-effector tasks' p_d, v_d (written here)
    vd_a: np.ndarray
    pd_b: np.ndarray
    vd_b: np.ndarray
    K: np.ndarray  # (6,) diag(K_P, K_L) [1/s]
    rho: VectorReference  # rho_d = [P_d; L_d]
    P: np.ndarray  # (3,) actual P and L (logged)
    L: np.ndarray


@njit(cache=True, fastmath=False)
def _references(s):  # pragma: no cover - compiled
    """Eq. (3)-(9): both robots' end-effector references from rho_d and the actual P, L.
    Oracle: ``oracles.virtual_line_references`` (tests/test_control_cooperation.py)."""
    x, xd = s.rho.out, s.rho.xd
    for i in range(3):
        P = 0.5 * (s.p_a[i] + s.p_b[i])
        L = s.p_a[i] - s.p_b[i]
        s.P[i], s.L[i] = P, L
        wp = xd[i] + s.K[i] * (x[i] - P)
        wl = xd[3 + i] + s.K[3 + i] * (x[3 + i] - L)
        # J_PL^-1 = [[I, I/2], [I, -I/2]]
        s.vd_a[i] = wp + 0.5 * wl
        s.vd_b[i] = wp - 0.5 * wl
    for i in range(3):
        s.pd_a[i] = x[i] + 0.5 * x[3 + i]
        s.pd_b[i] = x[i] - 0.5 * x[3 + i]


@njit(cache=True, fastmath=False)
def _advance(s, dt):  # pragma: no cover - compiled
    vector_reference_step(s.rho, dt)


references.register(VirtualLineState, _references)
advance.register(VirtualLineState, _advance)


@register_cooperation("operation_point_virtual_line")
class OperationPointVirtualLine(CooperationScheme):
    """Eq. (3)-(9) for two robots ``a`` (first, p_e^P in the paper) and ``b``."""

    schema = Schema("Cooperation operation_point_virtual_line", scheme_keys(
        "Two robot names: P = (p_a + p_b) / 2, L = p_a - p_b (eq. 3-4).") + (
        GAIN_P,
        Key("gain_L", "number or numbers", "Feedback gain on the virtual line's error (eq. 9); >= 0.",
            "1/s", size="3"),
        Key("line_direction", "numbers", "The direction of L_d in NED (normalised; non-zero).", "",
            size="3"),
        schedule_key("operation_point_virtual_line", "Set-points of P and of the length of L over time.",
                     Key("L_length", "number", "|L_d|, along line_direction; >= 0.", "m", Computed(KEPT))),
    ), "The paper's scheme (eq. 3-9) for two robots.")

    def __init__(self, robots: list[str], gain_P: np.ndarray, gain_L: np.ndarray,
                 rho: VectorReference) -> None:
        super().__init__(robots)
        self.gain_P, self.gain_L, self.rho = np.asarray(gain_P, float), np.asarray(gain_L, float), rho
        self._P, self._L = np.zeros(3), np.zeros(3)

    def attach(self, ee_pos: list[np.ndarray], targets: list[tuple[np.ndarray, np.ndarray]]) -> None:
        (pd_a, vd_a), (pd_b, vd_b) = targets
        self.state = VirtualLineState(ee_pos[0], ee_pos[1], pd_a, vd_a, pd_b, vd_b,
                                      np.concatenate((self.gain_P, self.gain_L)), self.rho, self._P, self._L)

    def schedules(self) -> list[Schedule]:
        return [self.rho.schedule]

    def signals(self) -> dict[str, np.ndarray]:
        r = self.rho
        return {"P": self._P, "L": self._L, "P_d": r.out[:3], "L_d": r.out[3:],
                "P_set": r.setpoint[:3], "L_set": r.setpoint[3:]}

    @classmethod
    def from_yaml(cls, sec: Section, tasks: dict) -> OperationPointVirtualLine:
        names = sec.list("robots")
        if len(names) != 2 or names[0] == names[1]:
            raise sec.fail("robots", f"expected two different robot names, found {names}")
        robots = check_robots(sec, names, tasks)
        gain_P = sec.vector("gain_P", 3, broadcast=True, min=0.0)
        gain_L = sec.vector("gain_L", 3, broadcast=True, min=0.0)
        d = sec.vector("line_direction", 3)
        if np.linalg.norm(d) < 1e-9:
            raise sec.fail("line_direction", "expected a non-zero vector")
        d = d / np.linalg.norm(d)
        def length(s: Section, previous: float | None) -> float:
            if previous is None:
                return s.number("L_length", min=0.0)
            return s.number("L_length", previous, min=0.0)

        rho = read_rho_reference(sec, length, lambda P, Ln: np.concatenate((P, Ln * d)))
        return cls(robots, gain_P, gain_L, rho)
