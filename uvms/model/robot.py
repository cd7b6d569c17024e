"""A UVMS on Pinocchio: its model, kinematics, the dynamics of eq. (1)-(2) and B(theta).

:class:`Robot` is the model (built once from a description) and the public API. Every function
of it runs the code the closed loop runs: the compiled kinematics (:mod:`uvms.model.kinematics`),
dynamics (:mod:`uvms.model.dynamics`), hydrodynamics (:mod:`uvms.model.hydrodynamics`) and
actuators (:mod:`uvms.model.actuators`), on a workspace of its own (:attr:`Robot.plant`). A
simulation makes one workspace per robot (:meth:`Robot.new_plant`). Pinocchio builds the model
from the URDF; ``tests/`` checks the compiled functions against its algorithms.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import RobotDescriptionError, StateError, ThrusterLayoutError, UrdfError
from .actuators import Actuators, thrust_matrix
from .conventions import matrix_to_rpy, normalize_quat, quat_from_pin, quat_to_matrix, quat_to_pin
from .description import RobotDescription, read_description
from .dynamics import Plant, acceleration_at, dynamics
from .hydrodynamics import ADDED_MASS, ALL_PARTS, BUOYANCY, DAMPING, RIGID_BODY, Hydro
from .kinematics import Kinematics, body_kinematics, ee_jacobian, update
from .tree import kinematic_tree

BASE_DOF_NAMES = ("u (surge)", "v (sway)", "w (heave)", "p (roll)", "q (pitch)", "r (yaw)")
CurrentLike = None | np.ndarray | Callable[[float], np.ndarray]


@contextmanager
def native_stderr():
    """Hold what C++ code (urdfdom inside Pinocchio) writes to the process's stderr, so that its
    ``Error:`` lines do not reach the terminal ahead of uvms's one-line message; yields a function
    that returns the first line held (or "")."""
    held: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no file descriptor 2 (an embedding without one): nothing to hold
        yield lambda: ""
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lambda: held[0] if held else ""
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines = [x.strip() for x in tmp.read().decode("utf-8", "replace").splitlines() if x.strip()]
            held += [x.removeprefix("Error:").strip() for x in lines]


def _numbers(x, what: str, size: int | None = None) -> np.ndarray:
    """``x`` as a float array (the same array if it is one), of ``size`` numbers if given; else
    a :class:`StateError` naming ``what``."""
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):  # not numbers, or ragged
        raise StateError(f"{what}: expected numbers, found {x!r}") from None
    if size is not None and x.shape != (size,):
        raise StateError(f"{what}: expected {size} numbers, found shape {x.shape}")
    return x


def _finite(x, size: int, what: str) -> np.ndarray:
    """An array of ``size`` finite numbers, or a :class:`StateError` naming ``what``."""
    x = _numbers(x, what, size)
    if not np.all(np.isfinite(x)):
        raise StateError(f"{what} has non-finite entries: {x.tolist()}")
    return x


class Current:
    """Irrotational ocean current v_c(t) in NED [m/s]; constant or a function of time. A current
    of another size than 3, or non-finite (a function's value at t included), is a
    :class:`StateError`."""

    def __init__(self, current: CurrentLike = None) -> None:
        self._f = None
        self._v = np.zeros(3)
        if callable(current):
            self._f = current
        elif current is not None:
            self._v = _finite(current, 3, "current velocity")

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration at time t (central difference for a function)."""
        if self._f is None:
            return self._v, np.zeros(3)
        h = 1e-4
        v = _finite(self._f(t), 3, f"current velocity at t = {t}")
        after, before = (_finite(self._f(s), 3, f"current velocity at t = {s}") for s in (t + h, t - h))
        a = (after - before) / (2 * h)
        return v, a


@dataclass
class Terms:
    """The separate terms of eq. (2) at one state, all generalized forces of size nv."""

    M: np.ndarray
    M_RB: np.ndarray
    coriolis: np.ndarray  # C(theta, zeta) zeta: rigid body plus added mass
    damping: np.ndarray  # D(theta, zeta) zeta
    restoring: np.ndarray  # g(xi): gravity minus buoyancy


@dataclass(frozen=True)
class Mismatch:
    """Plant-model mismatch: scale factors on the parameters of the simulated plant, so that the
    controllers, tuned on the nominal description, face another robot (robustness studies).

    Attributes:
        added_mass: on every link's added mass M_A (and so on its Coriolis term C_A).
        damping: on the linear, quadratic and cross-flow damping.
        mass: on every link's mass and rotational inertia (same centre of gravity): M_RB, C_RB
            and gravity; not on the joints' armature (a motor's property).
        buoyancy: on every link's displaced volume as buoyancy sees it (the centre stays).
    """

    added_mass: float = 1.0
    damping: float = 1.0
    mass: float = 1.0
    buoyancy: float = 1.0

    @property
    def nominal(self) -> bool:
        return (self.added_mass, self.damping, self.mass, self.buoyancy) == (1.0, 1.0, 1.0, 1.0)

    def model(self, model: pin.Model) -> pin.Model:
        """A copy of a Pinocchio model with every body's inertia scaled by ``mass``."""
        out = pin.Model(model)
        for j in range(1, out.njoints):
            inertia = out.inertias[j]
            out.inertias[j] = pin.Inertia(inertia.mass * self.mass, inertia.lever.copy(),
                                          inertia.inertia * self.mass)
        return out

    def hydro(self, hydro: Hydro) -> Hydro:
        """A copy of hydrodynamic data with added mass, damping and buoyancy scaled."""
        return replace(hydro, MA=hydro.MA * self.added_mass, DL=hydro.DL * self.damping,
                       DU=hydro.DU * self.damping, dq=hydro.dq * self.damping, s_cy=hydro.s_cy * self.damping,
                       s_cz=hydro.s_cz * self.damping, up=hydro.up * self.buoyancy)


class Robot:
    """A UVMS model built from a :class:`RobotDescription`."""

    def __init__(self, desc: RobotDescription, checks: bool = True) -> None:
        """Args:
            desc: the validated description.
            checks: check that M(theta) is positive definite and B(theta) has full rank at the
                neutral configuration. Only the first run's compile helper
                (:mod:`uvms.app.first_compile`) leaves them out: its parent process makes them,
                and they compile the dynamics that the helper would otherwise compile twice.
        """
        self.description = desc
        self.name = desc.name
        try:
            with native_stderr() as said:
                # from the text the description read: the file is read once
                model = pin.buildModelFromXML(desc.urdf.text, pin.JointModelFreeFlyer())
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad URDFs
            why = said() or str(exc).splitlines()[0]
            raise UrdfError(desc.urdf_path, "", f"Pinocchio cannot build the model: {why}") from None
        env = desc.environment
        model.gravity = pin.Motion(np.array([0.0, 0.0, env.gravity]), np.zeros(3))
        for jname, value in desc.armature.items():
            # reflected rotor inertia of the joint's actuator (gear ratio^2 x rotor inertia): the
            # plant copies it onto the diagonal of M (uvms.model.dynamics.Plant.armature), as
            # Pinocchio's crba, computeAllTerms and aba add it in the tests' oracles
            model.armature[model.joints[model.getJointId(jname)].idx_v] = value
        self.model = model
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
        self.tree = kinematic_tree(model)
        self.hydro = Hydro.build(model, desc.links, self.rho, self.g)
        self.actuators = Actuators.build(model, desc.thrusters, desc.base_actuation, self.joint_names,
                                         self.joint_effort)
        limits = self.actuators.limits
        if np.any(~np.isfinite(limits)) or np.any(limits <= 0):
            bad = [n for n, lim in zip(self.actuator_names, limits, strict=True)
                   if not np.isfinite(lim) or lim <= 0]
            raise UrdfError(desc.urdf_path, f"joint limit effort of {bad}",
                            "expected a positive, finite <limit effort=...> for every actuated joint")
        self.volume = float(sum(lh.volume for lh in desc.links))
        self.mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
        self.plant = self.new_plant()  # the workspace of this object's own functions
        if checks:
            self._check_actuation()
            self._check_inertia()

    # -- workspaces ---------------------------------------------------------------------------
    def new_plant(self, q: np.ndarray | None = None, v: np.ndarray | None = None, *,
                  mismatch: Mismatch | None = None, water=None) -> Plant:
        """A workspace of its own (kinematics, dynamics and B buffers) whose
        state is the arrays ``q`` and ``v`` (kept, not copied; default: the neutral state).

        Args:
            mismatch: scale factors that make the plant another robot than the nominal one
                (the controllers keep the nominal); None: the nominal plant.
            water: a :class:`~uvms.model.water.Water` whose current the plant feels (its arrays
                are shared); None: still water of its own.
        """
        q = self.neutral() if q is None else q
        v = np.zeros(self.nv) if v is None else v
        self.check_configuration(q)
        self._vector(v, "velocity zeta")
        model, hydro = self.model, self.hydro
        if mismatch is not None and not mismatch.nominal:
            model, hydro = mismatch.model(self.model), mismatch.hydro(self.hydro)
        kin = self.new_kinematics(q, v)
        vc, ac = (water.vc, water.ac) if water is not None else (None, None)
        return Plant.build(model, kin, hydro, self.actuators.copy(), vc, ac)

    def new_kinematics(self, q: np.ndarray, v: np.ndarray) -> Kinematics:
        """Kinematics buffers over the arrays (q, v) (kept, not copied)."""
        self.check_configuration(q)
        self._vector(v, "velocity zeta")
        frame = self.model.frames[self.ee_frame]
        return Kinematics.build(self.tree, frame.parentJoint - 1, frame.placement.rotation,
                                frame.placement.translation, q, v)

    def _at(self, q: np.ndarray, v: np.ndarray | None = None, current=None, t: float = 0.0) -> Plant:
        """The own workspace at (q, v) after the kinematics update."""
        p = self.plant
        p.kin.q[:] = self.check_configuration(q)
        p.kin.v[:] = 0.0 if v is None else self._vector(v, "velocity zeta")
        try:
            p.vc[:], p.ac[:] = _current(current)(t)
        except StateError as exc:
            raise StateError(f"{self.name}: {exc}") from None
        update(p.kin.ref)
        return p

    # -- construction checks ------------------------------------------------------------------
    def _check_inertia(self) -> None:
        """M(theta) (rigid body, armature and added mass) positive definite at the neutral
        configuration: a joint that moves no mass and no added mass would make eq. (2) singular,
        and the run would fail mid-way."""
        M = self.mass_matrix(self.neutral())
        d = np.diag(M)
        scale = float(np.abs(d).max())
        weak = [self.dof_names[i] for i in range(self.nv) if d[i] <= 1e-12 * scale]
        if not weak:
            try:
                np.linalg.cholesky(M)
                return
            except np.linalg.LinAlgError:
                weak = ["(coupled)"]
        raise UrdfError(self.description.urdf_path, "inertial", f"M(theta) is singular: {', '.join(weak)} "
                        "move(s) no mass, inertia or added mass; give the links they carry an <inertial> "
                        "(or the joint an armature in robot.yaml)")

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
        q[:3] = _numbers(position, f"{self.name}: base position", 3)
        q[3:7] = quat_to_pin(normalize_quat(_numbers(quaternion, f"{self.name}: base quaternion", 4),
                                            f"{self.name}: base quaternion"))
        if joints is not None:
            joints = _numbers(joints, f"{self.name}: joint values")
            if joints.shape != (self.n_joints,):
                raise StateError(f"{self.name}: expected {self.n_joints} joint values, found {joints.size}")
            q[7:] = joints
        return self.check_configuration(q)

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """q as a float array (the same array if it is one); a :class:`StateError` naming the
        robot and the entries if it has another size than nq, a non-finite entry (base position,
        quaternion or a joint) or a zero quaternion."""
        q = _numbers(q, f"{self.name}: configuration")
        if q.shape != (self.nq,):
            raise StateError(f"{self.name}: expected a configuration of size {self.nq}, found {q.shape}")
        normalize_quat(q[3:7], f"{self.name}: base quaternion")
        bad = ~np.isfinite(q)
        if bad.any():
            names = ["base position"] * 3 + ["base quaternion"] * 4 + [f"joint '{n}'"
                                                                       for n in self.joint_names]
            raise StateError(f"{self.name}: the configuration has non-finite entries "
                             f"({', '.join(dict.fromkeys(names[i] for i in np.flatnonzero(bad)))})")
        return q

    # -- kinematics ---------------------------------------------------------------------------
    def kinematics(self, q: np.ndarray, v: np.ndarray | None = None) -> Kinematics:
        """The :class:`Kinematics` at (q, v), end-effector Jacobian included: the loop's own
        computation. Its arrays belong to this robot's workspace: the next call overwrites them."""
        p = self._at(q, v)
        ee_jacobian(p.kin.ref)
        return p.kin

    def body_placements(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every body's placement in NED at q: rotations (nb x 3 x 3) and positions (nb x 3), body
        i being Pinocchio's joint i + 1 (copies)."""
        p = self.plant
        p.kin.q[:] = self.check_configuration(q)
        body_kinematics(p.kin.ref, p.kin.q, p.kin.v)
        return p.kin.R_world.copy(), p.kin.p_world.copy()

    def end_effector_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position in NED [m] and rotation R_ne."""
        kin = self._at(q).kin
        return kin.ee_pos.copy(), kin.ee_R.copy()

    def end_effector_jacobian(self, q: np.ndarray) -> np.ndarray:
        """6 x nv Jacobian, rows [linear; angular] in world axes, mapping zeta."""
        return self.kinematics(q).ee_J.copy()

    def base_rotation(self, q: np.ndarray) -> np.ndarray:
        """R_nb of the base of configuration q."""
        q = self.check_configuration(q)
        return quat_to_matrix(quat_from_pin(q[3:7]) / np.linalg.norm(q[3:7]))

    def base_rpy(self, q: np.ndarray) -> np.ndarray:
        """Roll, pitch, yaw of the base [rad]."""
        return matrix_to_rpy(self.base_rotation(q))

    # -- dynamics -----------------------------------------------------------------------------
    def terms(self, q: np.ndarray, v: np.ndarray, current: CurrentLike | Current = None,
              t: float = 0.0) -> Terms:
        """The separate terms of eq. (2) at (q, v), for inspection and tests.

        The loop's own functions, each part taken alone
        (:data:`~uvms.model.hydrodynamics.ADDED_MASS`, ``DAMPING``, ``BUOYANCY``, ``RIGID_BODY``;
        none: M_RB with the armature); the rigid gravity, which the loop sums with C_RB zeta, is
        the rigid-body part at zero velocity.
        """
        grav = self._parts_at(self._at(q), (RIGID_BODY,))[RIGID_BODY][1]
        parts = self._parts_at(self._at(q, v, current, t), (0, ADDED_MASS, DAMPING, BUOYANCY, RIGID_BODY))
        return Terms(M=parts[ADDED_MASS][0], M_RB=parts[0][0],
                     coriolis=parts[RIGID_BODY][1] - grav + parts[ADDED_MASS][1], damping=parts[DAMPING][1],
                     restoring=grav + parts[BUOYANCY][1])

    @staticmethod
    def _parts_at(p: Plant, parts: tuple[int, ...]) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """(M, h) of the plant p at its state with each part of ``parts`` alone."""
        out = {}
        try:
            for part in parts:
                p.parts[0] = part
                dynamics(p.ref)
                out[part] = (p.M.copy(), p.h.copy())
        finally:
            p.parts[0] = ALL_PARTS
        return out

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
        tau = self._vector(tau, "generalized forces tau")
        p = self._at(q, v, current, t)
        acceleration_at(p.ref, p.kin.q, p.kin.v, tau)
        return p.acc.copy()

    def _vector(self, x, what: str) -> np.ndarray:
        """An array of nv finite numbers, or a StateError (no broadcasting of a short one)."""
        x = _numbers(x, f"{self.name}: {what}")
        if x.shape != (self.nv,):
            raise StateError(f"{self.name}: expected {what} of size {self.nv}, found shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise StateError(f"{self.name}: {what} has non-finite entries")
        return x

    # -- actuation ----------------------------------------------------------------------------
    @property
    def actuator_names(self) -> list[str]:
        return list(self.actuators.names)

    @property
    def actuator_limits(self) -> np.ndarray:
        return self.actuators.limits

    @property
    def n_actuators(self) -> int:
        return self.actuators.n_actuators

    @property
    def n_thrusters(self) -> int:
        return self.actuators.n_thrusters

    def thrust_matrix(self, q: np.ndarray) -> np.ndarray:
        """B(theta), nv x n_actuators: tau = B u for thruster forces [N] and joint torques [Nm]."""
        return self.thrust_matrices(self.check_configuration(q)[None])[0]

    def thrust_matrices(self, qs: np.ndarray) -> np.ndarray:
        """B(theta) at each configuration of ``qs`` (k x nq, e.g. a logged motion): k x nv x
        n_actuators. The configurations are checked at once; what is left per configuration is
        the two compiled calls of the loop's own computation."""
        qs = _numbers(qs, f"{self.name}: configurations")
        if qs.ndim != 2 or qs.shape[1] != self.nq:
            raise StateError(f"{self.name}: expected configurations of size {self.nq}, found {qs.shape}")
        norms = np.linalg.norm(qs[:, 3:7], axis=1)
        bad = ~(np.isfinite(norms) & (norms >= 1e-9)) | ~np.all(np.isfinite(qs), axis=1)
        if bad.any():
            self.check_configuration(qs[np.argmax(bad)])  # raises, naming the entries
        p = self.plant
        out = np.empty((len(qs), *p.act.B.shape))
        for k, q in enumerate(qs):
            p.kin.q[:] = q
            body_kinematics(p.kin.ref, p.kin.q, p.kin.v)
            thrust_matrix(p.act.ref, p.kin.ref)
            out[k] = p.act.B
        return out

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.joint_lower, self.joint_upper


def _current(current: CurrentLike | Current) -> Current:
    return current if isinstance(current, Current) else Current(current)


def load_robot(path: str | Path, water_density: float | None = None, checks: bool = True) -> Robot:
    """Load a robot directory (or robot.yaml), validated; see :mod:`uvms.model.description`.
    ``water_density``: the water it is in [kg/m^3] (default: its description's); ``checks``:
    see :class:`Robot`."""
    return Robot(read_description(path, water_density), checks)
