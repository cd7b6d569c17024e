"""The kinematic tree of a free-flyer UVMS and the recursions over it (Featherstone, ch. 5-6).

The sums of eq. (2) (sum_i J_i^T (I_i + M_A,i) J_i of the rigid body and its added mass,
sum_i J_i^T f_i of the rigid-body bias, hydrodynamic and thruster wrenches) run over the tree by
the composite-rigid-body and Newton-Euler recursions, as in Pinocchio's ``crba`` and ``rnea``,
O(bodies x depth) instead of O(bodies x dofs^2), and no body Jacobian is formed. Frames:
``kin.R_parent[i]``, ``kin.p_parent[i]`` place body i in its parent (Pinocchio's ``liMi``;
:func:`uvms.model.kinematics.body_kinematics` computes them); body quantities (velocities,
wrenches, inertias) are in the body's frame at its origin. The spatial transforms between a body
and its parent are unrolled in scalars (:func:`force_to_parent`, :func:`add_inertia_to_parent`);
each names the function of ``tests/oracles.py`` that computes the same thing with numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..compiled import njit, struct
from .linalg import add_row6, cross3, sandwich3


@struct
@dataclass(frozen=True)
class Tree:
    """The body tree as the compiled recursions read it.

    Body i is Pinocchio's joint i + 1 (body 0 the free-flyer base). Per body: ``parent`` (body
    index; 0 for body 0 too), ``kind`` (1 revolute, 2 prismatic), ``S`` (motion subspace
    [linear; angular] in the body frame), ``R_placement``, ``p_placement`` (the constant
    placement of its joint in the parent, Pinocchio's ``jointPlacements``) and ``idx_q``,
    ``idx_v`` (index of its joint in q and in zeta, Pinocchio's ``idx_q``, ``idx_v``);
    ``support[i, k]``: dof k moves body i.
    Parents precede children, as in Pinocchio, which the backward passes rely on.
    """

    parent: np.ndarray  # (nb,) int64
    kind: np.ndarray  # (nb,) int64
    S: np.ndarray  # (nb, 6)
    R_placement: np.ndarray  # (nb, 3, 3)
    p_placement: np.ndarray  # (nb, 3)
    idx_q: np.ndarray  # (nb,) int64
    idx_v: np.ndarray  # (nb,) int64
    support: np.ndarray  # (nb, nv) bool

    @property
    def n_bodies(self) -> int:
        return int(self.parent.size)


def kinematic_tree(model: pin.Model) -> Tree:
    """The :class:`Tree` of a free-flyer model whose other joints have one degree of freedom."""
    nb = model.njoints - 1
    parent, kind = np.zeros(nb, dtype=np.int64), np.zeros(nb, dtype=np.int64)
    S, R_placement, p_placement = np.zeros((nb, 6)), np.zeros((nb, 3, 3)), np.zeros((nb, 3))
    idx_q, idx_v = np.zeros(nb, dtype=np.int64), np.zeros(nb, dtype=np.int64)
    support = np.zeros((nb, model.nv), dtype=np.bool_)
    d0 = model.createData()
    pin.computeJointJacobians(model, d0, pin.neutral(model))
    for j in range(1, model.njoints):
        for a in model.supports[j]:
            if a > 0:
                jm = model.joints[a]
                support[j - 1, jm.idx_v:jm.idx_v + jm.nv] = True
        if j == 1:
            continue
        jm = model.joints[j]
        i = j - 1
        parent[i] = model.parents[j] - 1
        S[i] = pin.getJointJacobian(model, d0, j, pin.LOCAL)[:, jm.idx_v]
        kind[i] = 1 if np.linalg.norm(S[i, 3:]) > 0.5 else 2
        R_placement[i] = model.jointPlacements[j].rotation
        p_placement[i] = model.jointPlacements[j].translation
        idx_q[i], idx_v[i] = jm.idx_q, jm.idx_v
    return Tree(parent, kind, S, R_placement, p_placement, idx_q, idx_v, support)


@njit(cache=True, fastmath=False, inline="always")
def force_to_parent(R, p, i, f0, f1, f2, f3, f4, f5):  # pragma: no cover - compiled
    """X_i^T f: the wrench f = [force; moment] on body i, in its frame at its origin, expressed
    in its parent's frame at the parent's origin, as six scalars; (R[i], p[i]) is the body's
    placement in the parent (X_i, the motion transform parent -> body, is [[R^T, -R^T S(p)],
    [0, R^T]]), so X_i^T f = [R f_lin; R f_ang + p x (R f_lin)]. Oracle:
    ``oracles.force_to_parent`` (``motion_transform(R[i], p[i]).T @ f``).

    R, p (every body's) indexed in place and the function inlined, f and the result in scalars:
    a view R[i], p[i] or f = F[i], and a call that numba checks for an error, each cost the
    caller a reference-count pair per body (:func:`uvms.model.linalg.matvec6`).
    """
    g0 = R[i, 0, 0] * f0 + R[i, 0, 1] * f1 + R[i, 0, 2] * f2
    g1 = R[i, 1, 0] * f0 + R[i, 1, 1] * f1 + R[i, 1, 2] * f2
    g2 = R[i, 2, 0] * f0 + R[i, 2, 1] * f1 + R[i, 2, 2] * f2
    c0, c1, c2 = cross3(p[i, 0], p[i, 1], p[i, 2], g0, g1, g2)
    return (g0, g1, g2, R[i, 0, 0] * f3 + R[i, 0, 1] * f4 + R[i, 0, 2] * f5 + c0,
            R[i, 1, 0] * f3 + R[i, 1, 1] * f4 + R[i, 1, 2] * f5 + c1,
            R[i, 2, 0] * f3 + R[i, 2, 1] * f4 + R[i, 2, 2] * f5 + c2)


@njit(cache=True, fastmath=False, inline="always")
def add_inertia_to_parent(R, p, Ic, i, pa):  # pragma: no cover - compiled
    """Ic[pa] += X_i^T Ic[i] X_i: body i's symmetric 6 x 6 (added) inertia Ic[i], in its frame at
    its origin, expressed in the frame of body pa (its parent) at that body's origin ((R[i],
    p[i]) and X_i as in :func:`force_to_parent`, indexed in place and inlined as it is). Oracle:
    ``oracles.inertia_to_parent`` (``X.T @ I @ X`` with ``X = motion_transform(R[i], p[i])``).

    With the rotated blocks [[A, B], [B^T, C]] = diag(R, R) I diag(R^T, R^T) and P = S(p):
    X^T I X = [[A, E^T], [E, P B + C - E P]], E = P A + B^T. All in scalars (no scratch array,
    which the compiler would have to assume aliased); upper triangles are formed and mirrored, so
    ``Ic[pa]`` stays exactly symmetric.
    """
    a00, a01, a02, _, a11, a12, _, _, a22 = sandwich3(R, i, Ic[i, 0, 0], Ic[i, 0, 1], Ic[i, 0, 2],
                                                       Ic[i, 1, 0], Ic[i, 1, 1], Ic[i, 1, 2],
                                                       Ic[i, 2, 0], Ic[i, 2, 1], Ic[i, 2, 2])
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = sandwich3(R, i, Ic[i, 0, 3], Ic[i, 0, 4], Ic[i, 0, 5],
                                                            Ic[i, 1, 3], Ic[i, 1, 4], Ic[i, 1, 5],
                                                            Ic[i, 2, 3], Ic[i, 2, 4], Ic[i, 2, 5])
    c00, c01, c02, _, c11, c12, _, _, c22 = sandwich3(R, i, Ic[i, 3, 3], Ic[i, 3, 4], Ic[i, 3, 5],
                                                       Ic[i, 4, 3], Ic[i, 4, 4], Ic[i, 4, 5],
                                                       Ic[i, 5, 3], Ic[i, 5, 4], Ic[i, 5, 5])
    px, py, pz = p[i, 0], p[i, 1], p[i, 2]
    # E = P A + B^T (column k of P A is p x A[:, k]; A symmetric)
    u0, u1, u2 = cross3(px, py, pz, a00, a01, a02)
    v0, v1, v2 = cross3(px, py, pz, a01, a11, a12)
    w0, w1, w2 = cross3(px, py, pz, a02, a12, a22)
    e00, e01, e02 = u0 + b00, v0 + b10, w0 + b20
    e10, e11, e12 = u1 + b01, v1 + b11, w1 + b21
    e20, e21, e22 = u2 + b02, v2 + b12, w2 + b22
    # P B (column k is p x B[:, k]) and E P (row k is E[k, :] x p)
    pb00, pb10, pb20 = cross3(px, py, pz, b00, b10, b20)
    pb01, pb11, pb21 = cross3(px, py, pz, b01, b11, b21)
    pb02, pb12, pb22 = cross3(px, py, pz, b02, b12, b22)
    ep00, ep01, ep02 = cross3(e00, e01, e02, px, py, pz)
    _, ep11, ep12 = cross3(e10, e11, e12, px, py, pz)
    _, _, ep22 = cross3(e20, e21, e22, px, py, pz)
    Ic[pa, 0, 0] += a00
    Ic[pa, 0, 1] += a01
    Ic[pa, 0, 2] += a02
    Ic[pa, 1, 1] += a11
    Ic[pa, 1, 2] += a12
    Ic[pa, 2, 2] += a22
    Ic[pa, 0, 3] += e00
    Ic[pa, 0, 4] += e10
    Ic[pa, 0, 5] += e20
    Ic[pa, 1, 3] += e01
    Ic[pa, 1, 4] += e11
    Ic[pa, 1, 5] += e21
    Ic[pa, 2, 3] += e02
    Ic[pa, 2, 4] += e12
    Ic[pa, 2, 5] += e22
    Ic[pa, 3, 3] += pb00 + c00 - ep00
    Ic[pa, 3, 4] += pb01 + c01 - ep01
    Ic[pa, 3, 5] += pb02 + c02 - ep02
    Ic[pa, 4, 4] += pb11 + c11 - ep11
    Ic[pa, 4, 5] += pb12 + c12 - ep12
    Ic[pa, 5, 5] += pb22 + c22 - ep22
    for a in range(6):
        for c in range(a + 1, 6):
            Ic[pa, c, a] = Ic[pa, a, c]


@njit(cache=True, fastmath=False, inline="always")
def generalized_forces(tree, kin, F, h):  # pragma: no cover - compiled
    """h += sum_i J_i^T F[i] for body wrenches F[i] (body frames, at the origins), by the backward
    pass of the recursive Newton-Euler algorithm: each body's wrench is projected on its joint
    axis and handed to its parent (placements of ``kin``). O(bodies) instead of O(bodies x
    dofs); F is consumed. Checked against sum_i J_i^T F[i] with Pinocchio's LOCAL joint
    Jacobians (tests/test_tree_kernels.py)."""
    parent, idx_v, S, R_parent, p_parent = tree.parent, tree.idx_v, tree.S, kin.R_parent, kin.p_parent
    for i in range(parent.shape[0] - 1, 0, -1):
        # F[i] in scalars, every array indexed in place: a view per body costs a reference-count pair
        f0, f1, f2, f3, f4, f5 = F[i, 0], F[i, 1], F[i, 2], F[i, 3], F[i, 4], F[i, 5]
        h[idx_v[i]] += (S[i, 0] * f0 + S[i, 1] * f1 + S[i, 2] * f2
                        + S[i, 3] * f3 + S[i, 4] * f4 + S[i, 5] * f5)
        g0, g1, g2, g3, g4, g5 = force_to_parent(R_parent, p_parent, i, f0, f1, f2, f3, f4, f5)
        add_row6(F, parent[i], g0, g1, g2, g3, g4, g5)
    for a in range(6):
        h[a] += F[0, a]


@njit(cache=True, fastmath=False, inline="always")
def composite_inertia_matrix(tree, kin, I, M, I_composite, f):  # pragma: no cover - compiled
    """M += sum_i J_i^T I_i J_i for symmetric 6 x 6 body inertias I_i (body frames, at the
    origins), by the composite-rigid-body algorithm (Featherstone, ch. 6; Pinocchio's ``crba``),
    which holds for any symmetric body inertia and so for rigid body plus added mass:

        Ic_i = I_i + sum over children c of X_c^T Ic_c X_c,
        M[k(i), k(j)] = S_j^T X^T ... Ic_i S_i for j = i and each ancestor j of i,

    the free-flyer base taking the 6 x 6 block Ic_0. O(bodies x depth) instead of O(bodies x
    dofs^2), and no body Jacobian is formed (placements of ``kin``). Scratch: I_composite (nb x
    6 x 6, the Ic_i), f (6). Checked against sum_i J_i^T I_i J_i with Pinocchio's LOCAL joint
    Jacobians and, on the rigid inertias, against Pinocchio's ``crba``
    (tests/test_tree_kernels.py).
    """
    parent, idx_v, S, R_parent, p_parent = tree.parent, tree.idx_v, tree.S, kin.R_parent, kin.p_parent
    nb = parent.shape[0]
    for i in range(nb):
        for a in range(6):
            for b in range(6):
                I_composite[i, a, b] = I[i, a, b]
    for i in range(nb - 1, 0, -1):
        # every array indexed in place (Ic_i, S_i, the placements): a view per body costs a
        # reference-count pair
        k = idx_v[i]
        for a in range(6):
            f[a] = (I_composite[i, a, 0] * S[i, 0] + I_composite[i, a, 1] * S[i, 1]
                    + I_composite[i, a, 2] * S[i, 2] + I_composite[i, a, 3] * S[i, 3]
                    + I_composite[i, a, 4] * S[i, 4] + I_composite[i, a, 5] * S[i, 5])
        M[k, k] += (S[i, 0] * f[0] + S[i, 1] * f[1] + S[i, 2] * f[2] + S[i, 3] * f[3] + S[i, 4] * f[4]
                    + S[i, 5] * f[5])
        j = i
        while True:
            f[0], f[1], f[2], f[3], f[4], f[5] = force_to_parent(R_parent, p_parent, j, f[0], f[1], f[2],
                                                                 f[3], f[4], f[5])
            j = parent[j]
            if j == 0:
                for a in range(6):
                    M[a, k] += f[a]
                    M[k, a] += f[a]
                break
            val = (S[j, 0] * f[0] + S[j, 1] * f[1] + S[j, 2] * f[2]
                   + S[j, 3] * f[3] + S[j, 4] * f[4] + S[j, 5] * f[5])
            M[idx_v[j], k] += val
            M[k, idx_v[j]] += val
        add_inertia_to_parent(R_parent, p_parent, I_composite, i, parent[i])
    for a in range(6):
        for b in range(6):
            M[a, b] += I_composite[0, a, b]
