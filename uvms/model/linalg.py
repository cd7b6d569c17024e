"""Small compiled linear algebra: 3-vector and 3 x 3 helpers in scalars, Cholesky and LU solves,
proven lower bounds of a smallest singular value, and the damped least-squares solve.

Why in scalars and with explicit sizes: at 1 kHz the matrices of one robot are a few dozen
entries, so a numpy call (or a temporary array, which is a heap allocation inside compiled code)
costs more than the arithmetic; sizes are arguments so that scratch buffers can be larger than
the block in use (a view costs more than the arithmetic here). Every function is used by more
than one stage (dynamics, task priority, allocation); numpy is the reference they are tested
against (``tests/oracles.py``, tests/test_tree_kernels.py).
"""

from __future__ import annotations

import numpy as np

from ..compiled import njit


@njit(cache=True, fastmath=False)
def cross3(a0, a1, a2, b0, b1, b2):  # pragma: no cover - compiled
    """a x b of two 3-vectors given as scalars (numpy: ``np.cross(a, b)``)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, fastmath=False, inline="always")
def matvec6(A, i, x0, x1, x2, x3, x4, x5):  # pragma: no cover - compiled
    """A[i] x for a stack A of 6 x 6 matrices and x given as scalars (each sum left to right, as a
    loop would add; numpy: ``A[i] @ x``).

    Why A and i rather than the matrix: a view A[i] costs the caller a reference-count pair, and
    so does any call that numba checks for an error (every reference the caller holds across it
    stays counted), hence also inlined; as are the other small helpers here that callers run per
    body.
    """
    return (A[i, 0, 0] * x0 + A[i, 0, 1] * x1 + A[i, 0, 2] * x2
            + A[i, 0, 3] * x3 + A[i, 0, 4] * x4 + A[i, 0, 5] * x5,
            A[i, 1, 0] * x0 + A[i, 1, 1] * x1 + A[i, 1, 2] * x2
            + A[i, 1, 3] * x3 + A[i, 1, 4] * x4 + A[i, 1, 5] * x5,
            A[i, 2, 0] * x0 + A[i, 2, 1] * x1 + A[i, 2, 2] * x2
            + A[i, 2, 3] * x3 + A[i, 2, 4] * x4 + A[i, 2, 5] * x5,
            A[i, 3, 0] * x0 + A[i, 3, 1] * x1 + A[i, 3, 2] * x2
            + A[i, 3, 3] * x3 + A[i, 3, 4] * x4 + A[i, 3, 5] * x5,
            A[i, 4, 0] * x0 + A[i, 4, 1] * x1 + A[i, 4, 2] * x2
            + A[i, 4, 3] * x3 + A[i, 4, 4] * x4 + A[i, 4, 5] * x5,
            A[i, 5, 0] * x0 + A[i, 5, 1] * x1 + A[i, 5, 2] * x2
            + A[i, 5, 3] * x3 + A[i, 5, 4] * x4 + A[i, 5, 5] * x5)


@njit(cache=True, fastmath=False, inline="always")
def add_row6(F, i, a0, a1, a2, a3, a4, a5):  # pragma: no cover - compiled
    """F[i, :6] += [a0, ..., a5], indexed in place (a view of the row costs a reference-count
    pair); oracle: ``F[i] += a``."""
    F[i, 0] += a0
    F[i, 1] += a1
    F[i, 2] += a2
    F[i, 3] += a3
    F[i, 4] += a4
    F[i, 5] += a5


@njit(cache=True, fastmath=False, inline="always")
def bias_wrench(I, i, a0, a1, a2, a3, a4, a5, v0, v1, v2, v3, v4, v5):  # pragma: no cover - compiled
    """I[i] a + v x* (I[i] v): a body's Newton-Euler wrench [force; moment] for a symmetric 6 x 6
    inertia I[i] (rigid or added; I a stack, indexed in place as in :func:`matvec6`) at the
    spatial acceleration a and velocity v = [lin; ang], all in one frame (Featherstone eq.
    2.36-2.37; for added mass, Kirchhoff's equations with the velocity relative to the water).
    v x* f = [omega x f_lin; v_lin x f_lin + omega x f_ang]. Oracle: ``oracles.bias_wrench``
    (``I[i] @ a + oracles.kirchhoff(I[i], v)``)."""
    t0, t1, t2, t3, t4, t5 = matvec6(I, i, a0, a1, a2, a3, a4, a5)
    h0, h1, h2, h3, h4, h5 = matvec6(I, i, v0, v1, v2, v3, v4, v5)
    c0, c1, c2 = cross3(v3, v4, v5, h0, h1, h2)
    d0, d1, d2 = cross3(v0, v1, v2, h0, h1, h2)
    e0, e1, e2 = cross3(v3, v4, v5, h3, h4, h5)
    return t0 + c0, t1 + c1, t2 + c2, t3 + (d0 + e0), t4 + (d1 + e1), t5 + (d2 + e2)


@njit(cache=True, fastmath=False, inline="always")
def mat3_mul(R, i, b00, b01, b02, b10, b11, b12, b20, b21, b22):  # pragma: no cover - compiled
    """R[i] B for a stack R of 3 x 3 arrays and B given as 9 scalars (row-major), returned as 9
    scalars (numpy: ``R[i] @ B``); indexed in place and inlined, as :func:`matvec6`."""
    return (R[i, 0, 0] * b00 + R[i, 0, 1] * b10 + R[i, 0, 2] * b20,
            R[i, 0, 0] * b01 + R[i, 0, 1] * b11 + R[i, 0, 2] * b21,
            R[i, 0, 0] * b02 + R[i, 0, 1] * b12 + R[i, 0, 2] * b22,
            R[i, 1, 0] * b00 + R[i, 1, 1] * b10 + R[i, 1, 2] * b20,
            R[i, 1, 0] * b01 + R[i, 1, 1] * b11 + R[i, 1, 2] * b21,
            R[i, 1, 0] * b02 + R[i, 1, 1] * b12 + R[i, 1, 2] * b22,
            R[i, 2, 0] * b00 + R[i, 2, 1] * b10 + R[i, 2, 2] * b20,
            R[i, 2, 0] * b01 + R[i, 2, 1] * b11 + R[i, 2, 2] * b21,
            R[i, 2, 0] * b02 + R[i, 2, 1] * b12 + R[i, 2, 2] * b22)


@njit(cache=True, fastmath=False, inline="always")
def sandwich3(R, i, m00, m01, m02, m10, m11, m12, m20, m21, m22):  # pragma: no cover - compiled
    """R[i] M R[i]^T of a 3 x 3 block given as 9 scalars (row-major), returned as 9 scalars (numpy:
    ``R[i] @ M @ R[i].T``); R a stack of 3 x 3 arrays, indexed in place and inlined, as
    :func:`matvec6`."""
    t00 = m00 * R[i, 0, 0] + m01 * R[i, 0, 1] + m02 * R[i, 0, 2]
    t01 = m00 * R[i, 1, 0] + m01 * R[i, 1, 1] + m02 * R[i, 1, 2]
    t02 = m00 * R[i, 2, 0] + m01 * R[i, 2, 1] + m02 * R[i, 2, 2]
    t10 = m10 * R[i, 0, 0] + m11 * R[i, 0, 1] + m12 * R[i, 0, 2]
    t11 = m10 * R[i, 1, 0] + m11 * R[i, 1, 1] + m12 * R[i, 1, 2]
    t12 = m10 * R[i, 2, 0] + m11 * R[i, 2, 1] + m12 * R[i, 2, 2]
    t20 = m20 * R[i, 0, 0] + m21 * R[i, 0, 1] + m22 * R[i, 0, 2]
    t21 = m20 * R[i, 1, 0] + m21 * R[i, 1, 1] + m22 * R[i, 1, 2]
    t22 = m20 * R[i, 2, 0] + m21 * R[i, 2, 1] + m22 * R[i, 2, 2]
    return mat3_mul(R, i, t00, t01, t02, t10, t11, t12, t20, t21, t22)


@njit(cache=True, fastmath=False)
def cholesky(A, L, n):  # pragma: no cover - compiled
    """Lower Cholesky factor of the SPD matrix A[:n, :n] into L[:n, :n]; False if A is not
    positive definite (also for NaN)."""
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
def cholesky_solve(L, b, x, n):  # pragma: no cover - compiled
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
def lu_solve(A, b, n):  # pragma: no cover - compiled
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
def solve_spd_into(A, b, L, x):  # pragma: no cover - compiled
    """x with A x = b for a symmetric positive definite A (Cholesky), ``L`` (n x n) its Cholesky
    factor. If A is not SPD: Gaussian elimination with partial pivoting (:func:`lu_solve`) on a
    copy of A in ``L``, then ``L`` filled with NaN (a caller that reuses it as the factor, the
    closed chains, gets NaN rather than a wrong factor); x is NaN if A is singular (a zero
    pivot). The loop's divergence check reports either.

    Why not numba's ``np.linalg.solve`` for that rare case: numba compiles its LAPACK wrapper and
    the error messages of its array copies anew in every process, which lengthens a first run
    (docs/performance.md, "The first run")."""
    n = A.shape[0]
    if cholesky(A, L, n):
        cholesky_solve(L, b, x, n)
        return
    for i in range(n):
        x[i] = b[i]
        for k in range(n):
            L[i, k] = A[i, k]
    ok = lu_solve(L, x, n)
    for i in range(n):
        if not ok:
            x[i] = np.nan
        for k in range(n):
            L[i, k] = np.nan


@njit(cache=True, fastmath=False)
def solve_spd(A, b):  # pragma: no cover - compiled
    """:func:`solve_spd_into` with its own output and scratch."""
    n = A.shape[0]
    x = np.empty(n)
    solve_spd_into(A, b, np.empty((n, n)), x)
    return x


@njit(cache=True, fastmath=False)
def _lambda_min_lower_bound(L, x, n):  # pragma: no cover - compiled
    """A lower bound of the smallest eigenvalue of A = L L^T: 1 / trace(A^-1) = 1 / |L^-1|_F^2.

    trace(A^-1) = sum 1/lambda_i lies between 1/lambda_min and n/lambda_min, so the bound is
    within a factor n of lambda_min (L: the leading n x n block). ``x`` (size >= n) is scratch for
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
def gram_cholesky(Js, m, n, L, A):  # pragma: no cover - compiled
    """Cholesky factor of Js Js^T (Js: the leading m x n block) into L; False if not positive
    definite. A (>= m x m) is scratch."""
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += Js[i, k] * Js[j, k]
            A[i, j] = s
            A[j, i] = s
    return cholesky(A, L, m)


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
def smin_sq_lower_bound(Js, m, n, L, x, ref, sbound, idx, eps):  # pragma: no cover - compiled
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
def damped_svd_solve(U, s, Vt, b, eps, lam_max):  # pragma: no cover - compiled
    """V diag(s / (s^2 + lambda^2)) U^T b, the damped least-squares solution from an SVD:
    lambda = 0 for s_min >= eps, else lambda^2 = (1 - (s_min/eps)^2) lambda_max^2."""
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
