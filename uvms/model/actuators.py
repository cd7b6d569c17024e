"""The actuators of a UVMS and its thrust configuration matrix B(theta): tau = B(theta) u.

Columns of B, in this order: six unit columns for ``base_actuation`` (an idealised vehicle
actuated in all six base directions, B = I there), one per thruster (the generalized force of
a unit thrust along its axis at its position, which depends on the joint angles when the
thruster sits on an arm or snake link), and one unit column per joint (its motor torque).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..compiled import njit, python_field, struct
from .tree import force_to_parent

BASE_ACTUATOR_NAMES = tuple(f"base {n}" for n in ("X", "Y", "Z", "K", "M", "N"))


def joint_mask(names) -> np.ndarray:
    """True for the actuators that are joint motors (named "joint NAME"), by their names (which
    is what a results folder keeps)."""
    return np.array([n.startswith("joint ") for n in names], dtype=bool)


@struct
@dataclass(frozen=True)
class Actuators:
    """Actuators of one robot and the buffer of B(theta) (one per simulated robot).

    Attributes:
        th_body: body index of each thruster; th_wrench: its unit wrench [axis; p x axis] in
            that body's frame at its origin.
        col0: first thruster column (6 with base actuation, else 0).
        limits: per actuator, the maximum force [N] or torque [Nm].
        B: nv x n_actuators, refreshed by :func:`thrust_matrix`; the constant columns are set.
        names: per actuator ("base X", a thruster's name, "joint NAME").
    """

    th_body: np.ndarray  # (nt,) int64
    th_wrench: np.ndarray  # (nt, 6)
    col0: int
    limits: np.ndarray  # (na,)
    B: np.ndarray  # (nv, na)
    f: np.ndarray  # (12,) scratch
    names: tuple = python_field()
    n_thrusters: int = python_field(default=0)

    @classmethod
    def build(cls, model: pin.Model, thrusters, base_actuation, joint_names: list[str],
              joint_effort: np.ndarray) -> Actuators:
        """From the description's thrusters (link, position, axis, max force), base actuation
        (six limits or None) and the joints' efforts."""
        names, limits, body, wrench = [], [], [], []
        if base_actuation is not None:
            names += list(BASE_ACTUATOR_NAMES)
            limits += list(base_actuation)
        for t in thrusters:
            f = model.frames[model.getFrameId(t.link, pin.BODY)]
            p, a = f.placement.act(t.position), f.placement.rotation @ t.axis
            body.append(f.parentJoint - 1)
            wrench.append(np.concatenate((a, np.cross(p, a))))
            names.append(t.name)
            limits.append(t.max_force)
        for j, name in enumerate(joint_names):
            names.append(f"joint {name}")
            limits.append(joint_effort[j])
        nv, na, nj = model.nv, len(names), len(joint_names)
        B = np.zeros((nv, na))
        if base_actuation is not None:
            B[:6, :6] = np.eye(6)
        B[6:, na - nj:] = np.eye(nj)
        return cls(np.array(body, dtype=np.int64), np.array(wrench, dtype=float).reshape(-1, 6),
                   6 if base_actuation is not None else 0, np.array(limits, dtype=float), B, np.zeros(12),
                   tuple(names), len(thrusters))

    def copy(self) -> Actuators:
        """The same actuators with a B buffer and limits of their own (a fault changes a
        simulated plant's limits, not the robot's)."""
        return Actuators(self.th_body, self.th_wrench, self.col0, self.limits.copy(), self.B.copy(),
                         np.zeros(12), self.names, self.n_thrusters)

    @property
    def n_actuators(self) -> int:
        return self.limits.size

    @property
    def is_joint(self) -> np.ndarray:
        """True for the joint-torque columns."""
        return joint_mask(self.names)

    @property
    def base_identity(self) -> bool:
        """B = I: base actuation and joint torques, no thrusters."""
        return self.n_thrusters == 0 and self.col0 == 6

    @property
    def square_joints(self) -> int:
        """Number of joint columns if B = [[B_1, 0], [B_2, I]] (six thrusters, then the joint
        torques, no base actuation: square, and solvable by one 6 x 6 solve), else -1."""
        nj = self.B.shape[0] - 6
        return nj if self.col0 == 0 and self.n_thrusters == 6 and nj > 0 else -1


@njit(cache=True, fastmath=False)
def thrust_matrix(act, kin):  # pragma: no cover - compiled
    """The thruster columns of B(theta) at the placements of ``kin``: column k is J_body(k)^T w_k
    for the unit wrench w_k, by the backward pass of the Newton-Euler recursion from the
    thruster's body (no Jacobian is formed). Oracle: ``oracles.thrust_matrix`` (the world-frame
    point Jacobian at each thruster, transposed onto its axis)."""
    # every field read once, every array indexed in place: a field read or a view in the loop
    # costs a reference-count pair each time
    tree, B, f, th_body, th_wrench, col0 = kin.tree, act.B, act.f, act.th_body, act.th_wrench, act.col0
    parent, idx_v, S, R_parent, p_parent = tree.parent, tree.idx_v, tree.S, kin.R_parent, kin.p_parent
    nv = B.shape[0]
    for t in range(th_body.shape[0]):
        c = col0 + t
        for k in range(nv):
            B[k, c] = 0.0
        for a in range(6):
            f[a] = th_wrench[t, a]
        j = th_body[t]
        while j > 0:
            B[idx_v[j], c] = (S[j, 0] * f[0] + S[j, 1] * f[1] + S[j, 2] * f[2]
                              + S[j, 3] * f[3] + S[j, 4] * f[4] + S[j, 5] * f[5])
            f[0], f[1], f[2], f[3], f[4], f[5] = force_to_parent(R_parent, p_parent, j, f[0], f[1], f[2],
                                                                 f[3], f[4], f[5])
            j = parent[j]
        for a in range(6):
            B[a, c] = f[a]


@dataclass(frozen=True)
class Fault:
    """From ``time`` [s] on, actuator ``index`` delivers at most ``fraction`` of its limit."""

    index: int
    time: float
    fraction: float


def fault_schedule(limits: np.ndarray, faults: list[Fault]) -> tuple[list[float], list[np.ndarray]]:
    """The actuator limits over time under ``faults``: (times from 0, the limits from each on)."""
    times = sorted({0.0} | {f.time for f in faults})
    values = []
    for t in times:
        lim = limits.copy()
        for f in faults:
            if f.time <= t:
                lim[f.index] = min(lim[f.index], limits[f.index] * f.fraction)
        values.append(lim)
    return times, values
