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

from ..compiled import njit, python_field, struct
from ..model.linalg import damped_svd_solve, gram_cholesky, smin_sq_lower_bound
from .weights import JointLimitWeight, joint_limit_weights


@dataclass(frozen=True)
class DampingRule:
    """Parameters of the damped least-squares inverse."""

    epsilon: float = 1e-2  # singular-value threshold below which damping starts
    lambda_max: float = 5e-2  # maximum damping factor
    rank_tol: float = 1e-6  # singular values below this are treated as zero in N


@struct
@dataclass(frozen=True)
class TaskStack:
    """The stacked Jacobians and commands of a robot's tasks and the solver's state.

    The tasks' rows of J and c follow the stack order (:meth:`rows`); level i takes the rows
    ``bounds[i]:bounds[i + 1]``.
    """

    J: np.ndarray  # (rows, nv)
    c: np.ndarray  # (rows,)
    bounds: np.ndarray  # (levels + 1,) int64
    eps: float
    lam_max: float
    rank_tol: float
    weight: JointLimitWeight
    w: np.ndarray  # (nv,) diagonal of W
    zeta_d: np.ndarray  # (nv,) the solution
    vec: np.ndarray  # scratch of task_priority
    Qp: np.ndarray
    Js: np.ndarray
    Q: np.ndarray
    L: np.ndarray
    A: np.ndarray
    tp_ref: np.ndarray  # Weyl-tracked reference matrices and bounds (model.linalg)
    sbound: np.ndarray
    levels: list = python_field()

    @classmethod
    def build(cls, levels: list[list], nv: int, weight: JointLimitWeight,
              rule: DampingRule = DampingRule()) -> TaskStack:
        """For priority levels of tasks (each with a ``dim``)."""
        tasks = [t for level in levels for t in level]
        rows = int(sum(t.dim for t in tasks))
        nlev = len(levels)
        return cls(np.zeros((rows, nv)), np.zeros(rows),
                   np.cumsum([0] + [sum(t.dim for t in lv) for lv in levels]).astype(np.int64),
                   rule.epsilon, rule.lambda_max, rule.rank_tol, weight, np.ones(nv), np.zeros(nv),
                   np.zeros(3 * nv + rows), np.zeros((rows, nv)), np.zeros((rows, nv)), np.zeros((rows, nv)),
                   np.zeros((rows, rows)), np.zeros((rows, rows)), np.zeros((2 * nlev, rows, nv)),
                   np.full(2 * nlev, -1.0), levels)

    @classmethod
    def for_rows(cls, bounds, nv: int, rule: DampingRule = DampingRule()) -> TaskStack:
        """A stack of levels with the given row bounds and no tasks, for J, c and w given by the
        caller (then :meth:`solve_rows`)."""
        class Rows:  # a level's rows, as TaskStack.build reads a task
            def __init__(self, dim):
                self.dim = dim

        levels = [[Rows(int(b - a))] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        n = nv - 6
        return cls.build(levels, nv, JointLimitWeight(0, np.zeros(n), np.zeros(n), 1e-3, np.ones(6),
                                                      np.full(n, -1.0)), rule)

    def solve_rows(self) -> np.ndarray:
        """zeta_d of eq. (25) for the J, c and w set in this stack (no weights computed)."""
        task_priority(self.ref)
        return self.zeta_d

    @property
    def tasks(self) -> list:
        return [t for level in self.levels for t in level]

    def rows(self, task) -> slice:
        """The rows of ``task`` in J and c."""
        r0 = 0
        for t in self.tasks:
            if t is task:
                return slice(r0, r0 + t.dim)
            r0 += t.dim
        raise KeyError(task.name)

    def fill(self, kin, python_only: bool = False) -> None:
        """Every task's rows of J and c at the kinematics ``kin`` (with ``python_only``, the
        tasks without a compiled form: the compiled stage fills the others)."""
        r0 = 0
        for t in self.tasks:
            if not (python_only and t.compiled):
                t.fill_rows(kin, self.J[r0:r0 + t.dim], self.c[r0:r0 + t.dim])
            r0 += t.dim

    def solve(self, q: np.ndarray) -> np.ndarray:
        """zeta_d for the J and c filled in, at configuration q (for the weights)."""
        solve(self.ref, np.asarray(q, dtype=float))
        return self.zeta_d


@njit(cache=True, fastmath=False, inline="always")
def solve(st, q):  # pragma: no cover - compiled
    """The weights W(theta) and zeta_d of eq. (25) into ``st.zeta_d``."""
    joint_limit_weights(st.weight, q[7:], st.w)
    task_priority(st)


@njit(cache=True, fastmath=False)
def _orthonormal_rows(Js, L, Q, m, n):  # pragma: no cover - compiled
    """Q = L^-1 Js (leading m x n blocks): rows spanning the row space of Js, orthonormal since
    Js Js^T = L L^T."""
    for i in range(m):
        r = 1.0 / L[i, i]
        for k in range(n):
            s = Js[i, k]
            for j in range(i):
                s -= L[i, j] * Q[j, k]
            Q[i, k] = s * r


@njit(cache=True, fastmath=False)
def _project(Q, r, sih, sq, x):  # pragma: no cover - compiled
    """x <- N_W x = x - W^-1/2 Q^T Q W^1/2 x over the first r rows of Q (orthonormal)."""
    n = x.shape[0]
    for i in range(r):
        s = 0.0
        for k in range(n):
            s += Q[i, k] * sq[k] * x[k]
        for k in range(n):
            x[k] -= sih[k] * Q[i, k] * s


@njit(cache=True, fastmath=False)
def _rank_rows(s, Vt, rank_tol, Q):  # pragma: no cover - compiled
    """Copy the right singular vectors with s > rank_tol into the rows of Q; return their count."""
    r = 0
    for k in range(s.shape[0]):
        if s[k] > rank_tol:
            r += 1
    for i in range(r):
        for k in range(Vt.shape[1]):
            Q[i, k] = Vt[i, k]
    return r


@njit(cache=True, fastmath=False)
def task_priority(st):  # pragma: no cover - compiled
    """zeta_d of eq. (25) for the stacked level Jacobians ``st.J``, commands ``st.c`` and weights
    ``st.w`` of a :class:`TaskStack`, into ``st.zeta_d``.

    Level i occupies rows bounds[i]:bounds[i+1]. Same algebra as the SVD oracle of
    ``tests/oracles.py`` (see the module doc for the damping rule), arranged for speed. With
    J_s = J W^-1/2: when a lower bound of s_min(J_s)^2 (from the Cholesky factor L of
    J_s J_s^T) is at least eps^2, no damping applies and J_s has full row
    rank, so with the orthonormal rows Q = L^-1 J_s, J_s^+ c = Q^T L^-1 c and the null-space
    projector is I - Q^T Q exactly. Otherwise (near a singularity, or an augmented Jacobian of
    lower rank) the SVD gives both, Q being the right singular vectors with s > rank_tol. The
    projector is applied to each level's step, never formed.

    The s_min bounds come from :func:`~uvms.model.linalg.smin_sq_lower_bound`, with the reference
    matrices of level i in tp_ref[2 i] (its own rows) and tp_ref[2 i + 1] (the augmented stack of
    levels 0..i), and their bounds in sbound (state kept between steps; -1 forces an exact
    evaluation). Scratch (rows = J.shape[0]): vec (3 nv + rows); Qp, Js, Q (rows x nv); L, A
    (rows x rows).
    Oracle: ``oracles.task_priority`` (tests/test_control_priority.py).
    """
    J, c, bounds, w, zeta = st.J, st.c, st.bounds, st.w, st.zeta_d
    eps, lam_max, rank_tol = st.eps, st.lam_max, st.rank_tol
    vec, Qp, Js, Q, L, A, ref, sbound = st.vec, st.Qp, st.Js, st.Q, st.L, st.A, st.tp_ref, st.sbound
    rows, nv = J.shape
    sih = vec[0:nv]
    sq = vec[nv:2 * nv]
    step = vec[2 * nv:3 * nv]
    x = vec[3 * nv:3 * nv + rows]
    for k in range(nv):
        sq[k] = np.sqrt(w[k])
        sih[k] = 1.0 / sq[k]
        zeta[k] = 0.0
    rp = 0  # Qp[:rp]: orthonormal rows of the levels above (weighted coordinates)
    nlev = bounds.shape[0] - 1
    for i in range(nlev):
        a, b = bounds[i], bounds[i + 1]
        m = b - a
        for r in range(m):
            for k in range(nv):
                Js[r, k] = J[a + r, k] * sih[k]
        rq = m
        if gram_cholesky(Js, m, nv, L, A) and smin_sq_lower_bound(Js, m, nv, L, x, ref, sbound, 2 * i,
                                                                 eps) >= eps * eps:
            _orthonormal_rows(Js, L, Q, m, nv)
            for r in range(m):  # x = L^-1 c
                s = c[a + r]
                for j in range(r):
                    s -= L[r, j] * x[j]
                x[r] = s / L[r, r]
            for k in range(nv):
                s = 0.0
                for r in range(m):
                    s += Q[r, k] * x[r]
                step[k] = s * sih[k]
        else:
            U, s_, Vt = np.linalg.svd(np.ascontiguousarray(Js[:m]), full_matrices=False)
            d = damped_svd_solve(U, s_, Vt, c[a:b], eps, lam_max)
            for k in range(nv):  # a loop: numba's array-to-slice copy compiles a 2-s error message
                step[k] = d[k] * sih[k]
            rq = _rank_rows(s_, Vt, rank_tol, Q)
        if i > 0:
            _project(Qp, rp, sih, sq, step)
        for k in range(nv):
            zeta[k] += step[k]
        if i < nlev - 1:
            if i == 0:
                for r in range(rq):
                    for k in range(nv):
                        Qp[r, k] = Q[r, k]
                rp = rq
            else:  # the augmented Jacobian of levels 0..i (this level's buffers are free now)
                for r in range(b):
                    for k in range(nv):
                        Js[r, k] = J[r, k] * sih[k]
                if gram_cholesky(Js, b, nv, L, A) and smin_sq_lower_bound(
                        Js, b, nv, L, x, ref, sbound, 2 * i + 1, eps) >= eps * eps:
                    _orthonormal_rows(Js, L, Qp, b, nv)
                    rp = b
                else:
                    _, s_, Vt = np.linalg.svd(np.ascontiguousarray(Js[:b]), full_matrices=False)
                    rp = _rank_rows(s_, Vt, rank_tol, Qp)
