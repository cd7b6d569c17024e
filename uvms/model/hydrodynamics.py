"""Hydrodynamic coefficients and forces of one rigid link: small pure functions.

Everything here works in a link's *hydrodynamic frame* h (FRD-like axes, x along the hull or
cylinder axis) in which the coefficients are given. SNAME notation (Fossen 2011, ch. 6-7):

* forces ``X Y Z K M N`` against velocities ``u v w p q r``;
* added-mass derivatives ``Xudot, Yvdot, Zqdot, ...`` are partials of the force, hence negative on
  the diagonal; the positive (semi-)definite added-mass matrix is ``M_A = -[derivatives]``;
* linear damping derivatives ``Yv, Nr, ...`` give the force ``tau = [derivatives] nu``, so the
  damping matrix in ``D nu`` is ``D_L = -[derivatives]``;
* quadratic derivatives ``Xuu`` (i.e. X_{u|u|}) give ``X = Xuu u |u|``.

Non-dimensional ("prime") derivatives are made dimensional with (rho/2) L^k: k = 3 + m + r for
added mass, k = 2 + m + r for linear damping and k = 2 + m + 2r for quadratic damping (the
velocity enters squared), where m = 1 if the force is a moment and r = 1 if the velocity is
angular. Speed-proportional ("linear") prime terms multiply the surge speed; uvms evaluates them
at a stated reference speed U_ref so that they form a constant linear D_L.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..compiled import njit, struct
from .conventions import skew
from .linalg import bias_wrench, cross3, matvec6

FORCES = "XYZKMN"
VELOCITIES = "uvwpqr"
_SNAME = re.compile(r"^([XYZKMN])([uvwpqr])(dot|\|?([uvwpqr])\|?)?$")


@dataclass(frozen=True)
class SnameTerm:
    """One parsed SNAME derivative name."""

    kind: str  # "added_mass", "linear" or "quadratic"
    row: int  # force index 0..5
    col: int  # velocity index 0..5

    @property
    def prime_exponent(self) -> int:
        """k in (rho/2) L^k for the prime system."""
        moment = int(self.row >= 3)
        rot = int(self.col >= 3)
        if self.kind == "added_mass":
            return 3 + moment + rot
        return 2 + moment + (2 * rot if self.kind == "quadratic" else rot)


def parse_sname(name: str) -> SnameTerm:
    """Parse ``Xudot`` / ``Yv`` / ``Xuu`` (or ``Xu|u|``); raises ValueError for anything else."""
    m = _SNAME.match(name)
    if m is None:
        raise ValueError(name)
    row, col = FORCES.index(m.group(1)), VELOCITIES.index(m.group(2))
    if m.group(3) == "dot":
        return SnameTerm("added_mass", row, col)
    if m.group(3) is None:
        return SnameTerm("linear", row, col)
    if m.group(4) != m.group(2):
        raise ValueError(name)  # only X_{u|u|}-type (self-quadratic) terms are supported
    return SnameTerm("quadratic", row, col)


def sname_matrix(coefficients: dict[str, float], kind: str, rho: float = 1025.0,
                 length: float | None = None, speed: float = 1.0) -> np.ndarray:
    """6x6 matrix of derivatives of one kind, dimensional, SNAME signs kept.

    Args:
        coefficients: SNAME name -> value. All must be of ``kind``.
        kind: "added_mass", "linear" or "quadratic".
        rho: Water density [kg/m^3] for the prime scaling.
        length: Reference length L [m]; None means the values are already dimensional.
        speed: Reference surge speed U_ref [m/s] multiplying prime linear terms.
    """
    out = np.zeros((6, 6))
    for name, value in coefficients.items():
        term = parse_sname(name)
        if term.kind != kind:
            raise ValueError(name)
        scale = 1.0
        if length is not None:
            scale = 0.5 * rho * length**term.prime_exponent
            if kind == "linear":
                scale *= speed
        out[term.row, term.col] = value * scale
    return out


def slender_cylinder_added_mass(radius: float, length: float, rho: float) -> np.ndarray:
    """Added mass of a slender cylinder at its centre, x along the axis (strip theory).

    Diagonal [0.1 m, pi rho r^2 l, pi rho r^2 l, 0, pi rho r^2 l^3/12, pi rho r^2 l^3/12] with
    m = rho pi r^2 l the displaced mass (surge: the usual 10 % approximation).
    """
    m2d = np.pi * rho * radius**2 * length
    return np.diag([0.1 * m2d, m2d, m2d, 0.0, m2d * length**2 / 12.0, m2d * length**2 / 12.0])


def ellipsoid_added_mass(a: float, b: float, rho: float) -> np.ndarray:
    """Added mass of a prolate spheroid (semi-axes a >= b = c, x along a), Lamb's k-factors.

    Fossen (2011) eq. 6.109-6.112; a sphere (a == b) gets 0.5 of its displaced mass in
    translation and none in rotation, and a spheroid close to one (eccentricity below
    :data:`SERIES_ECCENTRICITY`) Lamb's alpha0 and beta0 as their series in e^2.
    """
    m = 4.0 / 3.0 * np.pi * rho * a * b * b
    if a == b:
        return np.diag([0.5 * m] * 3 + [0.0] * 3)
    e = np.sqrt(1.0 - (b / a) ** 2)
    if e < SERIES_ECCENTRICITY:
        e = np.sqrt((a - b) * (a + b)) / a  # 1 - (b/a)^2 loses e^2's digits near a sphere
        # alpha0 = 2/3 - 4 e^2 S, beta0 = 2/3 + 2 e^2 S, S = sum_n>=1 e^(2n-2) / ((2n+1)(2n+3)):
        # the closed forms below cancel to a relative error of about 1e-16 / e^5 near a sphere
        S, term, n = 0.0, 1.0, 1
        while term > 1e-18 * S or n == 1:
            term = e ** (2 * n - 2) / ((2 * n + 1) * (2 * n + 3))
            S += term
            n += 1
        alpha0, beta0 = 2.0 / 3.0 - 4.0 * e * e * S, 2.0 / 3.0 + 2.0 * e * e * S
        # nr below with b^2 - a^2 = -a^2 e^2, b^2 + a^2 = a^2 (2 - e^2), beta0 - alpha0 = 6 e^2 S
        nr = 0.2 * a * a * e**4 * 6.0 * S / (2.0 - 6.0 * S * (2.0 - e * e)) * m
    else:
        log = np.log((1.0 + e) / (1.0 - e))
        alpha0 = 2.0 * (1.0 - e * e) / e**3 * (0.5 * log - e)
        beta0 = 1.0 / e**2 - (1.0 - e * e) / (2.0 * e**3) * log
        nr = 0.2 * (b * b - a * a) ** 2 * (alpha0 - beta0) / (
            2.0 * (b * b - a * a) + (b * b + a * a) * (beta0 - alpha0)) * m
    xu = alpha0 / (2.0 - alpha0) * m
    yv = beta0 / (2.0 - beta0) * m
    return np.diag([xu, yv, yv, 0.0, nr, nr])


SERIES_ECCENTRICITY = 0.5  # below: Lamb's alpha0, beta0 as series in e^2 (their closed forms cancel)


def motion_transform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """6x6 X with nu_h = X nu_j for a frame h at position p, axes R, in frame j ([lin; ang])."""
    X = np.zeros((6, 6))
    X[:3, :3] = R.T
    X[:3, 3:] = -R.T @ skew(p)
    X[3:, 3:] = R.T
    return X


def make_strips(x0: float, x1: float, n: int, rho: float, cd_y: float, cd_z: float,
                height: float, breadth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mid-point cross-flow drag strips on [x0, x1] of a link's hydrodynamic x-axis: centres, c_y
    and c_z [kg/m].

    A strip at x with transverse velocities v_y = v + x r and v_z = w - x q feels
    dY = -c_y v_y |v_y| and dZ = -c_z v_z |v_z| with c_y = rho/2 Cd_y h dx, c_z = rho/2 Cd_z b dx
    (h: height seen by sway, b: breadth seen by heave); its moments about the origin are
    M = -x dZ and N = x dY.
    """
    dx = (x1 - x0) / n
    x = x0 + dx * (np.arange(n) + 0.5)
    return x, np.full(n, 0.5 * rho * cd_y * height * dx), np.full(n, 0.5 * rho * cd_z * breadth * dx)


# -- the hydrodynamic terms of every link, summed over the body tree -----------------------------
# the terms of eq. (2) beyond M_RB (armature included), which a plant's ``parts`` selects
# (:func:`hydro_terms` sums the first three; RIGID_BODY, C_RB zeta + g, is
# :func:`uvms.model.dynamics.rigid_body_wrenches`)
ADDED_MASS, DAMPING, BUOYANCY, RIGID_BODY = 1, 2, 4, 8
ALL_PARTS = ADDED_MASS | DAMPING | BUOYANCY | RIGID_BODY


@struct
@dataclass(frozen=True)
class Hydro:
    """Every link's hydrodynamic data, in the frames the compiled sums read (built once).

    Per body (Pinocchio joint): ``MA`` the added mass of all its links in the body frame at its
    origin (X^T M_A X), ``has_MA``. Per hydrodynamic link l: ``body``, ``X`` (motion transform
    body -> hydrodynamic frame), ``DL``, ``dq`` (linear, quadratic damping in that frame), ``up``
    (= -rho g V, the buoyancy force along NED z), ``cb`` (centre of buoyancy in the body frame);
    per cross-flow strip: ``s_link`` (its link), ``s_x``, ``s_cy``, ``s_cz`` (see :func:`make_strips`).
    """

    MA: np.ndarray  # (nb, 6, 6)
    has_MA: np.ndarray  # (nb,) bool
    body: np.ndarray  # (nl,) int64
    X: np.ndarray  # (nl, 6, 6)
    DL: np.ndarray  # (nl, 6, 6)
    DU: np.ndarray  # (nl, 6, 6) per unit |u_r|: the speed-proportional terms
    dq: np.ndarray  # (nl, 6)
    up: np.ndarray  # (nl,)
    cb: np.ndarray  # (nl, 3)
    s_link: np.ndarray  # (ns,) int64
    s_x: np.ndarray
    s_cy: np.ndarray
    s_cz: np.ndarray

    @classmethod
    def build(cls, model: pin.Model, links, rho: float, g: float) -> Hydro:
        """From the :class:`~uvms.model.description.LinkHydro` entries of a description.

        Data of URDF links that Pinocchio merged into one body (fixed joints) are transformed
        into that body's joint frame here, once.
        """
        nb = model.njoints - 1
        MA = np.zeros((nb, 6, 6))
        body, X, DL, DU, dq, up, cb = [], [], [], [], [], [], []
        sl, sx, scy, scz = [], [], [], []
        for k, lh in enumerate(links):
            f = model.frames[model.getFrameId(lh.link, pin.BODY)]
            j, oMl = f.parentJoint, f.placement
            # hydrodynamic frame h in the joint frame
            Xk = motion_transform(oMl.rotation @ lh.R, oMl.translation + oMl.rotation @ lh.p)
            MA[j - 1] += Xk.T @ lh.added_mass @ Xk
            body.append(j - 1)
            X.append(Xk)
            DL.append(lh.linear_damping)
            DU.append(lh.speed_damping)
            dq.append(lh.quadratic_damping)
            up.append(-rho * g * lh.volume)
            cb.append(oMl.act(lh.center_of_buoyancy))
            sl.append(np.full(lh.strip_x.size, k, dtype=np.int64))
            sx.append(lh.strip_x)
            scy.append(lh.strip_cy)
            scz.append(lh.strip_cz)
        n = len(body)

        def cat(parts, dtype=float):
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)

        return cls(MA, np.array([bool(np.any(m)) for m in MA], dtype=np.bool_),
                   np.array(body, dtype=np.int64), np.array(X).reshape(n, 6, 6),
                   np.array(DL).reshape(n, 6, 6), np.array(DU).reshape(n, 6, 6), np.array(dq).reshape(n, 6),
                   np.array(up, dtype=float),
                   np.array(cb).reshape(n, 3), cat(sl, np.int64), cat(sx), cat(scy), cat(scz))


@struct
@dataclass(frozen=True)
class HydroWork:
    """Scratch of :func:`hydro_terms` (a step allocates nothing)."""

    v_rel: np.ndarray  # (nb, 6) body velocities relative to the water
    f_body: np.ndarray  # (nb, 6) body wrenches
    I_composite: np.ndarray  # (nb, 6, 6) composite inertias (of uvms.model.dynamics.dynamics)
    v_hydro: np.ndarray  # (nl, 6) link velocities in the hydrodynamic frames
    f_hydro: np.ndarray  # (nl, 6) link wrenches there
    scratch: np.ndarray  # (12,)

    @classmethod
    def build(cls, hydro: Hydro) -> HydroWork:
        nb, nl = hydro.MA.shape[0], hydro.body.size
        return cls(np.zeros((nb, 6)), np.zeros((nb, 6)), np.zeros((nb, 6, 6)), np.zeros((nl, 6)),
                   np.zeros((nl, 6)), np.zeros(12))


@njit(cache=True, fastmath=False, inline="always")
def hydro_terms(kin, hy, w, vc, ac, parts):  # pragma: no cover - compiled
    """Write every body's hydrodynamic wrench f_cor,i + f_dmp,i - f_buo,i into ``w.f_body`` (see
    :mod:`uvms.model.dynamics`, whose backward pass makes them generalized forces, and whose
    composite-rigid-body recursion adds M_A to M): the terms of eq. (2) beyond the rigid body,

        f_cor,i = M_A,i (a_bias,i - a_c,i) + nu_r,i x* (M_A,i nu_r,i)  (Kirchhoff, added mass),
        f_dmp,i = sum over its links l of X_l^T f_hydro,l  (:func:`_damping_wrenches`),
        f_buo,i = the buoyancy rho g V_l up at each link's centre of buoyancy,

    with nu_r,i = v_body,i - [R_i^T v_c; 0] and a_c,i = [R_i^T a_c - omega_i x R_i^T v_c; 0].
    Oracle: ``oracles.dynamics_terms``, which forms the same terms link by link in each link's
    hydrodynamic frame (tests/test_stages_against_oracles.py).

    ``parts`` selects the terms (:data:`ADDED_MASS`, :data:`DAMPING`, :data:`BUOYANCY`; the
    loop takes them all), on the placements of ``kin``; ``w`` is a :class:`HydroWork`; (vc, ac)
    the current's velocity and acceleration in NED.
    """
    R_world, a_bias, v_body = kin.R_world, kin.a_bias, kin.v_body
    MA, has_MA, h_body, X, up, cb = hy.MA, hy.has_MA, hy.body, hy.X, hy.up, hy.cb
    v_rel, f_body, v_hydro, f_hydro = w.v_rel, w.f_body, w.v_hydro, w.f_hydro
    added, damped, buoyant = parts & ADDED_MASS, parts & DAMPING, parts & BUOYANCY
    nb = v_body.shape[0]
    nl = h_body.shape[0]
    for i in range(nb):
        # R_i in scalars (R_world indexed in place): a view per body costs a reference-count pair
        r00, r01, r02 = R_world[i, 0, 0], R_world[i, 0, 1], R_world[i, 0, 2]
        r10, r11, r12 = R_world[i, 1, 0], R_world[i, 1, 1], R_world[i, 1, 2]
        r20, r21, r22 = R_world[i, 2, 0], R_world[i, 2, 1], R_world[i, 2, 2]
        # current in the body frame and its rate: [R^T vdot_c - omega x R^T v_c; 0]
        cx = r00 * vc[0] + r10 * vc[1] + r20 * vc[2]
        cy = r01 * vc[0] + r11 * vc[1] + r21 * vc[2]
        cz = r02 * vc[0] + r12 * vc[1] + r22 * vc[2]
        vx, vy, vz = v_body[i, 0] - cx, v_body[i, 1] - cy, v_body[i, 2] - cz
        rx, ry, rz = v_body[i, 3], v_body[i, 4], v_body[i, 5]
        v_rel[i, 0], v_rel[i, 1], v_rel[i, 2] = vx, vy, vz
        v_rel[i, 3], v_rel[i, 4], v_rel[i, 5] = rx, ry, rz
        if not (added and has_MA[i]):
            for a in range(6):
                f_body[i, a] = 0.0
            continue
        ox, oy, oz = cross3(rx, ry, rz, cx, cy, cz)
        g0 = a_bias[i, 0] - (r00 * ac[0] + r10 * ac[1] + r20 * ac[2] - ox)
        g1 = a_bias[i, 1] - (r01 * ac[0] + r11 * ac[1] + r21 * ac[2] - oy)
        g2 = a_bias[i, 2] - (r02 * ac[0] + r12 * ac[1] + r22 * ac[2] - oz)
        # added mass: M_A (Jdot zeta - current acceleration) + the Kirchhoff bias of M_A nu_r
        (f_body[i, 0], f_body[i, 1], f_body[i, 2], f_body[i, 3], f_body[i, 4],
         f_body[i, 5]) = bias_wrench(
            MA, i, g0, g1, g2, a_bias[i, 3], a_bias[i, 4], a_bias[i, 5], vx, vy, vz, rx, ry, rz)
    # over no link unless damped: a branch around the call would end the references to hy, v_rel
    # and v_hydro on one path only, which numba's pruning cannot pair off
    _damping_wrenches(hy, v_rel, v_hydro, f_hydro, nl if damped else 0)
    for l in range(nl):  # X and R_world indexed in place, as above
        j = h_body[l]
        if damped:
            f0, f1, f2 = f_hydro[l, 0], f_hydro[l, 1], f_hydro[l, 2]
            f3, f4, f5 = f_hydro[l, 3], f_hydro[l, 4], f_hydro[l, 5]
            for a in range(6):
                f_body[j, a] += (X[l, 0, a] * f0 + X[l, 1, a] * f1 + X[l, 2, a] * f2 + X[l, 3, a] * f3
                                 + X[l, 4, a] * f4 + X[l, 5, a] * f5)
        if buoyant:
            # buoyancy rho g V upward at the centre of buoyancy: minus its force on the body
            fx, fy, fz = R_world[j, 2, 0] * up[l], R_world[j, 2, 1] * up[l], R_world[j, 2, 2] * up[l]
            mx, my, mz = cross3(cb[l, 0], cb[l, 1], cb[l, 2], fx, fy, fz)
            f_body[j, 0] -= fx
            f_body[j, 1] -= fy
            f_body[j, 2] -= fz
            f_body[j, 3] -= mx
            f_body[j, 4] -= my
            f_body[j, 5] -= mz


@njit(cache=True, fastmath=False, inline="always")
def _damping_wrenches(hy, v_rel, v_hydro, f_hydro, n):  # pragma: no cover - compiled
    """The damping wrench f_hydro (resistance, LHS sense) of each of the first n links in its
    hydrodynamic frame, from the relative body velocities v_rel: (D_L + |u_h| D_U) nu_h + d_q nu_h
    |nu_h| + cross-flow strips, nu_h = X v_rel the link's velocity (``v_hydro``). Oracle: the
    damping term of ``oracles.dynamics_terms`` (its strips: ``oracles.strip_wrench``)."""
    h_body, X, DL, DU, dq = hy.body, hy.X, hy.DL, hy.DU, hy.dq
    s_link, s_x, s_cy, s_cz = hy.s_link, hy.s_x, hy.s_cy, hy.s_cz
    for l in range(n):
        j = h_body[l]
        # X, DL, DU indexed in place: a view per link costs a reference-count pair
        u0, u1, u2, u3, u4, u5 = matvec6(X, l, v_rel[j, 0], v_rel[j, 1], v_rel[j, 2], v_rel[j, 3],
                                         v_rel[j, 4], v_rel[j, 5])
        v_hydro[l, 0], v_hydro[l, 1], v_hydro[l, 2] = u0, u1, u2
        v_hydro[l, 3], v_hydro[l, 4], v_hydro[l, 5] = u3, u4, u5
        s_u = abs(u0)
        for a in range(6):
            f_hydro[l, a] = (dq[l, a] * v_hydro[l, a] * abs(v_hydro[l, a])
                             + (DL[l, a, 0] + s_u * DU[l, a, 0]) * u0
                             + (DL[l, a, 1] + s_u * DU[l, a, 1]) * u1
                             + (DL[l, a, 2] + s_u * DU[l, a, 2]) * u2
                             + (DL[l, a, 3] + s_u * DU[l, a, 3]) * u3
                             + (DL[l, a, 4] + s_u * DU[l, a, 4]) * u4
                             + (DL[l, a, 5] + s_u * DU[l, a, 5]) * u5)
    # cross-flow strips; a link's strips are consecutive, so their sums are kept in scalars and
    # written once per link (a read-modify-write of f_hydro per strip would chain them through
    # memory)
    ns = s_link.shape[0]
    s = 0
    while s < ns and s_link[s] < n:
        l = s_link[s]
        v1, v2, v4, v5 = v_hydro[l, 1], v_hydro[l, 2], v_hydro[l, 4], v_hydro[l, 5]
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
        f_hydro[l, 1] += sy
        f_hydro[l, 2] += sz
        f_hydro[l, 4] += sm
        f_hydro[l, 5] += sn
