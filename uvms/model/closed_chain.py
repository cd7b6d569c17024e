"""Closed-chain dynamics: robots whose end effectors rigidly hold one object.

Each grasp i attaches robot i's end-effector frame to the object's grasp frame g_i (placement
(R_g, p_g) in the object's body frame). The constraint, in world axes at the grasp point, is

    w_i = J_i zeta_i - X_i nu_o = 0,    X_i = [[R_o, -R_o S(p_g)], [0, R_o]],

J_i the end-effector Jacobian of eq. (16) ([linear at the end-effector point; angular], world
axes, the one the tasks use) and nu_o = [v_o, omega_o] the object's body velocity. With each body's
unconstrained acceleration a = M^-1 (tau - h) of eq. (2) (M with added mass, h = C zeta + D zeta +
g, the plants' own :func:`~uvms.model.dynamics.acceleration`), the constraint wrenches lambda_i
(on robot i, world axes at the grasp point; the object gets -lambda_i) follow from the
Schur complement of the KKT system (a 6k x 6k SPD solve for k grasps),

    A lambda = b,   A_il = delta_il J_i M_i^-1 J_i^T + X_i M_o^-1 X_l^T,
    b_i = r_i - (J_i a_i + d_i - X_i a_o - d_o,i),

d = Jdot zeta the drifts (classical point accelerations at zero zeta_dot, from the bodies'
Jdot zeta of :func:`~uvms.model.kinematics.body_kinematics`), and then a_i += M_i^-1 J_i^T lambda_i,
a_o -= sum_l M_o^-1 X_l^T lambda_l. The target relative acceleration r_i stabilises the drift
(Baumgarte's idea in discrete form): it sets the relative velocity after the step to -e_i / T_c,

    r_i = (-e_i / T_c - w_i) / dt,   e_i = [p_e - p_g; vee(skew(R_e R_g,w^T))] (world),

so that velocity errors do not accumulate and position errors decay with the time constant T_c
(default 10 dt: with explicit Euler, e_{k+1} = e_k - (dt / T_c) e_{k-1}, stable and
non-oscillating for T_c > 4 dt). Logged per grasp: the wrench the robot exerts on the object
(world axes, about the grasp point), the position and angle violation, and the internal
wrenches W_int = W - G^+ G W (G = [G_1 .. G_k], G_i = [[I, 0], [S(R_o p_g,i), I]] moving grasp
i's wrench to the object origin: the part of the grasp wrenches that does not move the object)
and the squeeze force of every pair of grasps, 0.5 (f_int,i - f_int,j) . e_ij with e_ij the unit
vector from grasp i to grasp j (> 0: compression; the virtual-linkage measure of Williams and
Khatib 1993 for two grasps).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import literal_unroll

from ..compiled import njit, python_field, struct
from .dynamics import Plant, acceleration
from .kinematics import ee_jacobian
from .linalg import cholesky_solve, cross3, solve_spd_into

STABILISATION_STEPS = 10.0  # T_c = this many steps unless the mission gives stabilisation_time


@struct
@dataclass(frozen=True)
class Grasps:
    """One object held rigidly by k robots (grasp i by ``robots[i]``), and the solve's buffers.

    Attributes:
        obj: the object's plant; robots: the grasping robots' plants (their arrays).
        R_g, p_g: (k, 3, 3), (k, 3) grasp frames in the object's body frame.
        T_c: (1,) the stabilisation time constant [s].
        wrench: (k, 6) the wrench robot i exerts on the object [N, N m], world axes, about the
            grasp point (logged per robot).
        error, angle: (k,) the constraint violation [m] and [rad]; internal: (k (k - 1) / 2,)
            the squeeze force of every pair of grasps [N]; internal_wrench: (k, 6) the part of
            each wrench that does not move the object (W - G^+ G W).
    """

    obj: Plant
    robots: tuple
    R_g: np.ndarray
    p_g: np.ndarray
    T_c: np.ndarray
    Yt: np.ndarray  # (k, 6, max nv): row block i = (M_i^-1 J_i^T)^T
    Yo: np.ndarray  # (6, 6k): M_o^-1 X^T
    X: np.ndarray  # (k, 6, 6) grasp maps, world
    A: np.ndarray  # (6k, 6k)
    L: np.ndarray
    b: np.ndarray  # (6k,)
    lam: np.ndarray
    tau0: np.ndarray  # (6,) zeros: the object has no actuators
    wrench: np.ndarray
    error: np.ndarray
    angle: np.ndarray
    internal: np.ndarray
    internal_wrench: np.ndarray  # (k, 6) the part of ``wrench`` that does not move the object
    lever: np.ndarray  # (k, 3) R_o p_g
    GG: np.ndarray  # (6, 6) G G^T and its factor
    GL: np.ndarray
    F: np.ndarray  # (6,) the grasps' resultant at the object origin
    y: np.ndarray
    work: np.ndarray  # (4, 6) scratch: drifts, violation, a column, zero
    E: np.ndarray  # (3, 3) scratch
    names: tuple = python_field()

    @classmethod
    def build(cls, obj: Plant, robots: list[Plant], frames: list[tuple[np.ndarray, np.ndarray]],
              names: list[str], stabilisation_time: float) -> Grasps:
        """``frames[i]``: grasp i's (R_g, p_g) in the object's body frame."""
        k = len(robots)
        return cls(obj, tuple(robots), np.array([np.asarray(R, float) for R, _ in frames]),
                   np.array([np.asarray(p, float) for _, p in frames]), np.array([stabilisation_time]),
                   np.zeros((k, 6, max(p.M.shape[0] for p in robots))), np.zeros((6, 6 * k)),
                   np.zeros((k, 6, 6)), np.zeros((6 * k, 6 * k)), np.zeros((6 * k, 6 * k)),
                   np.zeros(6 * k), np.zeros(6 * k), np.zeros(6), np.zeros((k, 6)), np.zeros(k),
                   np.zeros(k), np.zeros(max(1, k * (k - 1) // 2)), np.zeros((k, 6)), np.zeros((k, 3)),
                   np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros((4, 6)),
                   np.zeros((3, 3)), tuple(names))


@njit(cache=True, fastmath=False)
def point_drift(R, V, A, p, out):  # pragma: no cover - compiled
    """The classical acceleration at zero zeta_dot, in world axes, of the point p (body frame) of
    a body at rotation R with body velocity V = [v; omega] and Jdot zeta A (body frame, its
    ``a_bias``), and its angular acceleration: [R (A_v + A_w x p + omega x (v + omega x p));
    R A_w]. Oracle: ``oracles.point_drift``."""
    wx, wy, wz = V[3], V[4], V[5]
    c0, c1, c2 = cross3(wx, wy, wz, p[0], p[1], p[2])
    u0, u1, u2 = V[0] + c0, V[1] + c1, V[2] + c2
    e0, e1, e2 = cross3(wx, wy, wz, u0, u1, u2)
    f0, f1, f2 = cross3(A[3], A[4], A[5], p[0], p[1], p[2])
    l0, l1, l2 = A[0] + f0 + e0, A[1] + f1 + e1, A[2] + f2 + e2
    for a in range(3):
        out[a] = R[a, 0] * l0 + R[a, 1] * l1 + R[a, 2] * l2
        out[3 + a] = R[a, 0] * A[3] + R[a, 1] * A[4] + R[a, 2] * A[5]


@njit(cache=True, fastmath=False)
def grasp_map(R, p, X):  # pragma: no cover - compiled
    """X with X nu = [R (v + omega x p); R omega]: the world velocity of the point p (body frame)
    and the angular velocity of a body at rotation R with body velocity nu, X = [[R, -R S(p)],
    [0, R]]. Oracle: ``oracles.grasp_map``."""
    for a in range(6):
        for c in range(6):
            X[a, c] = 0.0
    for a in range(3):
        r0, r1, r2 = R[a, 0], R[a, 1], R[a, 2]
        X[a, 0], X[a, 1], X[a, 2] = r0, r1, r2
        # R (omega x p) = -R S(p) omega
        X[a, 3] = r2 * p[1] - r1 * p[2]
        X[a, 4] = r0 * p[2] - r2 * p[0]
        X[a, 5] = r1 * p[0] - r0 * p[1]
        X[3 + a, 3], X[3 + a, 4], X[3 + a, 5] = r0, r1, r2


@njit(cache=True, fastmath=False)
def _violation(g, i, kin, e):  # pragma: no cover - compiled
    """e = [p_e - p_g; vee(skew(R_e R_gw^T))] of grasp i (world), and its norms logged."""
    okin = g.obj.kin
    Ro, po, Rg, pg = okin.R_world[0], okin.p_world[0], g.R_g[i], g.p_g[i]
    for a in range(3):
        e[a] = kin.ee_pos[a] - (po[a] + Ro[a, 0] * pg[0] + Ro[a, 1] * pg[1] + Ro[a, 2] * pg[2])
    # E = R_e (Ro Rg)^T; its skew part is sin(angle) times the axis
    E = g.E
    for a in range(3):
        for c in range(3):
            s = 0.0
            for m in range(3):
                rgw = Ro[c, 0] * Rg[0, m] + Ro[c, 1] * Rg[1, m] + Ro[c, 2] * Rg[2, m]
                s += kin.ee_R[a, m] * rgw
            E[a, c] = s
    e[3] = 0.5 * (E[2, 1] - E[1, 2])
    e[4] = 0.5 * (E[0, 2] - E[2, 0])
    e[5] = 0.5 * (E[1, 0] - E[0, 1])
    g.error[i] = np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    g.angle[i] = np.arcsin(min(1.0, np.sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5])))


@njit(cache=True, fastmath=False)
def _robot_block(g, i, plant, dt, Yt):  # pragma: no cover - compiled
    """Robot i's part: Yt = (M^-1 J^T)^T, A_ii += J M^-1 J^T, b_i = r_i - (J a + d) + X_i a_o + d_o,i
    (the object's part of b_i is already in g.b)."""
    kin = plant.kin
    ee_jacobian(kin)
    J, nv, r0 = kin.ee_J, plant.M.shape[0], 6 * i
    for c in range(6):
        cholesky_solve(plant.M_L, J[c], Yt[c], nv)
    for a in range(6):
        for c in range(6):
            s = 0.0
            for m in range(nv):
                s += J[a, m] * Yt[c, m]
            g.A[r0 + a, r0 + c] += s
    d, e = g.work[0], g.work[1]
    b = kin.ee_body
    point_drift(kin.R_world[b], kin.v_body[b], kin.a_bias[b], kin.ee_p_in_body, d)
    _violation(g, i, kin, e)
    Tc = g.T_c[0]
    for a in range(6):
        ja = 0.0
        jv = 0.0
        for m in range(nv):
            ja += J[a, m] * plant.acc[m]
            jv += J[a, m] * kin.v[m]
        # g.b holds X_i a_o + d_o,i and -X_i nu_o here: add the robot's side
        w = jv + g.lam[r0 + a]  # g.lam holds -X_i nu_o before the solve
        g.b[r0 + a] += (-e[a] / Tc - w) / dt - ja - d[a]


@njit(cache=True, fastmath=False)
def constrain(g, dt):  # pragma: no cover - compiled
    """The constrained accelerations of every grasping robot (``plant.acc``, after their
    unconstrained one) and of the object (its dynamics here), the wrenches, violations and
    internal forces; see the module doc."""
    obj = g.obj
    acceleration(obj, g.tau0)
    okin = obj.kin
    Ro, Vo = okin.R_world[0], okin.v_body[0]
    k = g.p_g.shape[0]
    dobj, col, zero = g.work[0], g.work[2], g.work[3]  # work[3] stays zero
    for x in range(6 * k):
        g.b[x] = 0.0
        for y in range(6 * k):
            g.A[x, y] = 0.0
    for i in range(k):
        X = g.X[i]
        grasp_map(Ro, g.p_g[i], X)
        for c in range(6):
            cholesky_solve(obj.M_L, X[c], col, 6)
            for m in range(6):
                g.Yo[m, 6 * i + c] = col[m]
        point_drift(Ro, Vo, zero, g.p_g[i], dobj)
        for a in range(6):
            xa = 0.0
            xv = 0.0
            for m in range(6):
                xa += X[a, m] * obj.acc[m]
                xv += X[a, m] * okin.v[m]
            g.b[6 * i + a] = xa + dobj[a]
            g.lam[6 * i + a] = -xv
    for i in range(k):
        for l in range(k):  # noqa: E741 - the grasp index of the module doc
            for a in range(6):
                for c in range(6):
                    s = 0.0
                    for m in range(6):
                        s += g.X[i, a, m] * g.Yo[m, 6 * l + c]
                    g.A[6 * i + a, 6 * l + c] = s
    i = 0
    for plant in literal_unroll(g.robots):
        _robot_block(g, i, plant, dt, g.Yt[i])
        i += 1
    solve_spd_into(g.A, g.b, g.L, g.lam)
    i = 0
    for plant in literal_unroll(g.robots):
        Yt = g.Yt[i]
        for m in range(plant.M.shape[0]):
            s = 0.0
            for c in range(6):
                s += Yt[c, m] * g.lam[6 * i + c]
            plant.acc[m] += s
        i += 1
    for m in range(6):
        s = 0.0
        for x in range(6 * k):
            s += g.Yo[m, x] * g.lam[x]
        obj.acc[m] -= s
    for i in range(k):
        for a in range(6):
            g.wrench[i, a] = -g.lam[6 * i + a]
    _internal_forces(g)


@njit(cache=True, fastmath=False)
def _internal_forces(g):  # pragma: no cover - compiled
    """The internal wrenches W - G^+ G W (the part of the grasp wrenches that does not move the
    object: G_i maps grasp i's wrench to the object origin, G^+ = G^T (G G^T)^-1) and the
    squeeze 0.5 (f_i - f_j) . e_ij of their forces for every pair i < j (the module doc)."""
    okin = g.obj.kin
    Ro = okin.R_world[0]
    k = g.p_g.shape[0]
    r = g.lever
    GG, F = g.GG, g.F
    for x in range(6):
        F[x] = 0.0
        for y in range(6):
            GG[x, y] = 0.0
    for i in range(k):
        for a in range(3):
            r[i, a] = Ro[a, 0] * g.p_g[i, 0] + Ro[a, 1] * g.p_g[i, 1] + Ro[a, 2] * g.p_g[i, 2]
        # G_i = [[I, 0], [S(r), I]]: G_i G_i^T = [[I, -S], [S, I - S S]]
        r0, r1, r2 = r[i, 0], r[i, 1], r[i, 2]
        S = ((0.0, -r2, r1), (r2, 0.0, -r0), (-r1, r0, 0.0))
        for a in range(3):
            GG[a, a] += 1.0
            GG[3 + a, 3 + a] += 1.0
            for c in range(3):
                GG[a, 3 + c] -= S[a][c]
                GG[3 + a, c] += S[a][c]
                ss = 0.0
                for m in range(3):
                    ss += S[a][m] * S[m][c]
                GG[3 + a, 3 + c] -= ss
        f0, f1, f2 = g.wrench[i, 0], g.wrench[i, 1], g.wrench[i, 2]
        c0, c1, c2 = cross3(r0, r1, r2, f0, f1, f2)
        F[0] += f0
        F[1] += f1
        F[2] += f2
        F[3] += g.wrench[i, 3] + c0
        F[4] += g.wrench[i, 4] + c1
        F[5] += g.wrench[i, 5] + c2
    y = g.y
    solve_spd_into(GG, F, g.GL, y)
    for i in range(k):
        # G_i^T y = [y_f + y_m x r; y_m]
        c0, c1, c2 = cross3(y[3], y[4], y[5], r[i, 0], r[i, 1], r[i, 2])
        ext = (y[0] + c0, y[1] + c1, y[2] + c2, y[3], y[4], y[5])
        for a in range(6):
            g.internal_wrench[i, a] = g.wrench[i, a] - ext[a]
    n = 0
    for i in range(k):
        for j in range(i + 1, k):
            d0, d1, d2 = r[j, 0] - r[i, 0], r[j, 1] - r[i, 1], r[j, 2] - r[i, 2]
            length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            fi, fj = g.internal_wrench[i], g.internal_wrench[j]
            s = (fi[0] - fj[0]) * d0 + (fi[1] - fj[1]) * d1 + (fi[2] - fj[2]) * d2
            g.internal[n] = 0.5 * s / length if length > 0.0 else 0.0
            n += 1
