"""Allocation: generalized forces tau_c = u_AGSTA -> actuator commands, saturated (section 5).

With L = diag(u_max) the actuator limits and B_s = B(theta) L (each column: the generalized force
of one actuator at full scale), the command is the damped least-squares solution

    u_cmd = L V diag(s / (s^2 + lambda^2)) U^T tau_c,   B_s = U S V^T,

with lambda = 0 while the smallest singular value s_min >= epsilon, so that for a square,
well-conditioned B it is exactly B^-1 tau_c, and the minimum-norm solution (in units of each
actuator's capacity) when B has more columns than rows. Near a configuration where the thrusters
cannot push in some direction (Eelume's roll authority comes from a 4 cm lever and can vanish
for some joint angles), lambda^2 = (1 - (s_min/epsilon)^2) lambda_max^2 keeps the commands
bounded: that direction is left to the vehicle's passive stability instead of being asked of
thrusters with millions of newtons. Then u = clip(u_cmd, -u_max, u_max) and the plant receives
tau = B u.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import njit, struct
from ..model.actuators import Actuators
from ..model.linalg import cholesky_solve, damped_svd_solve, gram_cholesky, lu_solve, smin_sq_lower_bound


@dataclass(frozen=True)
class AllocationRule:
    epsilon: float = 0.1  # [N or Nm at full scale] singular value below which damping starts
    lambda_max: float = 0.1


@struct
@dataclass(frozen=True)
class Allocation:
    """The allocation of one robot: its rule, B's structure, scratch and outputs.

    ``identity``: B = I (base actuation, joint torques) with every limit >= epsilon, so the
    damped solution is exactly u_cmd = tau_c; ``square``: the joint columns of
    B = [[B_1, 0], [B_2, I]] (:attr:`~uvms.model.actuators.Actuators.square_joints`), or -1.
    """

    eps: float
    lam_max: float
    identity: bool
    square: int
    Bs: np.ndarray  # scratch
    L: np.ndarray
    A: np.ndarray
    vec: np.ndarray
    B_ref: np.ndarray  # Weyl-tracked reference of B_s and its bound (model.linalg)
    sbound: np.ndarray
    u_cmd: np.ndarray  # (na,) commands before saturation
    u: np.ndarray  # (na,) after saturation
    tau: np.ndarray  # (nv,) tau = B u, the generalized forces applied

    @classmethod
    def build(cls, act: Actuators, rule: AllocationRule = AllocationRule()) -> Allocation:
        nv, na = act.B.shape
        identity = act.base_identity and bool(np.all(act.limits >= rule.epsilon))
        return cls(rule.epsilon, rule.lambda_max, identity, act.square_joints, np.zeros((nv, na)),
                   np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros(2 * nv), np.zeros((1, nv, na)),
                   np.full(1, -1.0), np.zeros(na), np.zeros(na), np.zeros(nv))


def allocate(B: np.ndarray, tau_c: np.ndarray, limits: np.ndarray, rule: AllocationRule = AllocationRule()
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u_cmd, u, tau) for generalized forces tau_c and a general B (every s_min bound
    evaluated exactly): the loop's compiled allocation on a fresh state."""
    B = np.ascontiguousarray(B, dtype=float)
    nv, na = B.shape
    al = Allocation(rule.epsilon, rule.lambda_max, False, -1, np.zeros((nv, na)), np.zeros((nv, nv)),
                    np.zeros((nv, nv)), np.zeros(2 * nv), np.zeros((1, nv, na)), np.full(1, -1.0),
                    np.zeros(na), np.zeros(na), np.zeros(nv))
    allocate_step(al.ref, B, np.asarray(tau_c, dtype=float), np.asarray(limits, dtype=float))
    return al.u_cmd.copy(), al.u.copy(), al.tau.copy()


@njit(cache=True, fastmath=False, inline="always")
def allocate_step(al, B, tau_c, limits):  # pragma: no cover - compiled
    """u_cmd, u and tau = B u for the generalized forces tau_c, into ``al``."""
    if al.identity:
        for i in range(tau_c.shape[0]):
            lim = limits[i]
            al.u_cmd[i] = tau_c[i]
            al.u[i] = min(max(tau_c[i], -lim), lim)
            al.tau[i] = al.u[i]
        return
    allocate_into(al, B, tau_c, limits)


@njit(cache=True, fastmath=False)
def allocate_into(al, B, tau_c, limits):  # pragma: no cover - compiled
    """u_cmd, u = clip(u_cmd) and tau = B u of :func:`allocate`, into the outputs of ``al``.

    As in :func:`uvms.control.priority.task_priority`: when s_min(B_s) >= eps is proven
    (B_s = B diag(limits); :func:`~uvms.model.linalg.smin_sq_lower_bound`, reference in ref[0],
    bound in sbound[0]), the undamped
    minimum-norm solution B_s^T (B_s B_s^T)^-1 tau_c is taken by a Cholesky solve; otherwise the
    damped SVD solution.

    ``n_square`` > 0 says B is square with the block form [[B_1, 0], [B_2, I]]: six thruster
    columns, then ``n_square`` joint-torque columns that are constant unit vectors (Eelume). Its
    undamped solution is B^-1 tau_c whatever the weights, so when Weyl's bound on the thruster
    columns (the only ones that move) proves s_min(B_s) >= eps, u_t = B_1^-1 tau_base by one
    6 x 6 solve and u_j = tau_joints - B_2 u_t: no Gram matrix, no Cholesky factor of size nv.
    Scratch: Bs (nv x na), L and A (nv x nv), vec (2 nv).
    Oracle: ``oracles.allocate`` (tests/test_control_allocation.py).
    """
    eps, lam_max, n_square, Bs, L, A, vec = al.eps, al.lam_max, al.square, al.Bs, al.L, al.A, al.vec
    ref, sbound, u_cmd, u, tau = al.B_ref, al.sbound, al.u_cmd, al.u, al.tau
    nv, na = B.shape
    x = vec[0:nv]
    y = vec[nv:2 * nv]
    done = False
    if n_square > 0 and sbound[0] > eps:
        nt = na - n_square
        d = 0.0
        for i in range(nv):
            si = 0.0
            for j in range(nt):
                e = B[i, j] * limits[j] - ref[0, i, j]
                si += e * e
            d += si
        if sbound[0] - np.sqrt(d) >= eps:
            for i in range(nt):
                for j in range(nt):
                    A[i, j] = B[i, j]
                y[i] = tau_c[i]
            if lu_solve(A, y, nt):
                for j in range(nt):
                    u_cmd[j] = y[j]
                for r in range(n_square):
                    s = tau_c[nt + r]
                    for j in range(nt):
                        s -= B[nt + r, j] * y[j]
                    u_cmd[nt + r] = s
                done = True
    if not done:
        for i in range(nv):
            for j in range(na):
                Bs[i, j] = B[i, j] * limits[j]
        if gram_cholesky(Bs, nv, na, L, A) and smin_sq_lower_bound(Bs, nv, na, L, x, ref, sbound, 0,
                                                                  eps) >= eps * eps:
            cholesky_solve(L, tau_c, y, nv)
            for j in range(na):
                s = 0.0
                for i in range(nv):
                    s += Bs[i, j] * y[i]
                u_cmd[j] = limits[j] * s
        else:
            U, s_, Vt = np.linalg.svd(Bs, full_matrices=False)
            d = damped_svd_solve(U, s_, Vt, tau_c, eps, lam_max)
            for j in range(na):  # a loop: numba's array-to-slice copy compiles a 2-s error message
                u_cmd[j] = limits[j] * d[j]
    for j in range(na):
        u[j] = min(max(u_cmd[j], -limits[j]), limits[j])
    for i in range(nv):
        s = 0.0
        for j in range(na):
            s += B[i, j] * u[j]
        tau[i] = s
