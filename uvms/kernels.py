"""Compiled per-link arithmetic of the dynamics (numba), one call per step.

Pinocchio does the rigid-body work; what is ours (the added mass, Kirchhoff, damping and
buoyancy terms of every link, and B(theta)) is a few hundred flops per link that numpy would
spread over dozens of small calls, each costing more than the arithmetic. These kernels do the
same algebra as the numpy reference implementation in :meth:`uvms.robot.Robot.dynamics_from_data`
with ``separate=True`` (a test checks they agree to round-off), in one compiled call.

Frames: ``Rw[i]``, ``pw[i]`` place body i in the world and ``Rl[i]``, ``pl[i]`` in its parent;
body quantities (velocities, wrenches, inertias) are in the body's frame at its origin. The sums
over bodies (sum_i J_i^T M_A,i J_i and sum_i J_i^T f_i, B(theta)) run over the tree by the
composite-rigid-body and Newton-Euler recursions, O(bodies x depth), as Pinocchio does for the
rigid part; no body Jacobian is formed. ``Jw`` is Pinocchio's WORLD Jacobian (spatial velocity
at the world origin, [v_o; omega]), read for the end effector.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False)
def _cross(a0, a1, a2, b0, b1, b2):  # pragma: no cover - compiled
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, fastmath=False)
def _matvec6(A, x0, x1, x2, x3, x4, x5):  # pragma: no cover - compiled
    """A x for a 6 x 6 A and x given as scalars (each sum left to right, as a loop would add)."""
    return (A[0, 0] * x0 + A[0, 1] * x1 + A[0, 2] * x2 + A[0, 3] * x3 + A[0, 4] * x4 + A[0, 5] * x5,
            A[1, 0] * x0 + A[1, 1] * x1 + A[1, 2] * x2 + A[1, 3] * x3 + A[1, 4] * x4 + A[1, 5] * x5,
            A[2, 0] * x0 + A[2, 1] * x1 + A[2, 2] * x2 + A[2, 3] * x3 + A[2, 4] * x4 + A[2, 5] * x5,
            A[3, 0] * x0 + A[3, 1] * x1 + A[3, 2] * x2 + A[3, 3] * x3 + A[3, 4] * x4 + A[3, 5] * x5,
            A[4, 0] * x0 + A[4, 1] * x1 + A[4, 2] * x2 + A[4, 3] * x3 + A[4, 4] * x4 + A[4, 5] * x5,
            A[5, 0] * x0 + A[5, 1] * x1 + A[5, 2] * x2 + A[5, 3] * x3 + A[5, 4] * x4 + A[5, 5] * x5)


@njit(cache=True, fastmath=False)
def _force_to_parent(R, p, f, g):  # pragma: no cover - compiled
    """g = X^T f: the wrench f = [force; moment] on a body, in its frame at its origin, expressed
    in its parent's frame at the parent's origin; (R, p) is the body's placement in the parent
    (X, the motion transform parent -> body, is [[R^T, -R^T S(p)], [0, R^T]]). g may be f."""
    f0, f1, f2, f3, f4, f5 = f[0], f[1], f[2], f[3], f[4], f[5]
    g0 = R[0, 0] * f0 + R[0, 1] * f1 + R[0, 2] * f2
    g1 = R[1, 0] * f0 + R[1, 1] * f1 + R[1, 2] * f2
    g2 = R[2, 0] * f0 + R[2, 1] * f1 + R[2, 2] * f2
    c0, c1, c2 = _cross(p[0], p[1], p[2], g0, g1, g2)
    g[3] = R[0, 0] * f3 + R[0, 1] * f4 + R[0, 2] * f5 + c0
    g[4] = R[1, 0] * f3 + R[1, 1] * f4 + R[1, 2] * f5 + c1
    g[5] = R[2, 0] * f3 + R[2, 1] * f4 + R[2, 2] * f5 + c2
    g[0], g[1], g[2] = g0, g1, g2


@njit(cache=True, fastmath=False)
def _mat3_mul(R, b00, b01, b02, b10, b11, b12, b20, b21, b22):  # pragma: no cover - compiled
    """R B for a 3 x 3 array R and B given as 9 scalars (row-major), returned as 9 scalars."""
    return (R[0, 0] * b00 + R[0, 1] * b10 + R[0, 2] * b20,
            R[0, 0] * b01 + R[0, 1] * b11 + R[0, 2] * b21,
            R[0, 0] * b02 + R[0, 1] * b12 + R[0, 2] * b22,
            R[1, 0] * b00 + R[1, 1] * b10 + R[1, 2] * b20,
            R[1, 0] * b01 + R[1, 1] * b11 + R[1, 2] * b21,
            R[1, 0] * b02 + R[1, 1] * b12 + R[1, 2] * b22,
            R[2, 0] * b00 + R[2, 1] * b10 + R[2, 2] * b20,
            R[2, 0] * b01 + R[2, 1] * b11 + R[2, 2] * b21,
            R[2, 0] * b02 + R[2, 1] * b12 + R[2, 2] * b22)


@njit(cache=True, fastmath=False)
def _sandwich(R, m00, m01, m02, m10, m11, m12, m20, m21, m22):  # pragma: no cover - compiled
    """R M R^T of a 3 x 3 block given as 9 scalars (row-major), returned as 9 scalars."""
    t00 = m00 * R[0, 0] + m01 * R[0, 1] + m02 * R[0, 2]
    t01 = m00 * R[1, 0] + m01 * R[1, 1] + m02 * R[1, 2]
    t02 = m00 * R[2, 0] + m01 * R[2, 1] + m02 * R[2, 2]
    t10 = m10 * R[0, 0] + m11 * R[0, 1] + m12 * R[0, 2]
    t11 = m10 * R[1, 0] + m11 * R[1, 1] + m12 * R[1, 2]
    t12 = m10 * R[2, 0] + m11 * R[2, 1] + m12 * R[2, 2]
    t20 = m20 * R[0, 0] + m21 * R[0, 1] + m22 * R[0, 2]
    t21 = m20 * R[1, 0] + m21 * R[1, 1] + m22 * R[1, 2]
    t22 = m20 * R[2, 0] + m21 * R[2, 1] + m22 * R[2, 2]
    return _mat3_mul(R, t00, t01, t02, t10, t11, t12, t20, t21, t22)


@njit(cache=True, fastmath=False)
def _add_inertia_to_parent(R, p, I, out):  # pragma: no cover - compiled
    """out += X^T I X: a body's symmetric 6 x 6 (added) inertia I, in its frame at its origin,
    expressed in its parent's frame at the parent's origin ((R, p), X as in _force_to_parent).

    With the rotated blocks [[A, B], [B^T, C]] = diag(R, R) I diag(R^T, R^T) and P = S(p):
    X^T I X = [[A, E^T], [E, P B + C - E P]], E = P A + B^T. All in scalars (no scratch array,
    which the compiler would have to assume aliased); upper triangles are formed and mirrored, so
    ``out`` stays exactly symmetric.
    """
    a00, a01, a02, _, a11, a12, _, _, a22 = _sandwich(R, I[0, 0], I[0, 1], I[0, 2], I[1, 0], I[1, 1],
                                                       I[1, 2], I[2, 0], I[2, 1], I[2, 2])
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = _sandwich(R, I[0, 3], I[0, 4], I[0, 5], I[1, 3], I[1, 4],
                                                            I[1, 5], I[2, 3], I[2, 4], I[2, 5])
    c00, c01, c02, _, c11, c12, _, _, c22 = _sandwich(R, I[3, 3], I[3, 4], I[3, 5], I[4, 3], I[4, 4],
                                                       I[4, 5], I[5, 3], I[5, 4], I[5, 5])
    px, py, pz = p[0], p[1], p[2]
    # E = P A + B^T (column k of P A is p x A[:, k]; A symmetric)
    u0, u1, u2 = _cross(px, py, pz, a00, a01, a02)
    v0, v1, v2 = _cross(px, py, pz, a01, a11, a12)
    w0, w1, w2 = _cross(px, py, pz, a02, a12, a22)
    e00, e01, e02 = u0 + b00, v0 + b10, w0 + b20
    e10, e11, e12 = u1 + b01, v1 + b11, w1 + b21
    e20, e21, e22 = u2 + b02, v2 + b12, w2 + b22
    # P B (column k is p x B[:, k]) and E P (row k is E[k, :] x p)
    pb00, pb10, pb20 = _cross(px, py, pz, b00, b10, b20)
    pb01, pb11, pb21 = _cross(px, py, pz, b01, b11, b21)
    pb02, pb12, pb22 = _cross(px, py, pz, b02, b12, b22)
    ep00, ep01, ep02 = _cross(e00, e01, e02, px, py, pz)
    _, ep11, ep12 = _cross(e10, e11, e12, px, py, pz)
    _, _, ep22 = _cross(e20, e21, e22, px, py, pz)
    out[0, 0] += a00
    out[0, 1] += a01
    out[0, 2] += a02
    out[1, 1] += a11
    out[1, 2] += a12
    out[2, 2] += a22
    out[0, 3] += e00
    out[0, 4] += e10
    out[0, 5] += e20
    out[1, 3] += e01
    out[1, 4] += e11
    out[1, 5] += e21
    out[2, 3] += e02
    out[2, 4] += e12
    out[2, 5] += e22
    out[3, 3] += pb00 + c00 - ep00
    out[3, 4] += pb01 + c01 - ep01
    out[3, 5] += pb02 + c02 - ep02
    out[4, 4] += pb11 + c11 - ep11
    out[4, 5] += pb12 + c12 - ep12
    out[5, 5] += pb22 + c22 - ep22
    for a in range(6):
        for c in range(a + 1, 6):
            out[c, a] = out[a, c]


@njit(cache=True, fastmath=False)
def generalized_forces(parent, iv, S, Rl, pl, F, h):  # pragma: no cover - compiled
    """h += sum_i J_i^T F[i] for body wrenches F[i] (body frames, at the origins), by the backward
    pass of the recursive Newton-Euler algorithm: each body's wrench is projected on its joint
    axis and handed to its parent. O(bodies) instead of O(bodies x dofs); F is consumed."""
    for i in range(parent.shape[0] - 1, 0, -1):
        f = F[i]
        h[iv[i]] += (S[i, 0] * f[0] + S[i, 1] * f[1] + S[i, 2] * f[2]
                     + S[i, 3] * f[3] + S[i, 4] * f[4] + S[i, 5] * f[5])
        _force_to_parent(Rl[i], pl[i], f, f)
        pa = parent[i]
        for a in range(6):
            F[pa, a] += f[a]
    for a in range(6):
        h[a] += F[0, a]


@njit(cache=True, fastmath=False)
def composite_inertia_matrix(parent, iv, S, Rl, pl, I, has_I, M, Ic, f):  # pragma: no cover
    """M += sum_i J_i^T I_i J_i for symmetric 6 x 6 body inertias I_i (body frames, at the
    origins; body i only if ``has_I[i]``), by the composite-rigid-body algorithm (Featherstone,
    ch. 6), which holds for any symmetric body inertia and so for added mass:

        Ic_i = I_i + sum over children c of X_c^T Ic_c X_c,
        M[k(i), k(j)] = S_j^T X^T ... Ic_i S_i for j = i and each ancestor j of i,

    the free-flyer base taking the 6 x 6 block Ic_0. O(bodies x depth) instead of O(bodies x
    dofs^2), and no body Jacobian is formed. Scratch: Ic (nb x 6 x 6), f (6).
    """
    nb = parent.shape[0]
    for i in range(nb):
        for a in range(6):
            for b in range(6):
                Ic[i, a, b] = I[i, a, b] if has_I[i] else 0.0
    for i in range(nb - 1, 0, -1):
        C, s, k = Ic[i], S[i], iv[i]
        for a in range(6):
            f[a] = (C[a, 0] * s[0] + C[a, 1] * s[1] + C[a, 2] * s[2]
                    + C[a, 3] * s[3] + C[a, 4] * s[4] + C[a, 5] * s[5])
        M[k, k] += s[0] * f[0] + s[1] * f[1] + s[2] * f[2] + s[3] * f[3] + s[4] * f[4] + s[5] * f[5]
        j = i
        while True:
            _force_to_parent(Rl[j], pl[j], f, f)
            j = parent[j]
            if j == 0:
                for a in range(6):
                    M[a, k] += f[a]
                    M[k, a] += f[a]
                break
            sj = S[j]
            val = (sj[0] * f[0] + sj[1] * f[1] + sj[2] * f[2]
                   + sj[3] * f[3] + sj[4] * f[4] + sj[5] * f[5])
            M[iv[j], k] += val
            M[k, iv[j]] += val
        _add_inertia_to_parent(Rl[i], pl[i], C, Ic[parent[i]])
    for a in range(6):
        for b in range(6):
            M[a, b] += Ic[0, a, b]


@njit(cache=True, fastmath=False)
def hydro_terms(parent, iv, S, Rl, pl, Rw, A0, V, vc, ac, MA, has_MA, h_body, X, DL, dq, up, cb,
                s_link, s_x, s_cy, s_cz, M, h):  # pragma: no cover - compiled
    """:func:`hydro_terms_into` with its own scratch."""
    nb = parent.shape[0]
    nl = h_body.shape[0]
    hydro_terms_into(parent, iv, S, Rl, pl, Rw, A0, V, vc, ac, MA, has_MA, h_body, X, DL, dq, up, cb,
                     s_link, s_x, s_cy, s_cz, M, h, np.empty((nb, 6)), np.empty((nb, 6)),
                     np.empty((nb, 6, 6)), np.empty((nl, 6)), np.empty((nl, 6)), np.empty(12))


@njit(cache=True, fastmath=False)
def hydro_terms_into(parent, iv, S, Rl, pl, Rw, A0, V, vc, ac, MA, has_MA, h_body, X, DL, dq, up, cb,
                     s_link, s_x, s_cy, s_cz, M, h, Vr, F, Ic, Vh, fh,
                     v12):  # pragma: no cover - compiled
    """Add sum_i J_i^T M_A,i J_i to ``M`` and the generalized hydro forces to ``h``.

    ``h`` receives sum_i J_i^T (f_cor,i + f_dmp,i - f_buo,i) (see uvms.robot for each term).
    Both sums run over the body tree (parent, iv, S and the placements Rl, pl of
    :func:`body_kinematics`) by the recursions Pinocchio uses for the rigid bodies:
    :func:`composite_inertia_matrix` and :func:`generalized_forces`, so no body Jacobian is formed.
    Scratch: Vr, F (nb x 6), Ic (nb x 6 x 6), Vh, fh (n_links x 6), v12 (>= 6).
    """
    nb = parent.shape[0]
    nl = h_body.shape[0]
    for i in range(nb):
        R = Rw[i]
        # current in the body frame and its rate: [R^T vdot_c - omega x R^T v_c; 0]
        cx = R[0, 0] * vc[0] + R[1, 0] * vc[1] + R[2, 0] * vc[2]
        cy = R[0, 1] * vc[0] + R[1, 1] * vc[1] + R[2, 1] * vc[2]
        cz = R[0, 2] * vc[0] + R[1, 2] * vc[1] + R[2, 2] * vc[2]
        vx, vy, vz = V[i, 0] - cx, V[i, 1] - cy, V[i, 2] - cz
        rx, ry, rz = V[i, 3], V[i, 4], V[i, 5]
        Vr[i, 0], Vr[i, 1], Vr[i, 2], Vr[i, 3], Vr[i, 4], Vr[i, 5] = vx, vy, vz, rx, ry, rz
        if not has_MA[i]:
            for a in range(6):
                F[i, a] = 0.0
            continue
        ox, oy, oz = _cross(rx, ry, rz, cx, cy, cz)
        g0 = A0[i, 0] - (R[0, 0] * ac[0] + R[1, 0] * ac[1] + R[2, 0] * ac[2] - ox)
        g1 = A0[i, 1] - (R[0, 1] * ac[0] + R[1, 1] * ac[1] + R[2, 1] * ac[2] - oy)
        g2 = A0[i, 2] - (R[0, 2] * ac[0] + R[1, 2] * ac[1] + R[2, 2] * ac[2] - oz)
        Mi = MA[i]
        # added mass: M_A (Jdot zeta - current acceleration) + the Kirchhoff bias of M_A nu_r
        t0, t1, t2, t3, t4, t5 = _matvec6(Mi, g0, g1, g2, A0[i, 3], A0[i, 4], A0[i, 5])
        h0, h1, h2, h3, h4, h5 = _matvec6(Mi, vx, vy, vz, rx, ry, rz)
        a0, a1, a2 = _cross(rx, ry, rz, h0, h1, h2)
        b0, b1, b2 = _cross(vx, vy, vz, h0, h1, h2)
        c0, c1, c2 = _cross(rx, ry, rz, h3, h4, h5)
        F[i, 0] = t0 + a0
        F[i, 1] = t1 + a1
        F[i, 2] = t2 + a2
        F[i, 3] = t3 + (b0 + c0)
        F[i, 4] = t4 + (b1 + c1)
        F[i, 5] = t5 + (b2 + c2)
    composite_inertia_matrix(parent, iv, S, Rl, pl, MA, has_MA, M, Ic, v12)
    for l in range(nl):
        j = h_body[l]
        Xl, Dl = X[l], DL[l]
        u0, u1, u2, u3, u4, u5 = _matvec6(Xl, Vr[j, 0], Vr[j, 1], Vr[j, 2], Vr[j, 3], Vr[j, 4], Vr[j, 5])
        Vh[l, 0], Vh[l, 1], Vh[l, 2], Vh[l, 3], Vh[l, 4], Vh[l, 5] = u0, u1, u2, u3, u4, u5
        for a in range(6):
            fh[l, a] = (dq[l, a] * Vh[l, a] * abs(Vh[l, a]) + Dl[a, 0] * u0 + Dl[a, 1] * u1 + Dl[a, 2] * u2
                        + Dl[a, 3] * u3 + Dl[a, 4] * u4 + Dl[a, 5] * u5)
    # cross-flow strips; a link's strips are consecutive, so their sums are kept in scalars and
    # written once per link (a read-modify-write of fh per strip would chain them through memory)
    ns = s_link.shape[0]
    s = 0
    while s < ns:
        l = s_link[s]
        v1, v2, v4, v5 = Vh[l, 1], Vh[l, 2], Vh[l, 4], Vh[l, 5]
        sy, sz, sm, sn = 0.0, 0.0, 0.0, 0.0
        while s < ns and s_link[s] == l:
            x = s_x[s]
            vy = v1 + x * v5
            vz = v2 - x * v4
            fy = s_cy[s] * vy * abs(vy)  # resistance (LHS sense): + c v|v|
            fz = s_cz[s] * vz * abs(vz)
            sy += fy
            sz += fz
            sm -= x * fz
            sn += x * fy
            s += 1
        fh[l, 1] += sy
        fh[l, 2] += sz
        fh[l, 4] += sm
        fh[l, 5] += sn
    for l in range(nl):
        j = h_body[l]
        Xl = X[l]
        f0, f1, f2, f3, f4, f5 = fh[l, 0], fh[l, 1], fh[l, 2], fh[l, 3], fh[l, 4], fh[l, 5]
        for a in range(6):
            F[j, a] += (Xl[0, a] * f0 + Xl[1, a] * f1 + Xl[2, a] * f2 + Xl[3, a] * f3 + Xl[4, a] * f4
                        + Xl[5, a] * f5)
        # buoyancy rho g V upward at the centre of buoyancy: minus its force on the body
        R = Rw[j]
        fx, fy, fz = R[2, 0] * up[l], R[2, 1] * up[l], R[2, 2] * up[l]
        mx, my, mz = _cross(cb[l, 0], cb[l, 1], cb[l, 2], fx, fy, fz)
        F[j, 0] -= fx
        F[j, 1] -= fy
        F[j, 2] -= fz
        F[j, 3] -= mx
        F[j, 4] -= my
        F[j, 5] -= mz
    generalized_forces(parent, iv, S, Rl, pl, F, h)


@njit(cache=True, fastmath=False)
def thrust_columns(parent, iv, S, Rl, pl, th_body, th_wrench, B, col0, f):  # pragma: no cover
    """B[:, col0 + k] = J_body(k)^T w_k for every thruster k (unit wrench w_k in the body frame),
    by the backward pass of :func:`generalized_forces` from the thruster's body. f (6) is scratch."""
    nv = B.shape[0]
    for t in range(th_body.shape[0]):
        c = col0 + t
        for k in range(nv):
            B[k, c] = 0.0
        for a in range(6):
            f[a] = th_wrench[t, a]
        j = th_body[t]
        while j > 0:
            B[iv[j], c] = (S[j, 0] * f[0] + S[j, 1] * f[1] + S[j, 2] * f[2]
                           + S[j, 3] * f[3] + S[j, 4] * f[4] + S[j, 5] * f[5])
            _force_to_parent(Rl[j], pl[j], f, f)
            j = parent[j]
        for a in range(6):
            B[a, c] = f[a]


@njit(cache=True, fastmath=False)
def _cholesky(A, L, n):  # pragma: no cover - compiled
    """Lower Cholesky factor of the SPD matrix A[:n, :n] into L[:n, :n]; False if A is not
    positive definite. (Sizes are arguments, so buffers can be larger: a view costs more than
    the arithmetic here.)"""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:  # also catches NaN
            return False
        d = np.sqrt(s)
        L[j, j] = d
        r = 1.0 / d  # one division per column: a division costs several multiplications
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t * r
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True, fastmath=False)
def _cholesky_solve(L, b, x, n):  # pragma: no cover - compiled
    """x[:n] with L L^T x = b over the leading n x n block (x may be b)."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True, fastmath=False)
def _lambda_min_lower_bound(L, x, n):  # pragma: no cover - compiled
    """A lower bound of the smallest eigenvalue of A = L L^T: 1 / trace(A^-1) = 1 / |L^-1|_F^2.

    trace(A^-1) = sum 1/lambda_i lies between 1/lambda_min and m/lambda_min, so the bound is
    within a factor m of lambda_min (L: the leading n x n block). ``x`` (size >= n) is scratch for
    one column of L^-1.
    """
    tr = 0.0
    for j in range(n):
        xj = 1.0 / L[j, j]
        x[j] = xj
        tr += xj * xj
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * x[k]
            x[i] = s / L[i, i]
            tr += x[i] * x[i]
    return 1.0 / tr


@njit(cache=True, fastmath=False)
def _gram_cholesky(Js, m, n, L, A):  # pragma: no cover - compiled
    """Cholesky factor of Js Js^T (Js: the leading m x n block) into L; False if not positive
    definite. A (>= m x m) is scratch."""
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += Js[i, k] * Js[j, k]
            A[i, j] = s
            A[j, i] = s
    return _cholesky(A, L, m)


@njit(cache=True, fastmath=False)
def _distance(X, Y, idx, m, n):  # pragma: no cover - compiled
    """Frobenius norm of X - Y[idx] over the leading m x n block (one accumulator per row, so the
    sums run side by side)."""
    total = 0.0
    for i in range(m):
        s = 0.0
        for k in range(n):
            d = X[i, k] - Y[idx, i, k]
            s += d * d
        total += s
    return np.sqrt(total)


@njit(cache=True, fastmath=False)
def _smin_sq_lower_bound(Js, m, n, L, x, ref, sbound, idx, eps):  # pragma: no cover - compiled
    """A lower bound of s_min(Js)^2 (Js: the leading m x n block, L its Gram Cholesky factor).

    Weyl's inequality s_min(J) >= s_min(J_ref) - |J - J_ref|_F gives it for the price of one
    distance when ``sbound[idx]``, a lower bound of s_min(J_ref) for the matrix kept in
    ``ref[idx]``, proves s_min(Js) >= eps. Otherwise the exact 1/trace((Js Js^T)^-1) is evaluated
    and Js becomes the new reference. Either way the bound is a proven one, so the caller's choice
    between the undamped solve and the SVD is the one an SVD of Js would make; only the work
    changes (at 1 kHz, Js moves by about 1e-3 per step, so most steps need the distance only).
    ``sbound[idx] < 0`` forces the exact evaluation.
    """
    if sbound[idx] > eps:
        lb = sbound[idx] - _distance(Js, ref, idx, m, n)
        if lb >= eps:
            return lb * lb
    lam = _lambda_min_lower_bound(L, x, m)
    sbound[idx] = np.sqrt(lam)
    for i in range(m):
        for k in range(n):
            ref[idx, i, k] = Js[i, k]
    return lam


@njit(cache=True, fastmath=False)
def _damped_svd_solve(U, s, Vt, b, eps, lam_max):  # pragma: no cover - compiled
    """V diag(s / (s^2 + lambda^2)) U^T b, the damped least-squares solution from an SVD, with the
    damping rule of uvms.solver (lambda = 0 for s_min >= eps)."""
    y = U.T @ b
    s_min = s[-1]
    if s_min < eps:
        lam2 = (1.0 - (s_min / eps) ** 2) * lam_max * lam_max
        for k in range(s.shape[0]):
            y[k] *= s[k] / (s[k] * s[k] + lam2)
    else:
        for k in range(s.shape[0]):
            y[k] *= 1.0 / s[k]
    return Vt.T @ y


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
def task_priority(J, c, bounds, w, eps, lam_max, rank_tol):  # pragma: no cover - compiled
    """zeta_d of eq. (25); :func:`task_priority_into` with its own scratch (and no reference
    Jacobians: every s_min bound is evaluated exactly)."""
    rows, nv = J.shape
    zeta = np.empty(nv)
    nchk = 2 * (bounds.shape[0] - 1)
    task_priority_into(J, c, bounds, w, eps, lam_max, rank_tol, np.empty(3 * nv + rows),
                       np.empty((rows, nv)), np.empty((rows, nv)), np.empty((rows, nv)),
                       np.empty((rows, rows)), np.empty((rows, rows)), np.empty((nchk, rows, nv)),
                       np.full(nchk, -1.0), zeta)
    return zeta


@njit(cache=True, fastmath=False)
def task_priority_into(J, c, bounds, w, eps, lam_max, rank_tol, vec, Qp, Js, Q, L, A, ref, sbound,
                       zeta):  # pragma: no cover - compiled
    """zeta_d of eq. (25) for stacked level Jacobians ``J`` and commands ``c``, into ``zeta``.

    Level i occupies rows bounds[i]:bounds[i+1]. Same algebra as
    :meth:`uvms.solver.TaskPrioritySolver.solve_reference` (see there for the damping rule),
    arranged for speed. With J_s = J W^-1/2: when a lower bound of s_min(J_s)^2 (from the
    Cholesky factor L of J_s J_s^T) is at least eps^2, no damping applies and J_s has full row
    rank, so with the orthonormal rows Q = L^-1 J_s, J_s^+ c = Q^T L^-1 c and the null-space
    projector is I - Q^T Q exactly. Otherwise (near a singularity, or an augmented Jacobian of
    lower rank) the SVD gives both, Q being the right singular vectors with s > rank_tol. The
    projector is applied to each level's step, never formed.

    The s_min bounds come from :func:`_smin_sq_lower_bound`, with the reference matrices of
    level i in ref[2 i] (its own rows) and ref[2 i + 1] (the augmented stack of levels 0..i), and
    their bounds in sbound (state kept between steps; -1 forces an exact evaluation).

    Scratch (rows = J.shape[0]): vec (3 nv + rows); Qp, Js, Q (rows x nv); L, A (rows x rows).
    """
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
        if _gram_cholesky(Js, m, nv, L, A) and _smin_sq_lower_bound(Js, m, nv, L, x, ref, sbound, 2 * i,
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
            step[:] = _damped_svd_solve(U, s_, Vt, c[a:b], eps, lam_max) * sih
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
                if _gram_cholesky(Js, b, nv, L, A) and _smin_sq_lower_bound(
                        Js, b, nv, L, x, ref, sbound, 2 * i + 1, eps) >= eps * eps:
                    _orthonormal_rows(Js, L, Qp, b, nv)
                    rp = b
                else:
                    _, s_, Vt = np.linalg.svd(np.ascontiguousarray(Js[:b]), full_matrices=False)
                    rp = _rank_rows(s_, Vt, rank_tol, Qp)


@njit(cache=True, fastmath=False)
def allocate(B, tau_c, limits, eps, lam_max):  # pragma: no cover - compiled
    """(u_cmd, u, tau) of :func:`uvms.allocation.allocate`: :func:`allocate_into` with its own
    outputs and scratch (general B, every s_min bound evaluated exactly)."""
    nv, na = B.shape
    u_cmd, u, tau = np.empty(na), np.empty(na), np.empty(nv)
    allocate_into(B, tau_c, limits, eps, lam_max, -1, np.empty((nv, na)), np.empty((nv, nv)),
                  np.empty((nv, nv)), np.empty(2 * nv), np.empty((1, nv, na)), np.full(1, -1.0),
                  u_cmd, u, tau)
    return u_cmd, u, tau


@njit(cache=True, fastmath=False)
def _lu_solve(A, b, n):  # pragma: no cover - compiled
    """b[:n] <- A[:n, :n]^-1 b by Gaussian elimination with partial pivoting (A is overwritten);
    False on a zero pivot."""
    for j in range(n):
        p, amax = j, abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > amax:
                p, amax = i, abs(A[i, j])
        if not amax > 0.0:
            return False
        if p != j:
            for k in range(j, n):
                A[j, k], A[p, k] = A[p, k], A[j, k]
            b[j], b[p] = b[p], b[j]
        inv = 1.0 / A[j, j]
        for i in range(j + 1, n):
            f = A[i, j] * inv
            for k in range(j + 1, n):
                A[i, k] -= f * A[j, k]
            b[i] -= f * b[j]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    return True


@njit(cache=True, fastmath=False)
def allocate_into(B, tau_c, limits, eps, lam_max, n_square, Bs, L, A, vec, ref, sbound, u_cmd, u,
                  tau):  # pragma: no cover - compiled
    """u_cmd, u = clip(u_cmd) and tau = B u of :func:`uvms.allocation.allocate`, into the outputs.

    As in :func:`task_priority_into`: when s_min(B_s) >= eps is proven (B_s = B diag(limits);
    :func:`_smin_sq_lower_bound`, reference in ref[0], bound in sbound[0]), the undamped
    minimum-norm solution B_s^T (B_s B_s^T)^-1 tau_c is taken by a Cholesky solve; otherwise the
    damped SVD solution.

    ``n_square`` > 0 says B is square with the block form [[B_1, 0], [B_2, I]]: six thruster
    columns, then ``n_square`` joint-torque columns that are constant unit vectors (Eelume). Its
    undamped solution is B^-1 tau_c whatever the weights, so when Weyl's bound on the thruster
    columns (the only ones that move) proves s_min(B_s) >= eps, u_t = B_1^-1 tau_base by one
    6 x 6 solve and u_j = tau_joints - B_2 u_t: no Gram matrix, no Cholesky factor of size nv.
    Scratch: Bs (nv x na), L and A (nv x nv), vec (2 nv).
    """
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
            if _lu_solve(A, y, nt):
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
        if _gram_cholesky(Bs, nv, na, L, A) and _smin_sq_lower_bound(Bs, nv, na, L, x, ref, sbound, 0,
                                                                  eps) >= eps * eps:
            _cholesky_solve(L, tau_c, y, nv)
            for j in range(na):
                s = 0.0
                for i in range(nv):
                    s += Bs[i, j] * y[i]
                u_cmd[j] = limits[j] * s
        else:
            U, s_, Vt = np.linalg.svd(Bs, full_matrices=False)
            u_cmd[:] = limits * _damped_svd_solve(U, s_, Vt, tau_c, eps, lam_max)
    for j in range(na):
        u[j] = min(max(u_cmd[j], -limits[j]), limits[j])
    for i in range(nv):
        s = 0.0
        for j in range(na):
            s += B[i, j] * u[j]
        tau[i] = s


@njit(cache=True, fastmath=False)
def agsta_step(sigma, k1, z, beta, lam, eps, k1_rate, alpha_m, dt):  # pragma: no cover - compiled
    """u of eq. (26)-(28); advances z and k1 in place (eq. 34)."""
    u = np.empty(sigma.shape[0])
    agsta_step_into(sigma, k1, z, beta, lam, eps, k1_rate, alpha_m, dt, u)
    return u


@njit(cache=True, fastmath=False)
def agsta_step_into(sigma, k1, z, beta, lam, eps, k1_rate, alpha_m, dt, u):  # pragma: no cover
    """:func:`agsta_step` into ``u``."""
    n = sigma.shape[0]
    for i in range(n):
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
def solve_spd(A, b):  # pragma: no cover - compiled
    """x with A x = b for a symmetric positive definite A (Cholesky; LU if A is not SPD)."""
    n = A.shape[0]
    x = np.empty(n)
    solve_spd_into(A, b, np.empty((n, n)), x)
    return x


@njit(cache=True, fastmath=False)
def solve_spd_into(A, b, L, x):  # pragma: no cover - compiled
    """:func:`solve_spd` into ``x``, with ``L`` (n x n) as scratch."""
    n = A.shape[0]
    if _cholesky(A, L, n):
        _cholesky_solve(L, b, x, n)
    else:
        x[:] = np.linalg.solve(A, b)


@njit(cache=True, fastmath=False)
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):  # pragma: no cover - compiled
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + b0 * a1 + a2 * b3 - a3 * b2,
            a0 * b2 + b0 * a2 + a3 * b1 - a1 * b3,
            a0 * b3 + b0 * a3 + a1 * b2 - a2 * b1)


@njit(cache=True, fastmath=False)
def quaternion_reference_step(q, omega, alpha, q_set, w, z, dt):  # pragma: no cover - compiled
    """One Euler step of :class:`uvms.reference.QuaternionReferenceModel` (scalar-first, in place).

    e = log(q^* (x) q_set) (the shorter way), jerk = w^3 e - (2z+1) w alpha - (2z+1) w^2 omega,
    q <- q (x) exp(omega dt), omega <- omega + alpha dt, alpha <- alpha + jerk dt.
    """
    e0, e1, e2, e3 = _qmul(q[0], -q[1], -q[2], -q[3], q_set[0], q_set[1], q_set[2], q_set[3])
    if e0 < 0.0:
        e0, e1, e2, e3 = -e0, -e1, -e2, -e3
    vn = np.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
    if vn > 1e-12:
        k = 2.0 * np.arctan2(vn, e0) / vn
    else:
        k = 2.0 / max(e0, 1e-300)
    c = 2.0 * z + 1.0
    j0 = w**3 * k * e1 - c * w * alpha[0] - c * w * w * omega[0]
    j1 = w**3 * k * e2 - c * w * alpha[1] - c * w * w * omega[1]
    j2 = w**3 * k * e3 - c * w * alpha[2] - c * w * w * omega[2]
    # q <- q (x) exp(omega dt): the rotation by the angle |omega| dt about omega (body axes)
    th = np.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2) * dt
    if th > 1e-12:
        s = np.sin(0.5 * th) / (th / dt)
        d0, d1, d2, d3 = np.cos(0.5 * th), s * omega[0], s * omega[1], s * omega[2]
    else:
        d0, d1, d2, d3 = 1.0, 0.5 * dt * omega[0], 0.5 * dt * omega[1], 0.5 * dt * omega[2]
    n0, n1, n2, n3 = _qmul(q[0], q[1], q[2], q[3], d0, d1, d2, d3)
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    sgn = 1.0 if (n0 * q[0] + n1 * q[1] + n2 * q[2] + n3 * q[3]) >= 0.0 else -1.0
    q[0], q[1], q[2], q[3] = sgn * n0 / nn, sgn * n1 / nn, sgn * n2 / nn, sgn * n3 / nn
    for i in range(3):
        omega[i] += dt * alpha[i]
    alpha[0] += dt * j0
    alpha[1] += dt * j1
    alpha[2] += dt * j2


@njit(cache=True, fastmath=False)
def configuration_error(q, q_d, e):  # pragma: no cover - compiled
    """xi_tilde of eq. (30) in the base frame into ``e``; returns sgn(eta_tilde).

    Pinocchio layout in, so the quaternion is [x, y, z, w] at q[3:7].
    """
    x, y, zq, w = q[3], q[4], q[5], q[6]
    xd, yd, zd, wd = q_d[3], q_d[4], q_d[5], q_d[6]
    # q_tilde = q_d^* (x) q (scalar first)
    t0, t1, t2, t3 = _qmul(wd, -xd, -yd, -zd, w, x, y, zq)
    # R^T (p - p_d) with R of q
    dx, dy, dz = q[0] - q_d[0], q[1] - q_d[1], q[2] - q_d[2]
    r00 = 1 - 2 * (y * y + zq * zq)
    r01 = 2 * (x * y - zq * w)
    r02 = 2 * (x * zq + y * w)
    r10 = 2 * (x * y + zq * w)
    r11 = 1 - 2 * (x * x + zq * zq)
    r12 = 2 * (y * zq - x * w)
    r20 = 2 * (x * zq - y * w)
    r21 = 2 * (y * zq + x * w)
    r22 = 1 - 2 * (x * x + y * y)
    e[0] = r00 * dx + r10 * dy + r20 * dz
    e[1] = r01 * dx + r11 * dy + r21 * dz
    e[2] = r02 * dx + r12 * dy + r22 * dz
    e[3], e[4], e[5] = t1, t2, t3
    for i in range(7, q.shape[0]):
        e[i - 1] = q[i] - q_d[i]
    return 1.0 if t0 >= 0.0 else -1.0


@njit(cache=True, fastmath=False)
def joint_limit_weights(theta, lower, upper, margin, base_weight, prev, sarkar, out):  # pragma: no cover
    """W diagonal of :class:`uvms.tasks.JointLimitWeight` into ``out``; updates ``prev``."""
    nb = base_weight.shape[0]
    for i in range(nb):
        out[i] = base_weight[i]
    for j in range(theta.shape[0]):
        lo, hi = lower[j], upper[j]
        th = min(max(theta[j], lo + margin), hi - margin)
        rng = hi - lo
        g = abs(rng * rng * (2 * th - hi - lo) / (4 * (hi - th) ** 2 * (th - lo) ** 2))
        wj = 1.0 + g
        if sarkar:
            if prev[j] >= 0.0 and g < prev[j]:
                wj = 1.0
            prev[j] = g
        out[nb + j] = wj


@njit(cache=True, fastmath=False)
def ee_task(ee_pos, q_e, J_world, R_e, p_d, v_d, feedback_included, q_d, w_d, gain, J,
            cmd):  # pragma: no cover - compiled
    """Jacobian and command of the end-effector configuration task (eq. 14-18), into J and cmd.

    ``q_e`` must already have the sign with q_e . q_d >= 0.
    """
    nv = J_world.shape[1]
    eta, e1, e2, e3 = q_e[0], q_e[1], q_e[2], q_e[3]
    # T_eps(q_e) = 1/2 (eta I + S(eps)), in scalars (no temporary array in the loop)
    t00, t01, t02 = 0.5 * eta, -0.5 * e3, 0.5 * e2
    t10, t11, t12 = 0.5 * e3, 0.5 * eta, -0.5 * e1
    t20, t21, t22 = -0.5 * e2, 0.5 * e1, 0.5 * eta
    for k in range(nv):
        J[0, k] = J_world[0, k]
        J[1, k] = J_world[1, k]
        J[2, k] = J_world[2, k]
        # angular velocity in end-effector axes: R_e^T J_ang
        a0 = R_e[0, 0] * J_world[3, k] + R_e[1, 0] * J_world[4, k] + R_e[2, 0] * J_world[5, k]
        a1 = R_e[0, 1] * J_world[3, k] + R_e[1, 1] * J_world[4, k] + R_e[2, 1] * J_world[5, k]
        a2 = R_e[0, 2] * J_world[3, k] + R_e[1, 2] * J_world[4, k] + R_e[2, 2] * J_world[5, k]
        J[3, k] = t00 * a0 + t01 * a1 + t02 * a2
        J[4, k] = t10 * a0 + t11 * a1 + t12 * a2
        J[5, k] = t20 * a0 + t21 * a1 + t22 * a2
    for i in range(3):
        cmd[i] = v_d[i] if feedback_included else v_d[i] + gain[i] * (p_d[i] - ee_pos[i])
    d0, d1, d2, d3 = q_d[0], q_d[1], q_d[2], q_d[3]
    # eq. (14): eta eps_d - eta_d eps + eps x eps_d
    err0 = eta * d1 - d0 * e1 + e2 * d3 - e3 * d2
    err1 = eta * d2 - d0 * e2 + e3 * d1 - e1 * d3
    err2 = eta * d3 - d0 * e3 + e1 * d2 - e2 * d1
    # T_eps(q_d) w_d
    f0 = 0.5 * (d0 * w_d[0] - d3 * w_d[1] + d2 * w_d[2])
    f1 = 0.5 * (d3 * w_d[0] + d0 * w_d[1] - d1 * w_d[2])
    f2 = 0.5 * (-d2 * w_d[0] + d1 * w_d[1] + d0 * w_d[2])
    cmd[3] = f0 + gain[3] * err0
    cmd[4] = f1 + gain[4] * err1
    cmd[5] = f2 + gain[5] * err2


@njit(cache=True, fastmath=False)
def _motion_to_child(X, pa, i, l00, l01, l02, l10, l11, l12, l20, l21, l22, px, py, pz):  # pragma: no cover
    """X[i] = the motion X[pa] of the parent expressed in body i, placed at (Rl, pl) in the parent:
    [Rl^T (v + w x pl); Rl^T w]."""
    vx, vy, vz = X[pa, 0], X[pa, 1], X[pa, 2]
    wx, wy, wz = X[pa, 3], X[pa, 4], X[pa, 5]
    cx, cy, cz = _cross(wx, wy, wz, px, py, pz)
    vx, vy, vz = vx + cx, vy + cy, vz + cz
    X[i, 0] = l00 * vx + l10 * vy + l20 * vz
    X[i, 1] = l01 * vx + l11 * vy + l21 * vz
    X[i, 2] = l02 * vx + l12 * vy + l22 * vz
    X[i, 3] = l00 * wx + l10 * wy + l20 * wz
    X[i, 4] = l01 * wx + l11 * wy + l21 * wz
    X[i, 5] = l02 * wx + l12 * wy + l22 * wz


@njit(cache=True, fastmath=False)
def body_kinematics(q, v, parent, kind, S, R0, p0, iq, iv, Rw, pw, Rl, pl, A0,
                    V):  # pragma: no cover - compiled
    """Placements (Rw, pw), velocities (V = J_i zeta) and Jdot zeta (A0) of every body, in the body
    frames, by Pinocchio's recursion; (Rl[i], pl[i]) is body i's placement in its parent (the
    tree recursions of :func:`hydro_terms_into` and :func:`thrust_columns` walk with it).

    Body 0 is the free-flyer base; body i > 0 hangs from ``parent[i]`` through the constant
    placement (R0[i], p0[i]) and a one-DOF joint of ``kind`` 1 (revolute) or 2 (prismatic) with
    motion subspace S[i] = [linear; angular] in its own frame. With zero joint accelerations
    a_i = X_i a_parent + v_i x (S_i theta_dot_i) (Featherstone; Pinocchio's data.a), a_0 = 0.
    The joint placement (Rl, pl) lives in scalars: a 3 x 3 temporary array would be a heap
    allocation, which costs more than this whole body's arithmetic.
    """
    nb = parent.shape[0]
    x, y, z, w = q[3], q[4], q[5], q[6]
    Rw[0, 0, 0], Rw[0, 0, 1], Rw[0, 0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    Rw[0, 1, 0], Rw[0, 1, 1], Rw[0, 1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    Rw[0, 2, 0], Rw[0, 2, 1], Rw[0, 2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    for a in range(3):
        pw[0, a] = q[a]
    for a in range(6):
        V[0, a] = v[a]
        A0[0, a] = 0.0
    for i in range(1, nb):
        th = q[iq[i]]
        thd = v[iv[i]]
        R = R0[i]
        if kind[i] == 1:  # Rl = R0 Rj, Rj the rotation by th about the unit axis S[i, 3:]
            ux, uy, uz = S[i, 3], S[i, 4], S[i, 5]
            c, s = np.cos(th), np.sin(th)
            t = 1.0 - c
            j00, j01, j02 = c + ux * ux * t, ux * uy * t - uz * s, ux * uz * t + uy * s
            j10, j11, j12 = uy * ux * t + uz * s, c + uy * uy * t, uy * uz * t - ux * s
            j20, j21, j22 = uz * ux * t - uy * s, uz * uy * t + ux * s, c + uz * uz * t
            l00, l01, l02, l10, l11, l12, l20, l21, l22 = _mat3_mul(R, j00, j01, j02, j10, j11, j12,
                                                                   j20, j21, j22)
            px, py, pz = p0[i, 0], p0[i, 1], p0[i, 2]
        else:  # translation th along S[i, :3]
            l00, l01, l02 = R[0, 0], R[0, 1], R[0, 2]
            l10, l11, l12 = R[1, 0], R[1, 1], R[1, 2]
            l20, l21, l22 = R[2, 0], R[2, 1], R[2, 2]
            px = p0[i, 0] + th * (R[0, 0] * S[i, 0] + R[0, 1] * S[i, 1] + R[0, 2] * S[i, 2])
            py = p0[i, 1] + th * (R[1, 0] * S[i, 0] + R[1, 1] * S[i, 1] + R[1, 2] * S[i, 2])
            pz = p0[i, 2] + th * (R[2, 0] * S[i, 0] + R[2, 1] * S[i, 1] + R[2, 2] * S[i, 2])
        Rl[i, 0, 0], Rl[i, 0, 1], Rl[i, 0, 2] = l00, l01, l02
        Rl[i, 1, 0], Rl[i, 1, 1], Rl[i, 1, 2] = l10, l11, l12
        Rl[i, 2, 0], Rl[i, 2, 1], Rl[i, 2, 2] = l20, l21, l22
        pl[i, 0], pl[i, 1], pl[i, 2] = px, py, pz
        pa = parent[i]
        for a in range(3):
            r0, r1, r2 = Rw[pa, a, 0], Rw[pa, a, 1], Rw[pa, a, 2]
            Rw[i, a, 0] = r0 * l00 + r1 * l10 + r2 * l20
            Rw[i, a, 1] = r0 * l01 + r1 * l11 + r2 * l21
            Rw[i, a, 2] = r0 * l02 + r1 * l12 + r2 * l22
            pw[i, a] = pw[pa, a] + r0 * px + r1 * py + r2 * pz
        _motion_to_child(V, pa, i, l00, l01, l02, l10, l11, l12, l20, l21, l22, px, py, pz)
        _motion_to_child(A0, pa, i, l00, l01, l02, l10, l11, l12, l20, l21, l22, px, py, pz)
        # A0 += v_i x (S thd), with v_i the body's velocity including its own joint rate
        for a in range(6):
            V[i, a] += S[i, a] * thd
        s0, s1, s2 = S[i, 0] * thd, S[i, 1] * thd, S[i, 2] * thd
        s3, s4, s5 = S[i, 3] * thd, S[i, 4] * thd, S[i, 5] * thd
        l0, l1, l2 = _cross(V[i, 3], V[i, 4], V[i, 5], s0, s1, s2)
        m0, m1, m2 = _cross(V[i, 0], V[i, 1], V[i, 2], s3, s4, s5)
        n0, n1, n2 = _cross(V[i, 3], V[i, 4], V[i, 5], s3, s4, s5)
        A0[i, 0] += l0 + m0
        A0[i, 1] += l1 + m1
        A0[i, 2] += l2 + m2
        A0[i, 3] += n0
        A0[i, 4] += n1
        A0[i, 5] += n2


@njit(cache=True, fastmath=False)
def rotation_to_quat(R, out):  # pragma: no cover - compiled
    """Scalar-first unit quaternion of R into ``out`` with eta >= 0 (Eigen's/Shepperd's method)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        t = np.sqrt(tr + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        x, y, z = (R[2, 1] - R[1, 2]) * t, (R[0, 2] - R[2, 0]) * t, (R[1, 0] - R[0, 1]) * t
    else:
        i = 0
        if R[1, 1] > R[0, 0]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        j, k = (i + 1) % 3, (i + 2) % 3
        t = np.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
        vi = 0.5 * t
        t = 0.5 / t
        w = (R[k, j] - R[j, k]) * t
        vj = (R[j, i] + R[i, j]) * t
        vk = (R[k, i] + R[i, k]) * t
        if i == 0:
            x, y, z = vi, vj, vk
        elif i == 1:
            x, y, z = vk, vi, vj
        else:
            x, y, z = vj, vk, vi
    sgn = 1.0 if w >= 0.0 else -1.0
    out[0], out[1], out[2], out[3] = sgn * w, sgn * x, sgn * y, sgn * z


@njit(cache=True, fastmath=False)
def rotation_to_rpy(R, out):  # pragma: no cover - compiled
    """Roll, pitch, yaw [rad] of R_nb = Rz(psi) Ry(theta) Rx(phi) into ``out`` (pitch in [-pi/2, pi/2])."""
    out[1] = np.arctan2(-R[2, 0], np.sqrt(R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0]))
    out[0] = np.arctan2(R[2, 1], R[2, 2])
    out[2] = np.arctan2(R[1, 0], R[0, 0])


@njit(cache=True, fastmath=False)
def integrate_configuration(q, v, dt, out):  # pragma: no cover - compiled
    """``pin.integrate`` of a free-flyer chain with one-DOF joints: out = q (+) v dt.

    With dq = v dt, the base moves by the SE(3) exponential of the body twist dq[:6],
    p <- p + R V(omega) v, quat <- quat (x) exp(omega/2) (renormalised; sign kept), and every joint
    by theta <- theta + dtheta. ``out`` may be ``q``.
    """
    vx, vy, vz, wx, wy, wz = v[0] * dt, v[1] * dt, v[2] * dt, v[3] * dt, v[4] * dt, v[5] * dt
    th2 = wx * wx + wy * wy + wz * wz
    th = np.sqrt(th2)
    if th < 1e-2:  # Taylor series of (1 - cos th)/th^2 and (th - sin th)/th^3 (error < 1e-17)
        a = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
        b = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0
        sh = 0.5 - th2 / 48.0 + th2 * th2 / 3840.0  # sin(th/2)/th
    else:
        sh = np.sin(0.5 * th) / th
        a = 2.0 * sh * sh
        b = (th - np.sin(th)) / (th2 * th)
    # V v = v + a omega x v + b omega x (omega x v)
    c0, c1, c2 = _cross(wx, wy, wz, vx, vy, vz)
    d0, d1, d2 = _cross(wx, wy, wz, c0, c1, c2)
    p0, p1, p2 = vx + a * c0 + b * d0, vy + a * c1 + b * d1, vz + a * c2 + b * d2
    x, y, z, w = q[3], q[4], q[5], q[6]
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    r10, r11, r12 = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    r20, r21, r22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    out[0] = q[0] + r00 * p0 + r01 * p1 + r02 * p2
    out[1] = q[1] + r10 * p0 + r11 * p1 + r12 * p2
    out[2] = q[2] + r20 * p0 + r21 * p1 + r22 * p2
    e0, e1, e2, e3 = np.cos(0.5 * th), sh * wx, sh * wy, sh * wz
    n0, n1, n2, n3 = _qmul(w, x, y, z, e0, e1, e2, e3)
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    if n0 * w + n1 * x + n2 * y + n3 * z < 0.0:
        nn = -nn
    out[3], out[4], out[5], out[6] = n1 / nn, n2 / nn, n3 / nn, n0 / nn
    for i in range(7, q.shape[0]):
        out[i] = q[i] + v[i - 1] * dt
