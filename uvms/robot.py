"""A UVMS on Pinocchio: kinematics, the dynamics of eq. (1)-(2) and the thrust matrix B(theta).

Equations of motion in the body-fixed quaternion form of the paper (eq. 1-2),

    xi_dot = J_xi(q) zeta,
    M(theta) zeta_dot + C(theta, zeta) zeta + D(theta, zeta) zeta + g(xi) = tau,

with xi = [p, quaternion, theta] stored in Pinocchio's layout and zeta = [v, omega, theta_dot]
(v, omega in the base frame; Pinocchio's free-flyer velocity). The terms:

* M = M_RB (CRBA) + sum_i J_i^T M_A,i J_i, J_i the body Jacobian of link body i in its own frame;
* C zeta = C_RB zeta (RNEA bias) + sum_i J_i^T [M_A,i (Jdot_i zeta - a_c,i) + C_A,i(nu_r,i) nu_r,i],
  C_A in Kirchhoff form, nu_r,i = nu_i - [R_i^T v_c; 0] the velocity relative to the water;
* D zeta = sum_i J_i^T Ad_i^T (D_L,i nu_h + d_q,i nu_h|nu_h| + cross-flow strips), evaluated in each
  link's hydrodynamic frame on the relative velocity nu_h = Ad_i nu_r,i;
* g = gravity at every centre of gravity (Pinocchio, gravity +z in NED) minus buoyancy
  rho g V_i acting upward at every centre of buoyancy.

Ocean current: irrotational, v_c(t) in NED. Added-mass forces act on the relative acceleration
nu_r_dot = nu_dot - a_c with a_c = [R^T vdot_c - omega x R^T v_c; 0] (Fossen 2011, sec. 10.3); the
rigid body itself does not feel the current.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import hydrodynamics as hd
from . import kernels
from .conventions import matrix_to_rpy, normalize_quat, quat_to_pin
from .description import RobotDescription, read_description
from .exceptions import RobotDescriptionError, StateError, ThrusterLayoutError, UrdfError

BASE_DOF_NAMES = ("u (surge)", "v (sway)", "w (heave)", "p (roll)", "q (pitch)", "r (yaw)")
CurrentLike = None | np.ndarray | Callable[[float], np.ndarray]


class Current:
    """Irrotational ocean current v_c(t) in NED [m/s]; constant or a function of time."""

    def __init__(self, current: CurrentLike = None) -> None:
        self._f = None
        self._v = np.zeros(3)
        if callable(current):
            self._f = current
        elif current is not None:
            self._v = np.asarray(current, dtype=float).reshape(3)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration at time t (central difference for a function)."""
        if self._f is None:
            return self._v, np.zeros(3)
        h = 1e-4
        v = np.asarray(self._f(t), dtype=float)
        a = (np.asarray(self._f(t + h)) - np.asarray(self._f(t - h))) / (2 * h)
        return v, a


@dataclass
class Terms:
    """The separate terms of eq. (2) at one state, all generalized forces of size nv."""

    M: np.ndarray
    M_RB: np.ndarray
    coriolis: np.ndarray  # C(theta, zeta) zeta: rigid body plus added mass
    damping: np.ndarray  # D(theta, zeta) zeta
    restoring: np.ndarray  # g(xi): gravity minus buoyancy


class Robot:
    """A UVMS model built from a :class:`RobotDescription`.

    Hydrodynamic data of URDF links that Pinocchio merged into one body (fixed joints) are
    transformed into that body's joint frame once, at construction; per step every link is
    handled in batched numpy arrays.
    """

    def __init__(self, desc: RobotDescription) -> None:
        self.description = desc
        self.name = desc.name
        try:
            model = pin.buildModelFromUrdf(str(desc.urdf_path), pin.JointModelFreeFlyer())
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad URDFs
            raise UrdfError(desc.urdf_path, "", f"Pinocchio cannot build the model: "
                            f"{str(exc).splitlines()[0]}") from None
        env = desc.environment
        model.gravity = pin.Motion(np.array([0.0, 0.0, env.gravity]), np.zeros(3))
        for jname, value in desc.armature.items():
            # reflected rotor inertia of the joint's actuator (gear ratio^2 x rotor inertia):
            # Pinocchio adds it to the diagonal of M in crba/computeAllTerms/aba
            model.armature[model.joints[model.getJointId(jname)].idx_v] = value
        self.model = model
        self.data = model.createData()
        self.nq, self.nv = model.nq, model.nv
        self.n_joints = model.nv - 6
        self.rho, self.g = env.water_density, env.gravity
        for j in range(2, model.njoints):
            if model.joints[j].nv != 1 or model.joints[j].nq != 1:  # continuous: nq = 2
                raise UrdfError(desc.urdf_path, f"joint '{model.names[j]}'",
                                "only revolute and prismatic joints are supported")
        self.joint_names = [model.names[j] for j in range(2, model.njoints)]
        self.dof_names = list(BASE_DOF_NAMES) + self.joint_names
        self.joint_lower = model.lowerPositionLimit[7:].copy()
        self.joint_upper = model.upperPositionLimit[7:].copy()
        self.joint_effort = model.effortLimit[6:].copy()

        ee = desc.end_effector
        if not model.existFrame(ee, pin.BODY):
            raise RobotDescriptionError(desc.yaml_path, "end_effector",
                                        f"'{ee}' is not a link of the URDF")
        self.ee_frame = model.getFrameId(ee, pin.BODY)  # a joint may share the name
        self._build_hydro()
        self._build_actuators()
        self._build_kernel_arrays()
        self._check_actuation()

    # -- construction -------------------------------------------------------------------------
    def _link_placement(self, link: str) -> tuple[int, pin.SE3]:
        fid = self.model.getFrameId(link, pin.BODY)
        f = self.model.frames[fid]
        return f.parentJoint, f.placement

    def _build_hydro(self) -> None:
        nb = self.model.njoints - 1  # bodies 1..njoints-1 (body 0 is the universe)
        self._MA = np.zeros((nb, 6, 6))
        joint, X, DL, dq, vol, cb = [], [], [], [], [], []
        sl, sx, scy, scz = [], [], [], []
        for k, lh in enumerate(self.description.links):
            j, oMl = self._link_placement(lh.link)
            # hydrodynamic frame h in the joint frame
            R_jh = oMl.rotation @ lh.R
            p_jh = oMl.translation + oMl.rotation @ lh.p
            Xk = hd.motion_transform(R_jh, p_jh)
            self._MA[j - 1] += Xk.T @ lh.added_mass @ Xk
            joint.append(j - 1)
            X.append(Xk)
            DL.append(lh.linear_damping)
            dq.append(lh.quadratic_damping)
            vol.append(lh.volume)
            cb.append(oMl.act(lh.center_of_buoyancy))
            sl.append(np.full(lh.strip_x.size, k, dtype=int))
            sx.append(lh.strip_x)
            scy.append(lh.strip_cy)
            scz.append(lh.strip_cz)
        n = len(joint)
        self._h_body = np.array(joint, dtype=int)
        self._h_X = np.array(X).reshape(n, 6, 6)
        self._h_DL = np.array(DL).reshape(n, 6, 6)
        self._h_dq = np.array(dq).reshape(n, 6)
        self._h_V = np.array(vol)
        self._h_cb = np.array(cb).reshape(n, 3)
        self._has_DL = bool(np.any(self._h_DL))
        self._strips = hd.CrossFlowStrips(
            np.concatenate(sl) if sl else np.zeros(0, int), np.concatenate(sx) if sx else np.zeros(0),
            np.concatenate(scy) if scy else np.zeros(0), np.concatenate(scz) if scz else np.zeros(0))
        self._has_MA = bool(np.any(self._MA))
        self.volume = float(self._h_V.sum())
        self.mass = float(sum(self.model.inertias[j].mass for j in range(1, self.model.njoints)))

    def _build_actuators(self) -> None:
        desc = self.description
        names, limits = [], []
        self._base_act = desc.base_actuation is not None
        if self._base_act:
            names += [f"base {n}" for n in ("X", "Y", "Z", "K", "M", "N")]
            limits += list(desc.base_actuation)
        th_body, th_f = [], []
        for t in desc.thrusters:
            j, oMl = self._link_placement(t.link)
            p = oMl.act(t.position)
            a = oMl.rotation @ t.axis
            th_body.append(j)
            th_f.append(np.concatenate((a, np.cross(p, a))))  # unit wrench in the joint frame
            names.append(t.name)
            limits.append(t.max_force)
        self._th_body = np.array(th_body, dtype=int)
        self._th_wrench = np.array(th_f).reshape(-1, 6)
        for j, name in enumerate(self.joint_names):
            names.append(f"joint {name}")
            limits.append(self.joint_effort[j])
        self.actuator_names = names
        self.actuator_limits = np.array(limits, dtype=float)
        self.n_actuators = len(names)
        self.n_thrusters = len(desc.thrusters)
        if np.any(~np.isfinite(self.actuator_limits)) or np.any(self.actuator_limits <= 0):
            bad = [n for n, lim in zip(names, self.actuator_limits, strict=True)
                   if not np.isfinite(lim) or lim <= 0]
            raise UrdfError(desc.urdf_path, f"joint limit effort of {bad}",
                            "expected a positive, finite <limit effort=...> for every actuated joint")

    def _build_kernel_arrays(self) -> None:
        """Constant arrays and work buffers of the compiled per-step kernels."""
        model = self.model
        nb = model.njoints - 1
        self._support = np.zeros((nb, self.nv), dtype=np.bool_)
        for j in range(1, model.njoints):
            for a in model.supports[j]:
                if a == 0:
                    continue
                jm = model.joints[a]
                self._support[j - 1, jm.idx_v:jm.idx_v + jm.nv] = True
        self._has_MA_body = np.array([bool(np.any(m)) for m in self._MA], dtype=np.bool_)
        self._up = -self.rho * self.g * self._h_V
        # body tree for the compiled recursions (kernels.body_kinematics and the tree sums)
        tree = kinematic_tree(model)
        self._fk_parent, self._fk_kind, self._fk_S = tree["parent"], tree["kind"], tree["S"]
        self._fk_R0, self._fk_p0 = tree["R0"], tree["p0"]
        self._fk_iq, self._fk_iv = tree["iq"], tree["iv"]
        self._Rw = np.zeros((nb, 3, 3))
        self._pw = np.zeros((nb, 3))
        self._Rl = np.zeros((nb, 3, 3))
        self._pl = np.zeros((nb, 3))
        self._A0 = np.zeros((nb, 6))
        self._Vb = np.zeros((nb, 6))
        self._f6 = np.zeros(6)
        self._th_body_idx = (self._th_body - 1).astype(np.int64)
        self._B = np.zeros((self.nv, self.n_actuators))
        if self._base_act:
            self._B[:6, :6] = np.eye(6)
        self._B[6:, self._B.shape[1] - self.n_joints:] = np.eye(self.n_joints)

    def compute(self, q: np.ndarray, v: np.ndarray) -> None:
        """One kinematics pass (``computeAllTerms``) and the per-body arrays the kernels read.

        Everything a step needs from Pinocchio (M_RB, nle, Jacobians) and the body placements,
        velocities and Jdot zeta are computed here once; :meth:`dynamics_from_data` and
        :meth:`thrust_matrix_from_data` then use them.
        """
        d = self.data
        pin.computeAllTerms(self.model, d, q, v)
        # the same placements and Jdot zeta as data.oMi / data.a, without one Python access per body
        kernels.body_kinematics(q, v, self._fk_parent, self._fk_kind, self._fk_S, self._fk_R0,
                                self._fk_p0, self._fk_iq, self._fk_iv, self._Rw, self._pw, self._Rl, self._pl,
                                self._A0, self._Vb)

    def _check_actuation(self) -> None:
        B = self.thrust_matrix(self.neutral())
        s = np.linalg.svd(B, compute_uv=False)
        tol = 1e-9 * max(1.0, s[0])
        rank = int(np.sum(s > tol))
        if rank < self.nv:
            U = np.linalg.svd(B)[0]
            dirs = []
            for col in U[:, rank:].T:
                i = int(np.argmax(np.abs(col)))
                dirs.append(self.dof_names[i])
            raise ThrusterLayoutError(
                self.description.yaml_path, "thrusters",
                f"B(theta) at the neutral configuration has rank {rank} < {self.nv}; "
                f"uncontrolled directions (dominant DOF): {sorted(set(dirs))}")

    # -- configurations -----------------------------------------------------------------------
    def neutral(self) -> np.ndarray:
        """Base at the origin, level, joints at zero (clipped into their limits)."""
        q = pin.neutral(self.model)
        q[7:] = np.clip(0.0, self.joint_lower, self.joint_upper)
        return q

    def configuration(self, position=(0.0, 0.0, 0.0), quaternion=(1.0, 0.0, 0.0, 0.0),
                      joints=None) -> np.ndarray:
        """q in Pinocchio layout from a position [m], a scalar-first quaternion and joint angles."""
        q = self.neutral()
        q[:3] = position
        q[3:7] = quat_to_pin(normalize_quat(np.asarray(quaternion, dtype=float),
                                            f"{self.name}: base quaternion"))
        if joints is not None:
            joints = np.asarray(joints, dtype=float)
            if joints.shape != (self.n_joints,):
                raise StateError(f"{self.name}: expected {self.n_joints} joint values, "
                                 f"found {joints.size}")
            q[7:] = joints
        return q

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise StateError(f"{self.name}: expected a configuration of size {self.nq}, found {q.shape}")
        normalize_quat(q[3:7], f"{self.name}: base quaternion")
        return q

    # -- kinematics ---------------------------------------------------------------------------
    def end_effector_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position in NED [m] and rotation R_ne."""
        pin.framesForwardKinematics(self.model, self.data, q)
        M = self.data.oMf[self.ee_frame]
        return M.translation.copy(), M.rotation.copy()

    def end_effector_jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x nv Jacobian, rows [linear; angular] in world axes, mapping zeta."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, self.ee_frame,
                                    pin.LOCAL_WORLD_ALIGNED).copy()

    @staticmethod
    def base_rotation(q: np.ndarray) -> np.ndarray:
        return pin.Quaternion(q[3:7]).normalized().toRotationMatrix()

    def base_rpy(self, q: np.ndarray) -> np.ndarray:
        """Roll, pitch, yaw of the base [rad]."""
        return matrix_to_rpy(self.base_rotation(q))

    # -- dynamics -----------------------------------------------------------------------------
    def _body_arrays(self):
        d = self.data
        nb = self.model.njoints - 1
        R = np.empty((nb, 3, 3))
        V = np.empty((nb, 6))
        A = np.empty((nb, 6))
        J = np.empty((nb, 6, self.nv))
        for i in range(nb):
            R[i] = d.oMi[i + 1].rotation
            V[i] = d.v[i + 1].vector
            A[i] = d.a[i + 1].vector
            J[i] = pin.getJointJacobian(self.model, d, i + 1, pin.LOCAL)
        return R, V, A, J

    def _evaluate(self, q: np.ndarray, v: np.ndarray, vc: np.ndarray, ac: np.ndarray,
                  separate: bool = False):
        """M and the force terms at (q, v) for a current (vc, ac) in NED; one kinematics pass."""
        if separate:
            pin.computeAllTerms(self.model, self.data, q, v)
            return self._dynamics_numpy(q, vc, ac)
        self.compute(q, v)
        return self.dynamics_from_data(q, vc, ac)

    def dynamics_from_data(self, q: np.ndarray, vc: np.ndarray, ac: np.ndarray):
        """M and h = C zeta + D zeta + g after :meth:`compute` (q, v), compiled kernel.

        The simulation calls this after the controller has read the same kinematics, so one
        Pinocchio pass serves the whole step.
        """
        M = self.data.M.copy()
        h = self.data.nle.copy()
        kernels.hydro_terms(self._fk_parent, self._fk_iv, self._fk_S, self._Rl, self._pl, self._Rw, self._A0,
                            self._Vb, np.asarray(vc, float),
                            np.asarray(ac, float), self._MA, self._has_MA_body, self._h_body,
                            self._h_X, self._h_DL, self._h_dq, self._up, self._h_cb,
                            self._strips.link, self._strips.x, self._strips.c_y, self._strips.c_z, M, h)
        return M, h

    def _dynamics_numpy(self, q: np.ndarray, vc: np.ndarray, ac: np.ndarray) -> Terms:
        """Reference implementation of every term in numpy (inspection and tests)."""
        M_RB = self.data.M
        R, V, A0, J = self._body_arrays()
        Vr = V.copy()
        Ac = np.zeros_like(V)
        if np.any(vc) or np.any(ac):
            vc_b = np.einsum("nji,j->ni", R, vc)
            Vr[:, :3] -= vc_b
            Ac[:, :3] = np.einsum("nji,j->ni", R, ac) - np.cross(V[:, 3:], vc_b)
        # added mass: bias force on every body (its J zeta_dot part goes into M)
        M = M_RB.copy()
        f_cor = np.zeros_like(V)
        if self._has_MA:
            M += np.einsum("nak,nab,nbl->kl", J, self._MA, J)
            f_cor = np.einsum("nab,nb->na", self._MA, A0 - Ac) + hd.kirchhoff_bias(self._MA, Vr)
        # damping in each link's hydrodynamic frame, on the relative velocity
        f_dmp = np.zeros_like(V)
        f_buo = np.zeros_like(V)
        if self._h_body.size:
            Vh = np.einsum("nab,nb->na", self._h_X, Vr[self._h_body])
            fh = self._h_dq * Vh * np.abs(Vh)
            if self._has_DL:
                fh += np.einsum("nab,nb->na", self._h_DL, Vh)
            if self._strips.link.size:
                fh -= hd.cross_flow_wrench(self._strips, Vh)
            fj = np.einsum("nba,nb->na", self._h_X, fh)
            np.add.at(f_dmp, self._h_body, fj)
            # buoyancy rho g V upward (-z NED) at the centre of buoyancy, as a force on the body
            up = -self.rho * self.g * self._h_V
            flin = R[self._h_body, 2, :] * up[:, None]  # R^T [0, 0, up]
            fb = np.concatenate((flin, np.cross(self._h_cb, flin)), axis=1)
            np.add.at(f_buo, self._h_body, fb)
        grav = pin.computeGeneralizedGravity(self.model, self.data, q)
        return Terms(
            M=M, M_RB=M_RB.copy(),
            coriolis=self.data.nle - grav + np.einsum("nak,na->k", J, f_cor),
            damping=np.einsum("nak,na->k", J, f_dmp),
            restoring=grav - np.einsum("nak,na->k", J, f_buo),
        )

    def terms(self, q: np.ndarray, v: np.ndarray, current: CurrentLike | Current = None,
              t: float = 0.0) -> Terms:
        """The separate terms of eq. (2) at (q, v), for inspection and tests."""
        vc, ac = _current(current)(t)
        return self._evaluate(self.check_configuration(q), np.asarray(v, float), vc, ac, True)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(theta) = M_RB + M_A, nv x nv, symmetric positive definite."""
        return self.terms(q, np.zeros(self.nv)).M

    def rigid_body_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self.terms(q, np.zeros(self.nv)).M_RB

    def coriolis(self, q, v, current: CurrentLike | Current = None, t: float = 0.0) -> np.ndarray:
        """C(theta, zeta) zeta, rigid body plus added mass, relative to the current."""
        return self.terms(q, v, current, t).coriolis

    def damping(self, q, v, current: CurrentLike | Current = None, t: float = 0.0) -> np.ndarray:
        """D(theta, zeta) zeta on the velocity relative to the water."""
        return self.terms(q, v, current, t).damping

    def restoring(self, q) -> np.ndarray:
        """g(xi): gravity at the centres of gravity minus buoyancy at the centres of buoyancy."""
        return self.terms(q, np.zeros(self.nv)).restoring

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         current: CurrentLike | Current = None, t: float = 0.0) -> np.ndarray:
        """zeta_dot from eq. (2) for generalized forces tau (nv) [N, Nm]."""
        vc, ac = _current(current)(t)
        M, h = self._evaluate(q, v, vc, ac)
        return kernels.solve_spd(M, tau - h)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, vc: np.ndarray,
                     ac: np.ndarray) -> np.ndarray:
        """forward_dynamics for a current already evaluated (the simulation's inner call)."""
        M, h = self._evaluate(q, v, vc, ac)
        return kernels.solve_spd(M, tau - h)

    # -- actuation ----------------------------------------------------------------------------
    def thrust_matrix(self, q: np.ndarray) -> np.ndarray:
        """B(theta), nv x n_actuators: tau = B u for thruster forces [N] and joint torques [Nm]."""
        self.compute(q, np.zeros(self.nv))
        return self.thrust_matrix_from_data()

    def thrust_matrix_from_data(self) -> np.ndarray:
        """B(theta) at the placements of the last :meth:`compute` (returns an internal buffer)."""
        c0 = 6 if self._base_act else 0
        kernels.thrust_columns(self._fk_parent, self._fk_iv, self._fk_S, self._Rl, self._pl,
                               self._th_body_idx, self._th_wrench, self._B, c0, self._f6)
        return self._B

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.joint_lower, self.joint_upper


def kinematic_tree(model: pin.Model) -> dict[str, np.ndarray]:
    """The body tree of a free-flyer model with one-DOF joints, as the compiled recursions read it.

    Body i is Pinocchio's joint i + 1 (body 0 the free-flyer base). Per body: ``parent`` (body
    index; 0 for body 0 too), ``kind`` (1 revolute, 2 prismatic), ``S`` (motion subspace
    [linear; angular] in the body frame), ``R0``, ``p0`` (joint placement in the parent) and
    ``iq``, ``iv`` (index of its joint in q and in zeta). Parents precede children, as in
    Pinocchio, which the backward passes rely on.
    """
    nb = model.njoints - 1
    tree = {"parent": np.zeros(nb, dtype=np.int64), "kind": np.zeros(nb, dtype=np.int64),
            "S": np.zeros((nb, 6)), "R0": np.zeros((nb, 3, 3)), "p0": np.zeros((nb, 3)),
            "iq": np.zeros(nb, dtype=np.int64), "iv": np.zeros(nb, dtype=np.int64)}
    d0 = model.createData()
    pin.computeJointJacobians(model, d0, pin.neutral(model))
    for j in range(2, model.njoints):
        jm = model.joints[j]
        i = j - 1
        tree["parent"][i] = model.parents[j] - 1
        S = pin.getJointJacobian(model, d0, j, pin.LOCAL)[:, jm.idx_v]
        tree["S"][i] = S
        tree["kind"][i] = 1 if np.linalg.norm(S[3:]) > 0.5 else 2
        tree["R0"][i] = model.jointPlacements[j].rotation
        tree["p0"][i] = model.jointPlacements[j].translation
        tree["iq"][i], tree["iv"][i] = jm.idx_q, jm.idx_v
    return tree


def _current(current: CurrentLike | Current) -> Current:
    return current if isinstance(current, Current) else Current(current)


def load_robot(path: str | Path) -> Robot:
    """Load a robot directory (or robot.yaml), validated; see :mod:`uvms.description`."""
    return Robot(read_description(path))
