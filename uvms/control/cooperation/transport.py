"""Object transport: the operation point is the carried object's frame (closed chain).

The object's desired pose (p_o,d, q_o,d) follows set-points through the reference models of
section 6.2 (the same ``position`` and ``orientation`` sections as the end-effector task), with
velocity v_o,d (NED) and body rate omega_o,d. From the object's actual pose (p_o, q_o) the scheme
forms one twist command of the object, with the feedback of eq. (9) at the object,

    v_c = v_o,d + K_P (p_o,d - p_o),    omega_c = R_o,d omega_o,d + K_O e_o,
    e_o = 2 sgn(eta) eps of q_o,d (x) q_o^*   (the rotation still to go, NED axes),

and gives robot i, which holds grasp frame g_i = (R_g, p_g) of the object
(:mod:`uvms.model.closed_chain`), the velocity of its grasp point in that rigid motion plus an
internal-wrench term, as its end-effector command (the end-effector task of eq. 14-18 in its
external-attitude mode, which asks J_i zeta_d = [v_d,i; omega_d,i] exactly):

    v_d,i = v_c + omega_c x (p_e,i - p_o) - k_f (f_int,i - f_d,i),
    omega_d,i = omega_c - k_m m_int,i,
    p_d,i = p_o,d + R_o,d p_g,    q_d,i = q_o,d (x) q_g     (logged, and the tasks' errors).

Why one twist, about the actual lever arms: the robots then ask for motions the grasp allows, so
their velocity errors agree. Why the internal-wrench term: internal wrenches W_int (the part of
the grasp wrenches that does not move the object) cause no motion, so no velocity error sees
them; the integral actions of two controllers on a rigid object drift along them unchecked
(measured on config/missions/transport.yaml without the term: a 30 N m twist of the pipe about
its axis builds up and saturates Eelume's joints for the whole run). With the term, each grasp
yields to its internal wrench (an admittance), and the controllers' integral actions turn the
velocity offsets into integral control of the internal force towards f_d,i (F_d towards the
grasps' centroid: a squeeze, > 0) and of the internal moments towards zero. k_f and k_m are
bounded above by the loop's stability (docs/transport.md gives the figures).

The object's pose is read from the simulated object (a pose measurement of the payload; not
affected by the robots' measurement noise).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import literal_unroll

from ...compiled import njit, struct
from ...config import Section
from ...model.conventions import matrix_to_quat, qmul, quat_rotation
from ...schema import Computed, Key, Schema
from ..references import (
    QuaternionReference,
    Schedule,
    VectorReference,
    attitude_reference_keys,
    quaternion_reference_step,
    read_pose_reference,
    vector_reference_keys,
    vector_reference_step,
)
from .base import CooperationScheme, advance, check_robots, references, register_cooperation


@struct
@dataclass(frozen=True)
class GraspTarget:
    """One grasping robot's end-effector position and the references the scheme writes into
    its end-effector task."""

    p_e: np.ndarray
    p_d: np.ndarray
    v_d: np.ndarray
    q_d: np.ndarray
    w_d: np.ndarray


@struct
@dataclass(frozen=True)
class TransportState:
    position: VectorReference  # p_o,d, v_o,d
    attitude: QuaternionReference  # q_o,d, omega_o,d
    targets: tuple  # GraspTarget per grasp, in the grasps' order
    R_g: np.ndarray  # (k, 3, 3) grasp frames in the object frame
    p_g: np.ndarray  # (k, 3)
    q_g: np.ndarray  # (k, 4)
    K: np.ndarray  # (6,) K_P, K_O [1/s]
    p_o: np.ndarray  # (3,) the object's position (the object's own array)
    q_o: np.ndarray  # (4,) its attitude, scalar first
    R_o: np.ndarray  # (3, 3) its rotation
    internal: np.ndarray  # (k, 6) the measured internal wrenches (the closed chain's array)
    force: np.ndarray  # (3,) k_f [m/(s N)], k_m [rad/(s N m)], F_d [N]
    dv: np.ndarray  # (k, 3) the internal-wrench terms [m/s]
    dw: np.ndarray  # (k, 3) [rad/s]
    quat_d: np.ndarray  # (4,) q_o,d with eta >= 0 (logged)


@njit(cache=True, fastmath=False)
def _force_terms(s):  # pragma: no cover - compiled
    """The internal-wrench terms of every grasp (module doc) into ``s.dv`` and ``s.dw``."""
    k = s.p_g.shape[0]
    kf, km, Fd, R, W = s.force[0], s.force[1], s.force[2], s.R_o, s.internal
    c0 = c1 = c2 = 0.0
    for i in range(k):
        c0 += s.p_g[i, 0] / k
        c1 += s.p_g[i, 1] / k
        c2 += s.p_g[i, 2] / k
    for i in range(k):
        # F_d towards the grasps' centroid
        d0, d1, d2 = c0 - s.p_g[i, 0], c1 - s.p_g[i, 1], c2 - s.p_g[i, 2]
        n = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        f = Fd / n if n > 0.0 else 0.0
        for a in range(3):
            target = f * (R[a, 0] * d0 + R[a, 1] * d1 + R[a, 2] * d2)
            s.dv[i, a] = -kf * (W[i, a] - target)
            s.dw[i, a] = -km * W[i, 3 + a]


@njit(cache=True, fastmath=False)
def _references(s):  # pragma: no cover - compiled
    """The object's twist command and every grasping robot's end-effector references (module
    doc)."""
    qd, wb, qo = s.attitude.out, s.attitude.omega, s.q_o
    sg = -1.0 if qd[0] < 0.0 else 1.0
    for a in range(4):
        s.quat_d[a] = sg * qd[a]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_rotation(qd[0], qd[1], qd[2], qd[3])
    # the attitude error in world axes: 2 eps of q_d (x) q_o^* (the shorter way)
    e0, e1, e2, e3 = qmul(s.quat_d[0], s.quat_d[1], s.quat_d[2], s.quat_d[3], qo[0], -qo[1], -qo[2], -qo[3])
    f = 2.0 if e0 >= 0.0 else -2.0
    po, vo, p = s.position.out, s.position.xd, s.p_o
    w0 = r00 * wb[0] + r01 * wb[1] + r02 * wb[2] + s.K[3] * f * e1
    w1 = r10 * wb[0] + r11 * wb[1] + r12 * wb[2] + s.K[4] * f * e2
    w2 = r20 * wb[0] + r21 * wb[1] + r22 * wb[2] + s.K[5] * f * e3
    v0 = vo[0] + s.K[0] * (po[0] - p[0])
    v1 = vo[1] + s.K[1] * (po[1] - p[1])
    v2 = vo[2] + s.K[2] * (po[2] - p[2])
    _force_terms(s)
    i = 0
    for t in literal_unroll(s.targets):
        pg, qg = s.p_g[i], s.q_g[i]
        t.p_d[0] = po[0] + r00 * pg[0] + r01 * pg[1] + r02 * pg[2]
        t.p_d[1] = po[1] + r10 * pg[0] + r11 * pg[1] + r12 * pg[2]
        t.p_d[2] = po[2] + r20 * pg[0] + r21 * pg[1] + r22 * pg[2]
        # the grasp point's velocity in the commanded rigid motion, about the actual lever arm
        x0, x1, x2 = t.p_e[0] - p[0], t.p_e[1] - p[1], t.p_e[2] - p[2]
        t.v_d[0] = v0 + w1 * x2 - w2 * x1 + s.dv[i, 0]
        t.v_d[1] = v1 + w2 * x0 - w0 * x2 + s.dv[i, 1]
        t.v_d[2] = v2 + w0 * x1 - w1 * x0 + s.dv[i, 2]
        t.w_d[0], t.w_d[1], t.w_d[2] = w0 + s.dw[i, 0], w1 + s.dw[i, 1], w2 + s.dw[i, 2]
        t.q_d[0], t.q_d[1], t.q_d[2], t.q_d[3] = qmul(s.quat_d[0], s.quat_d[1], s.quat_d[2], s.quat_d[3],
                                                      qg[0], qg[1], qg[2], qg[3])
        i += 1


@njit(cache=True, fastmath=False)
def _advance(s, dt):  # pragma: no cover - compiled
    vector_reference_step(s.position, dt)
    quaternion_reference_step(s.attitude, dt)


references.register(TransportState, _references)
advance.register(TransportState, _advance)

INTERNAL_FORCE = Schema("Internal force", (
    Key("target", "number", "F_d, the squeeze force each grasp holds towards the grasps' centroid (> 0: "
        "compression).", "N", 0.0),
    Key("gain", "number", "k_f: each grasp's velocity yields to its internal force error, >= 0.",
        "m/(s N)"),
    Key("moment_gain", "number", "k_m: each grasp's angular velocity yields to its internal moment, >= 0.",
        "rad/(s N m)", 0.0),
), "The optional internal-wrench term of `object_transport`.")


@register_cooperation("object_transport")
class ObjectTransport(CooperationScheme):
    """The robots that hold the mission's ``object`` move it to its set-points (module doc)."""

    needs_object: ClassVar[bool] = True
    attitude: ClassVar[bool] = True
    schema = Schema("Cooperation object_transport", (
        Key("type", "string", "The cooperation scheme (this table's)."),
        Key("robots", "list", "The robots that hold the object: exactly those of `object.grasps`. Each has "
            "an end_effector_configuration task without `position` or `orientation` of its own: the "
            "scheme gives both from the grasp.", items="string"),
        Key("gain_P", "number or numbers", "K_P, the feedback gain on the object's position error; >= 0.",
            "1/s", size="3"),
        Key("gain_O", "number or numbers", "K_O, the feedback gain on the object's attitude error (a "
            "rotation vector in NED); >= 0.", "1/s", Computed("gain_P"), size="3"),
        Key("position", "mapping", "The object's position reference p_o,d in NED: `target`, or "
            "`reference_model` + `schedule` (entries `target` or `initial`).", "",
            Computed("hold the initial position"),
            schema=Schema("Object position", vector_reference_keys(
                "the object position", "The object frame's origin in NED", "m", "3",
                "hold the initial position"))),
        Key("orientation", "mapping", "The object's attitude reference q_o,d: `rpy` / `rpy_deg` / "
            "`quaternion` / `initial`, or `reference_model` + `schedule`.", "",
            Computed("hold the initial attitude"),
            schema=Schema("Object orientation", attitude_reference_keys(
                "The object's attitude", "hold the initial attitude"))),
        Key("internal_force", "mapping", "Keeps the squeeze force of every pair of grasps near a set "
            "value.", "", Computed("none"), schema=INTERNAL_FORCE),
    ), "Cooperative transport of the mission's `object` (closed chain; docs/transport.md).")

    def __init__(self, robots: list[str], gain_P: np.ndarray, gain_O: np.ndarray, position: VectorReference,
                 orientation: QuaternionReference, force: tuple[float, float]) -> None:
        super().__init__(robots)
        self.gain_P, self.gain_O = np.asarray(gain_P, float), np.asarray(gain_O, float)
        self.position, self.orientation = position, orientation
        self.force = np.array(force, dtype=float)
        self._quat_d = np.array(orientation.out, dtype=float)
        self._grasps = None

    def attach_object(self, grasps) -> None:
        """The closed chain of the carried object (:class:`~uvms.model.closed_chain.Grasps`),
        its grasps in this scheme's robot order."""
        self._grasps = grasps

    def attach(self, ee_pos: list[np.ndarray], targets: list[tuple[np.ndarray, ...]]) -> None:
        g = self._grasps
        k = len(self.robots)
        q_g = np.array([matrix_to_quat(R) for R in g.R_g])
        tgt = tuple(GraspTarget(p, *t) for p, t in zip(ee_pos, targets, strict=True))
        kin = g.obj.kin
        self.state = TransportState(self.position, self.orientation, tgt, g.R_g, g.p_g, q_g,
                                    np.concatenate((self.gain_P, self.gain_O)), kin.ee_pos, kin.ee_quat,
                                    kin.ee_R,
                                    g.internal_wrench, self.force, np.zeros((k, 3)), np.zeros((k, 3)),
                                    self._quat_d)

    def schedules(self) -> list[Schedule]:
        return [self.position.schedule, self.orientation.schedule]

    def signals(self) -> dict[str, np.ndarray]:
        return {"object.pos_d": self.position.out, "object.quat_d": self._quat_d}

    @classmethod
    def from_yaml(cls, sec: Section, tasks: dict, carried=None) -> ObjectTransport:
        """``carried``: the mission's :class:`~uvms.sim.robot.ObjectSetup` (None: no object)."""
        if carried is None:
            raise sec.fail("type", "object_transport moves the mission's 'object': define one "
                           "(docs/transport.md)")
        names = sec.list("robots")
        robots = check_robots(sec, names, tasks, minimum=1)
        if sorted(robots) != sorted(carried.grasps):
            raise sec.fail("robots", f"expected the robots that hold the object ({sorted(carried.grasps)}), "
                           f"found {robots}")
        robots = list(carried.grasps)  # the closed chain's order
        for r in robots:
            if tasks[r].orientation_given:
                raise sec.fail("robots", f"robot '{r}': its end-effector task has an 'orientation' "
                               "reference, but a grasping robot's attitude reference comes from the grasp")
        gain_P = sec.vector("gain_P", 3, broadcast=True, min=0.0)
        gain_O = sec.vector("gain_O", 3, list(gain_P), broadcast=True, min=0.0)
        position, orientation = read_pose_reference(sec, carried.position, carried.quaternion, "the object")
        force = (0.0, 0.0, 0.0)
        if "internal_force" in sec:
            fs = sec.section("internal_force")
            force = (fs.number("gain", min=0.0), fs.number("moment_gain", 0.0, min=0.0),
                     fs.number("target", 0.0))
            fs.finish()
        return cls(robots, gain_P, gain_O, position, orientation, force)
