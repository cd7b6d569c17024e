"""Kinematics of one robot at one instant, computed once per step and read by every stage
(pink's Configuration): body placements and velocities, the end-effector pose and Jacobian, the
base attitude, and the configuration manifold's exponential map.

:func:`update` computes the body placements, velocities and Jdot zeta (Pinocchio's forward
recursion, in compiled code) and :func:`ee_jacobian` forms the end-effector Jacobian from those
placements; no call leaves compiled code. The public functions of :class:`~uvms.model.robot.Robot`
go through the same functions. Each kernel names the function of ``tests/oracles.py`` that
computes the same thing readably with Pinocchio or numpy, which the tests check it against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import njit, struct
from .conventions import base_quat, qmul, quat_rotation, rotation_to_quat, rotation_to_rpy, set_base_quat
from .linalg import cross3, mat3_mul
from .tree import Tree


@struct
@dataclass(frozen=True)
class Kinematics:
    """Kinematic quantities of one robot at (q, v); arrays valid after :func:`update`.

    Attributes:
        q, v: configuration (Pinocchio layout) and zeta = [v, omega, theta_dot] (the robot's
            state in a simulation: these arrays are its state).
        R_world, p_world: every body's placement in the world (Pinocchio's ``data.oMi``).
        R_parent, p_parent: every body's placement in its parent body (``data.liMi``; body 0's
            is unused).
        v_body: every body's velocity J_i zeta, [linear; angular] in its frame (``data.v``).
        a_bias: every body's acceleration at zeta_dot = 0, Jdot_i zeta, in its frame (``data.a``
            of ``forwardKinematics`` with zero accelerations): the bias that the Newton-Euler
            terms and the closed-chain drifts read.
        ee_body, ee_R_in_body, ee_p_in_body: the end-effector frame's body and its placement in
            that body.
        ee_pos: end-effector position in NED [m]; ee_R: R_ne; ee_quat: its scalar-first
            quaternion, sign kept continuous between updates (so eps_e is a smooth task value).
        ee_J: end-effector Jacobian, 6 x nv, [linear; angular] in world axes, mapping zeta.
        rpy: base roll, pitch, yaw [rad].
    """

    q: np.ndarray
    v: np.ndarray
    tree: Tree
    R_world: np.ndarray  # (nb, 3, 3)
    p_world: np.ndarray  # (nb, 3)
    R_parent: np.ndarray  # (nb, 3, 3)
    p_parent: np.ndarray  # (nb, 3)
    a_bias: np.ndarray  # (nb, 6)
    v_body: np.ndarray  # (nb, 6)
    ee_body: int
    ee_R_in_body: np.ndarray
    ee_p_in_body: np.ndarray
    ee_pos: np.ndarray
    ee_R: np.ndarray
    ee_quat: np.ndarray
    ee_J: np.ndarray
    rpy: np.ndarray
    quat_scratch: np.ndarray  # (4,) scratch of update

    @classmethod
    def build(cls, tree: Tree, ee_body: int, ee_R_in_body: np.ndarray, ee_p_in_body: np.ndarray,
              q: np.ndarray, v: np.ndarray) -> Kinematics:
        """Buffers for a tree; ``q`` and ``v`` are kept (not copied)."""
        nb, nv = tree.n_bodies, v.size
        return cls(q, v, tree, np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3, 3)),
                   np.zeros((nb, 3)), np.zeros((nb, 6)), np.zeros((nb, 6)), int(ee_body),
                   np.ascontiguousarray(ee_R_in_body, dtype=float),
                   np.ascontiguousarray(ee_p_in_body, dtype=float),
                   np.zeros(3), np.zeros((3, 3)), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros((6, nv)),
                   np.zeros(3), np.zeros(4))

    def copy(self) -> Kinematics:
        """A snapshot: the same tree, copies of every other array."""
        kw = {f: (getattr(self, f).copy() if f not in ("tree", "ee_body") else getattr(self, f))
              for f in self.__dataclass_fields__}
        return Kinematics(**kw)

    @property
    def R_base(self) -> np.ndarray:
        """R_nb of the base."""
        return self.R_world[0]


@njit(cache=True, fastmath=False)
def update(kin):  # pragma: no cover - compiled
    """Everything at (kin.q, kin.v) but the end-effector Jacobian (:func:`ee_jacobian`, which
    the stages that need it call): body placements (:func:`body_kinematics`), the end-effector
    pose R_e = R_b R_in_body, p_e = p_b + R_b p_in_body (Pinocchio's frame placement
    oMf = oMi[b] * placement; oracle: ``oracles.ee_kinematics``), its quaternion and the base's
    roll, pitch, yaw (``oracles.R_to_quat``, ``oracles.base_rpy``)."""
    body_kinematics(kin, kin.q, kin.v)
    # every field read once, R_world and p_world indexed in place: a field read or a view in
    # the loops costs a reference-count pair each time
    b, R_world, p_world = kin.ee_body, kin.R_world, kin.p_world
    R_in, p_in, ee_R, ee_pos = kin.ee_R_in_body, kin.ee_p_in_body, kin.ee_R, kin.ee_pos
    for i in range(3):
        s = p_world[b, i]
        for k in range(3):
            s += R_world[b, i, k] * p_in[k]
            t = 0.0
            for m in range(3):
                t += R_world[b, i, m] * R_in[m, k]
            ee_R[i, k] = t
        ee_pos[i] = s
    qn = kin.quat_scratch
    rotation_to_quat(ee_R, qn)
    # q and -q are the same attitude: keep the sign continuous so eps_e is a smooth task value
    qe = kin.ee_quat
    if qn[0] * qe[0] + qn[1] * qe[1] + qn[2] * qe[2] + qn[3] * qe[3] < 0.0:
        for i in range(4):
            qn[i] = -qn[i]
    for i in range(4):
        qe[i] = qn[i]
    rotation_to_rpy(R_world[0], kin.rpy)


@njit(cache=True, fastmath=False)
def ee_jacobian(kin):  # pragma: no cover - compiled
    """The end-effector Jacobian (Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian) at the
    placements of :func:`update`: column k of a dof that moves the end effector is the motion
    of its joint, [R_j s_lin + (R_j s_ang) x (p_ee - p_j); R_j s_ang] with s = S[j] in body j's
    frame at its origin p_j; the base's six columns take s = the unit vectors (zeta's v and
    omega are in the base frame). Oracle: ``oracles.ee_kinematics`` (Pinocchio's
    ``getFrameJacobian``)."""
    b = kin.ee_body
    t = kin.tree
    S, idx_v, parent, support = t.S, t.idx_v, t.parent, t.support
    R_world, p_world, J = kin.R_world, kin.p_world, kin.ee_J
    for k in range(J.shape[1]):
        if not support[b, k]:
            for a in range(6):
                J[a, k] = 0.0
    # the end-effector position in scalars, every array indexed in place: a field read or a view
    # in the loop costs a reference-count pair each time
    ex, ey, ez = kin.ee_pos[0], kin.ee_pos[1], kin.ee_pos[2]
    dx, dy, dz = ex - p_world[0, 0], ey - p_world[0, 1], ez - p_world[0, 2]
    for a in range(3):
        wx, wy, wz = R_world[0, 0, a], R_world[0, 1, a], R_world[0, 2, a]
        J[0, a], J[1, a], J[2, a] = wx, wy, wz
        J[3, a], J[4, a], J[5, a] = 0.0, 0.0, 0.0
        J[0, a + 3], J[1, a + 3], J[2, a + 3] = cross3(wx, wy, wz, dx, dy, dz)
        J[3, a + 3], J[4, a + 3], J[5, a + 3] = wx, wy, wz
    j = b
    while j > 0:  # the joints from the end-effector body to the base
        k = idx_v[j]
        s0, s1, s2, s3, s4, s5 = S[j, 0], S[j, 1], S[j, 2], S[j, 3], S[j, 4], S[j, 5]
        r00, r01, r02 = R_world[j, 0, 0], R_world[j, 0, 1], R_world[j, 0, 2]
        r10, r11, r12 = R_world[j, 1, 0], R_world[j, 1, 1], R_world[j, 1, 2]
        r20, r21, r22 = R_world[j, 2, 0], R_world[j, 2, 1], R_world[j, 2, 2]
        dx, dy, dz = ex - p_world[j, 0], ey - p_world[j, 1], ez - p_world[j, 2]
        lx = r00 * s0 + r01 * s1 + r02 * s2
        ly = r10 * s0 + r11 * s1 + r12 * s2
        lz = r20 * s0 + r21 * s1 + r22 * s2
        wx = r00 * s3 + r01 * s4 + r02 * s5
        wy = r10 * s3 + r11 * s4 + r12 * s5
        wz = r20 * s3 + r21 * s4 + r22 * s5
        cx, cy, cz = cross3(wx, wy, wz, dx, dy, dz)
        J[0, k], J[1, k], J[2, k] = lx + cx, ly + cy, lz + cz
        J[3, k], J[4, k], J[5, k] = wx, wy, wz
        j = parent[j]


@njit(cache=True, fastmath=False)
def _motion_to_child(X, pa, i, l00, l01, l02, l10, l11, l12, l20, l21, l22, px, py, pz):  # pragma: no cover
    """X[i] = the motion X[pa] = [v; w] of the parent expressed in body i, which sits at (R, p) in
    the parent (R = the 9 scalars l.., row-major; p = (px, py, pz)): the motion transform
    [R^T (v + w x p); R^T w] (Featherstone, ch. 2). Oracle: ``oracles.motion_to_child``."""
    vx, vy, vz = X[pa, 0], X[pa, 1], X[pa, 2]
    wx, wy, wz = X[pa, 3], X[pa, 4], X[pa, 5]
    cx, cy, cz = cross3(wx, wy, wz, px, py, pz)
    vx, vy, vz = vx + cx, vy + cy, vz + cz
    X[i, 0] = l00 * vx + l10 * vy + l20 * vz
    X[i, 1] = l01 * vx + l11 * vy + l21 * vz
    X[i, 2] = l02 * vx + l12 * vy + l22 * vz
    X[i, 3] = l00 * wx + l10 * wy + l20 * wz
    X[i, 4] = l01 * wx + l11 * wy + l21 * wz
    X[i, 5] = l02 * wx + l12 * wy + l22 * wz


@njit(cache=True, fastmath=False)
def body_kinematics(kin, q, v):  # pragma: no cover - compiled
    """Every body's placement in the world (R_world, p_world), velocity v_body = J_i zeta and
    acceleration at zeta_dot = 0, a_bias = Jdot_i zeta (both in the body frame), at (q, v), by
    Pinocchio's forward recursion, into ``kin`` (its other fields untouched); (R_parent[i],
    p_parent[i]) is body i's placement in its parent, which the tree recursions of
    :mod:`uvms.model.tree` walk with. Oracle: ``oracles.body_kinematics`` (Pinocchio's
    ``forwardKinematics`` with zero accelerations: oMi, liMi, v, a).

    Body 0 is the free-flyer base (R_world[0] = R_nb of its quaternion, p_world[0] = p, v_body[0]
    = [v; omega] of zeta, a_bias[0] = 0); body i > 0 hangs from ``parent[i]`` through the
    constant placement (R_placement[i], p_placement[i]) and a one-DOF joint of ``kind`` 1
    (revolute: R_parent = R_placement exp(S_ang theta), Rodrigues' formula) or 2 (prismatic:
    p_parent = p_placement + R_placement S_lin theta), with motion subspace S[i] = [linear;
    angular] in its own frame. Then v_i = X_i v_parent + S_i theta_dot_i and, with zero joint
    accelerations, a_i = X_i a_parent + v_i x (S_i theta_dot_i) (Featherstone, ch. 5;
    Pinocchio's data.a). The joint placement (R_parent, p_parent) lives in scalars: a 3 x 3
    temporary array would be a heap allocation, which costs more than this whole body's
    arithmetic.
    """
    t = kin.tree
    parent, kind, S, idx_q, idx_v = t.parent, t.kind, t.S, t.idx_q, t.idx_v
    R_placement, p_placement = t.R_placement, t.p_placement
    R_world, p_world, R_parent, p_parent = kin.R_world, kin.p_world, kin.R_parent, kin.p_parent
    a_bias, v_body = kin.a_bias, kin.v_body
    nb = parent.shape[0]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_rotation(*base_quat(q))
    R_world[0, 0, 0], R_world[0, 0, 1], R_world[0, 0, 2] = r00, r01, r02
    R_world[0, 1, 0], R_world[0, 1, 1], R_world[0, 1, 2] = r10, r11, r12
    R_world[0, 2, 0], R_world[0, 2, 1], R_world[0, 2, 2] = r20, r21, r22
    for a in range(3):
        p_world[0, a] = q[a]
    for a in range(6):
        v_body[0, a] = v[a]
        a_bias[0, a] = 0.0
    for i in range(1, nb):  # every array indexed in place: a view per body costs a reference-count pair
        th = q[idx_q[i]]
        thd = v[idx_v[i]]
        if kind[i] == 1:  # R_parent = R_placement Rj, Rj the rotation by th about the axis S[i, 3:]
            ux, uy, uz = S[i, 3], S[i, 4], S[i, 5]
            c, s = np.cos(th), np.sin(th)
            t = 1.0 - c
            j00, j01, j02 = c + ux * ux * t, ux * uy * t - uz * s, ux * uz * t + uy * s
            j10, j11, j12 = uy * ux * t + uz * s, c + uy * uy * t, uy * uz * t - ux * s
            j20, j21, j22 = uz * ux * t - uy * s, uz * uy * t + ux * s, c + uz * uz * t
            l00, l01, l02, l10, l11, l12, l20, l21, l22 = mat3_mul(R_placement, i, j00, j01, j02, j10, j11,
                                                                   j12, j20, j21, j22)
            px, py, pz = p_placement[i, 0], p_placement[i, 1], p_placement[i, 2]
        else:  # translation th along S[i, :3]
            l00, l01, l02 = R_placement[i, 0, 0], R_placement[i, 0, 1], R_placement[i, 0, 2]
            l10, l11, l12 = R_placement[i, 1, 0], R_placement[i, 1, 1], R_placement[i, 1, 2]
            l20, l21, l22 = R_placement[i, 2, 0], R_placement[i, 2, 1], R_placement[i, 2, 2]
            px = p_placement[i, 0] + th * (l00 * S[i, 0] + l01 * S[i, 1] + l02 * S[i, 2])
            py = p_placement[i, 1] + th * (l10 * S[i, 0] + l11 * S[i, 1] + l12 * S[i, 2])
            pz = p_placement[i, 2] + th * (l20 * S[i, 0] + l21 * S[i, 1] + l22 * S[i, 2])
        R_parent[i, 0, 0], R_parent[i, 0, 1], R_parent[i, 0, 2] = l00, l01, l02
        R_parent[i, 1, 0], R_parent[i, 1, 1], R_parent[i, 1, 2] = l10, l11, l12
        R_parent[i, 2, 0], R_parent[i, 2, 1], R_parent[i, 2, 2] = l20, l21, l22
        p_parent[i, 0], p_parent[i, 1], p_parent[i, 2] = px, py, pz
        pa = parent[i]
        for a in range(3):
            r0, r1, r2 = R_world[pa, a, 0], R_world[pa, a, 1], R_world[pa, a, 2]
            R_world[i, a, 0] = r0 * l00 + r1 * l10 + r2 * l20
            R_world[i, a, 1] = r0 * l01 + r1 * l11 + r2 * l21
            R_world[i, a, 2] = r0 * l02 + r1 * l12 + r2 * l22
            p_world[i, a] = p_world[pa, a] + r0 * px + r1 * py + r2 * pz
        _motion_to_child(v_body, pa, i, l00, l01, l02, l10, l11, l12, l20, l21, l22, px, py, pz)
        _motion_to_child(a_bias, pa, i, l00, l01, l02, l10, l11, l12, l20, l21, l22, px, py, pz)
        # a_bias += v_i x (S thd), with v_i the body's velocity including its own joint rate
        for a in range(6):
            v_body[i, a] += S[i, a] * thd
        s0, s1, s2 = S[i, 0] * thd, S[i, 1] * thd, S[i, 2] * thd
        s3, s4, s5 = S[i, 3] * thd, S[i, 4] * thd, S[i, 5] * thd
        l0, l1, l2 = cross3(v_body[i, 3], v_body[i, 4], v_body[i, 5], s0, s1, s2)
        m0, m1, m2 = cross3(v_body[i, 0], v_body[i, 1], v_body[i, 2], s3, s4, s5)
        n0, n1, n2 = cross3(v_body[i, 3], v_body[i, 4], v_body[i, 5], s3, s4, s5)
        a_bias[i, 0] += l0 + m0
        a_bias[i, 1] += l1 + m1
        a_bias[i, 2] += l2 + m2
        a_bias[i, 3] += n0
        a_bias[i, 4] += n1
        a_bias[i, 5] += n2




@njit(cache=True, fastmath=False)
def integrate_configuration(q, v, dt, out):  # pragma: no cover - compiled
    """The configuration manifold's exponential, out = q (+) v dt (``pin.integrate`` of a
    free-flyer chain with one-DOF joints; eq. 1 over a step with zeta held).

    With dq = v dt, the base moves by the SE(3) exponential of the body twist dq[:6],
    p <- p + R V(omega) v, quat <- quat (x) exp(omega/2) (renormalised; sign kept), and every joint
    by theta <- theta + dtheta. ``out`` may be ``q``. Oracle: ``pin.integrate``
    (tests/test_kinematics.py).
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
    c0, c1, c2 = cross3(wx, wy, wz, vx, vy, vz)
    d0, d1, d2 = cross3(wx, wy, wz, c0, c1, c2)
    p0, p1, p2 = vx + a * c0 + b * d0, vy + a * c1 + b * d1, vz + a * c2 + b * d2
    w, x, y, z = base_quat(q)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_rotation(w, x, y, z)
    out[0] = q[0] + r00 * p0 + r01 * p1 + r02 * p2
    out[1] = q[1] + r10 * p0 + r11 * p1 + r12 * p2
    out[2] = q[2] + r20 * p0 + r21 * p1 + r22 * p2
    e0, e1, e2, e3 = np.cos(0.5 * th), sh * wx, sh * wy, sh * wz
    n0, n1, n2, n3 = qmul(w, x, y, z, e0, e1, e2, e3)
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    if n0 * w + n1 * x + n2 * y + n3 * z < 0.0:
        nn = -nn
    set_base_quat(out, n0 / nn, n1 / nn, n2 / nn, n3 / nn)
    for i in range(7, q.shape[0]):
        out[i] = q[i] + v[i - 1] * dt
