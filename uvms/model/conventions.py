"""Frames, quaternions and Euler angles: the one place where conventions are converted.

Conventions (see README "Conventions"):
    * World frame NED, body frames FRD, gravity along +z.
    * Standalone quaternions (YAML, logs, public functions) are scalar first
      ``[eta, eps1, eps2, eps3]`` as in the paper; Pinocchio configuration vectors store them
      scalar last ``[x, y, z, w]``. :func:`quat_from_pin` and :func:`quat_to_pin` are the only
      converters, and :func:`base_quat` reads a configuration's quaternion in compiled code;
      nothing else in uvms reorders quaternion components.
    * Euler angles are roll-pitch-yaw (ZYX), Fossen's Theta_nb = [phi, theta, psi].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..compiled import njit
from ..exceptions import StateError


def skew(a: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrix S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def quat_from_pin(q_xyzw: np.ndarray) -> np.ndarray:
    """Pinocchio's scalar-last quaternion -> uvms' scalar-first ``[eta, eps]`` (the last axis
    of an array of them: rows of a log too)."""
    q = np.asarray(q_xyzw, dtype=float)
    return q[..., [3, 0, 1, 2]]


def quat_to_pin(q_wxyz: np.ndarray) -> np.ndarray:
    """uvms' scalar-first ``[eta, eps]`` -> Pinocchio's scalar-last ``[x, y, z, w]``."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def normalize_quat(q: np.ndarray, what: str = "quaternion") -> np.ndarray:
    """Unit quaternion from ``q``; raises :class:`StateError` for a zero (or non-finite) one."""
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if not np.isfinite(n) or n < 1e-9:
        raise StateError(f"{what}: a zero or non-finite quaternion {q.tolist()} cannot be normalized")
    return q / n


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix R_nb of a scalar-first unit quaternion (Fossen eq. 2.72)."""
    R = np.empty((3, 3))
    R.flat[:] = quat_rotation(*np.asarray(q, dtype=float))
    return R


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Scalar-first unit quaternion of a rotation matrix, with eta >= 0."""
    out = np.empty(4)
    rotation_to_quat(np.ascontiguousarray(R, dtype=float), out)
    return out


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """R_nb = Rz(psi) Ry(theta) Rx(phi) from roll, pitch, yaw [rad]."""
    return pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float))


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of R_nb (ZYX convention)."""
    out = np.empty(3)
    rotation_to_rpy(np.ascontiguousarray(R, dtype=float), out)
    return out


def rpy_to_quat(rpy: np.ndarray) -> np.ndarray:
    """Scalar-first quaternion from roll, pitch, yaw [rad]."""
    return matrix_to_quat(rpy_to_matrix(rpy))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of scalar-first quaternions."""
    return np.array(qmul(*np.asarray(a, dtype=float), *np.asarray(b, dtype=float)))


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """q* = [eta, -eps]."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


# -- compiled forms, used by the loop and by the functions above -------------------------------
@njit(cache=True, fastmath=False)
def base_quat(q):  # pragma: no cover - compiled
    """The base quaternion of a configuration q (Pinocchio layout) as scalars (w, x, y, z)."""
    return q[6], q[3], q[4], q[5]


@njit(cache=True, fastmath=False)
def set_base_quat(q, w, x, y, z):  # pragma: no cover - compiled
    """Write the base quaternion (w, x, y, z) into a configuration q (Pinocchio layout)."""
    q[3], q[4], q[5], q[6] = x, y, z, w


@njit(cache=True, fastmath=False)
def qmul(a0, a1, a2, a3, b0, b1, b2, b3):  # pragma: no cover - compiled
    """Hamilton product a (x) b of scalar-first quaternions given as scalars
    [a0 b0 - a_v . b_v; a0 b_v + b0 a_v + a_v x b_v] (Fossen eq. 2.84). Oracle:
    ``oracles.qmul``."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + b0 * a1 + a2 * b3 - a3 * b2,
            a0 * b2 + b0 * a2 + a3 * b1 - a1 * b3,
            a0 * b3 + b0 * a3 + a1 * b2 - a2 * b1)


@njit(cache=True, fastmath=False)
def quat_rotation(w, x, y, z):  # pragma: no cover - compiled
    """R (row-major, 9 scalars) of the unit quaternion w + x i + y j + z k (Fossen eq. 2.72).
    Oracle: ``oracles.quat_to_R`` (Pinocchio's ``Quaternion.toRotationMatrix``)."""
    return (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y))


@njit(cache=True, fastmath=False)
def rotation_to_quat(R, out):  # pragma: no cover - compiled
    """Scalar-first unit quaternion of R into ``out`` with eta >= 0 (Eigen's/Shepperd's method).
    Oracle: ``oracles.R_to_quat`` (Pinocchio's ``Quaternion(R)``)."""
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
    """Roll, pitch, yaw [rad] of R_nb = Rz(psi) Ry(theta) Rx(phi) into ``out`` (pitch in
    [-pi/2, pi/2]): theta = atan2(-r20, sqrt(r00^2 + r10^2)), phi = atan2(r21, r22),
    psi = atan2(r10, r00). Oracle: ``oracles.R_to_rpy`` (``pin.rpy.matrixToRpy``)."""
    out[1] = np.arctan2(-R[2, 0], np.sqrt(R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0]))
    out[0] = np.arctan2(R[2, 1], R[2, 2])
    out[2] = np.arctan2(R[1, 0], R[0, 0])
