"""Singularity-robust task-priority inverse kinematics, eq. (12), (13) and (25).

For priority levels k = 1..K with Jacobians J_k and commanded task velocities
c_k = x_dot_k,d + K_k x_tilde_k (eq. 13), the velocity reference is (Chiaverini 1997; generalised
to any number of levels with augmented null spaces as in Antonelli 2009):

    zeta_d = J_1^+ c_1 + N_1 J_2^+ c_2 + N_12 J_3^+ c_3 + ...,
    N_1..k = I - (J_1..k)^+ (J_1..k),   J_1..k = [J_1; ...; J_k]  (the augmented Jacobian),

with every pseudoinverse weighted by W (eq. 25): J_W^+ = W^-1 J^T (J W^-1 J^T)^-1.

Regularisation rule (stated, because it decides behaviour near singularities): with
J_s = J W^-1/2 = U S V^T and s_min its smallest singular value, the task inverse is the damped
J_W^+ = W^-1/2 V diag(s / (s^2 + lambda^2)) U^T with lambda^2 = 0 when s_min >= eps and
lambda^2 = (1 - (s_min/eps)^2) lambda_max^2 below (Nakamura-Hanafusa / Maciejewski); it is bounded
by 1/(2 lambda) per direction. The null-space projector is the exact projector
N_W = I - W^-1/2 V_r V_r^T W^1/2 over the singular directions with s > rank_tol, so it is idempotent
and J N_W = 0 whatever the damping: a lower level never disturbs a higher one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels
from .kinematics import Kinematics
from .tasks import JointLimitWeight, Task, TaskReference


@dataclass(frozen=True)
class DampingRule:
    """Parameters of the damped least-squares inverse."""

    epsilon: float = 1e-2  # singular-value threshold below which damping starts
    lambda_max: float = 5e-2  # maximum damping factor
    rank_tol: float = 1e-6  # singular values below this are treated as zero in N


def weighted_pinv(J: np.ndarray, w: np.ndarray, rule: DampingRule = DampingRule(),
                  projector: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Damped weighted pseudoinverse and the exact weighted null-space projector, one SVD.

    Args:
        J: m x n Jacobian.
        w: n diagonal weights (W = diag(w) > 0).
        projector: also return N_W (else None).

    Returns:
        (J_W^+ (n x m), N_W (n x n) or None).
    """
    s_inv_half = 1.0 / np.sqrt(w)
    U, s, Vt = np.linalg.svd(J * s_inv_half, full_matrices=False)
    s_min = s[-1] if s.size else 0.0
    if s_min < rule.epsilon:
        lam2 = (1.0 - (s_min / rule.epsilon) ** 2) * rule.lambda_max**2
        inv = s / (s * s + lam2)
    else:
        inv = 1.0 / s
    J_pinv = (s_inv_half[:, None] * Vt.T) @ (inv[:, None] * U.T)
    if not projector:
        return J_pinv, None
    Vr = Vt[s > rule.rank_tol]
    N = np.eye(J.shape[1]) - (s_inv_half[:, None] * Vr.T) @ (Vr * np.sqrt(w))
    return J_pinv, N


class TaskPrioritySolver:
    """zeta_d from a stack of priority levels, each a list of tasks (concatenated)."""

    def __init__(self, levels: list[list[Task]], weight: JointLimitWeight | None = None,
                 rule: DampingRule = DampingRule()) -> None:
        self.levels = levels
        self.weight = weight
        self.rule = rule
        self._J = None  # stacked work buffers, sized at the first solve

    @property
    def tasks(self) -> list[Task]:
        return [t for level in self.levels for t in level]

    def weights(self, k: Kinematics) -> np.ndarray:
        if self.weight is None:
            return np.ones(k.robot.nv)
        return self.weight.weights(k.q[7:])

    def _stack(self, k: Kinematics, refs: dict[str, TaskReference]):
        """All levels' Jacobians and commands stacked (rows of level i: bounds[i]:bounds[i+1])."""
        if self._J is None:
            dims = [t.dim for level in self.levels for t in level]
            self._J = np.zeros((sum(dims), k.robot.nv))
            self._c = np.zeros(sum(dims))
            self._bounds = np.cumsum([0] + [sum(t.dim for t in level) for level in self.levels])
            self._rows = np.cumsum([0] + dims)
        i = 0
        for level in self.levels:
            for t in level:
                a, b = self._rows[i], self._rows[i + 1]
                t.fill(k, refs[t.name], self._J[a:b], self._c[a:b])
                i += 1
        return self._J, self._c, self._bounds

    def solve(self, k: Kinematics, refs: dict[str, TaskReference]) -> np.ndarray:
        """zeta_d (nv) of eq. (25) for the references of every task, keyed by task name."""
        J, c, bounds = self._stack(k, refs)
        r = self.rule
        return kernels.task_priority(J, c, bounds, self.weights(k), r.epsilon, r.lambda_max, r.rank_tol)

    def solve_reference(self, k: Kinematics, refs: dict[str, TaskReference]) -> np.ndarray:
        """The same zeta_d with numpy (the compiled kernel is tested against this)."""
        J_all, c_all, bounds = self._stack(k, refs)
        return task_priority_reference(J_all, c_all, bounds, self.weights(k), self.rule)


def task_priority_reference(J: np.ndarray, c: np.ndarray, bounds: np.ndarray, w: np.ndarray,
                            rule: DampingRule) -> np.ndarray:
    """zeta_d of eq. (25) in numpy, SVD by SVD: the reference :func:`uvms.kernels.task_priority`
    is tested against. Level i occupies rows bounds[i]:bounds[i+1] of the stacked J and c."""
    zeta = np.zeros(J.shape[1])
    N = None
    last = len(bounds) - 2
    for i in range(len(bounds) - 1):
        a, b = bounds[i], bounds[i + 1]
        J_pinv, N_own = weighted_pinv(J[a:b], w, rule, projector=(i == 0 and i < last))
        step = J_pinv @ c[a:b]
        zeta += step if N is None else N @ step
        if i < last:
            N = N_own if i == 0 else weighted_pinv(J[:b], w, rule)[1]
    return zeta
