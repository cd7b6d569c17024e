"""The dynamic-controller interface, its registry, and the tracking errors every controller reads.

The kinematic layer (task priority, eq. 25) gives the velocity reference zeta_d; integrating it
through eq. (1) gives the reference configuration xi_d. A dynamic controller turns the tracking
errors into generalized forces tau_c (eq. 26-34 for AGSTA), which the allocation maps to the
actuators. :class:`ControlSignals` holds what every controller reads and writes:

    xi_tilde = [R_nb^T (p - p_d); sgn(eta_tilde) eps_tilde; theta - theta_d]   (eq. 30, base frame)

with q_tilde = q_d^* (x) q (the actual attitude relative to the desired one; its axis is the same
in both frames, and sgn(eta_tilde) picks the shorter way round). Every component is actual minus
desired: see :mod:`uvms.control.controllers.agsta` for the sign note on eq. (30).

Two kinds of controller, as for tasks:

* **compiled** (``agsta``, ``pid``): parameters and states in a struct (``self.state``) with
  :func:`control` registered for it; the loop calls it inside its one compiled step.
* **Python** (a plugin): implements :meth:`DynamicController.control` in numpy; its robot runs
  the loop stage by stage from Python.

A new controller is one module with a class decorated ``@register_controller("name")``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ...compiled import generic, njit, struct
from ...config import Section, registered, registrar
from ...model.conventions import base_quat, qmul, quat_rotation
from ...model.kinematics import integrate_configuration
from ...model.robot import Robot
from ...schema import REQUIRED, Key, Schema

CONTROLLER_TYPES: dict[str, type[DynamicController]] = {}

# control(controller, signals, dt): tau_c from the tracking errors, advancing the controller's states
control = generic("control", 3)


@struct
@dataclass(frozen=True)
class ControlSignals:
    """What the dynamic layer reads and writes, per robot (arrays shared with the loop).

    Attributes:
        q, v: the robot's state (configuration, zeta).
        q_d: xi_d, integrated from zeta_d through eq. (1) (:func:`advance_reference`).
        zeta_d: the kinematic layer's velocity reference (eq. 25).
        xi_err: xi_tilde of eq. (30) in the base frame, attitude with sgn(eta_tilde) applied.
        tau_c: the controller's output, generalized forces [N, Nm].
        tau: the generalized forces actually applied (tau = B u after saturation) in the last
            step, for anti-windup.
    """

    q: np.ndarray
    v: np.ndarray
    q_d: np.ndarray
    zeta_d: np.ndarray
    xi_err: np.ndarray
    tau_c: np.ndarray
    tau: np.ndarray

    @classmethod
    def build(cls, q: np.ndarray, v: np.ndarray, zeta_d: np.ndarray, tau: np.ndarray) -> ControlSignals:
        """For the state (q, v), starting with xi_d = q; ``zeta_d`` and ``tau`` are kept."""
        nv = v.size
        return cls(q, v, q.copy(), zeta_d, np.zeros(nv), np.zeros(nv), tau)

    def update_errors(self) -> np.ndarray:
        """xi_tilde of the current q and q_d into ``xi_err`` (the loop's compiled stage)."""
        tracking_errors(self.ref)
        return self.xi_err


@njit(cache=True, fastmath=False)
def tracking_errors(sig):  # pragma: no cover - compiled
    """xi_tilde of eq. (30) into ``sig.xi_err``: [R^T (p - p_d); sgn(eta_tilde) eps_tilde;
    theta - theta_d], q_tilde = q_d^* (x) q.
    Oracle: ``oracles.configuration_error`` (tests/test_control_controllers.py)."""
    q, q_d, e = sig.q, sig.q_d, sig.xi_err
    w, x, y, z = base_quat(q)
    wd, xd, yd, zd = base_quat(q_d)
    t0, t1, t2, t3 = qmul(wd, -xd, -yd, -zd, w, x, y, z)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_rotation(w, x, y, z)
    dx, dy, dz = q[0] - q_d[0], q[1] - q_d[1], q[2] - q_d[2]
    e[0] = r00 * dx + r10 * dy + r20 * dz
    e[1] = r01 * dx + r11 * dy + r21 * dz
    e[2] = r02 * dx + r12 * dy + r22 * dz
    sgn = 1.0 if t0 >= 0.0 else -1.0
    e[3], e[4], e[5] = sgn * t1, sgn * t2, sgn * t3
    for i in range(7, q.shape[0]):
        e[i - 1] = q[i] - q_d[i]


@njit(cache=True, fastmath=False)
def advance_reference(sig, dt):  # pragma: no cover - compiled
    """xi_d <- xi_d (+) zeta_d dt (eq. 1 with zeta_d held over the step)."""
    integrate_configuration(sig.q_d, sig.zeta_d, dt, sig.q_d)


register_controller = registrar(CONTROLLER_TYPES, "controller")


@dataclass(frozen=True)
class SampledPlant:
    """What a gain check needs of a robot: its inverse mass matrix at a state (rigid body, added
    mass and armature), the control step and the integrator.

    Attributes:
        M_inv: (nv, nv) inverse mass matrix.
        dt: control step [s] (zero-order hold).
        integrator: ``euler`` or ``rk4`` (uvms.sim.integrate).
        dof_names: names of the nv degrees of freedom, for the messages.
    """

    M_inv: np.ndarray
    dt: float
    integrator: str
    dof_names: list[str]

    @property
    def m_inv(self) -> np.ndarray:
        """(M^-1)_ii: 1 / the effective inertia of each degree of freedom driven alone."""
        return np.diag(self.M_inv).copy()


def spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


class DynamicController:
    """A robot's dynamic controller: tracking errors -> generalized forces tau_c.

    Attributes:
        state: the compiled struct of a built-in controller, or None for a Python controller.
        schema: the keys of its YAML section (docs/missions.md); None: any key (a plugin's choice).
    """

    type_name: ClassVar[str] = "controller"
    schema: ClassVar[Schema | None] = None
    state = None

    @property
    def compiled(self) -> bool:
        return self.state is not None

    def control(self, sig: ControlSignals, dt: float) -> None:
        """Write tau_c into ``sig.tau_c`` from the errors of this step, advancing the states by
        dt [s]. A Python controller implements this; a compiled one runs its compiled form."""
        if self.state is None:
            raise NotImplementedError(f"controller type '{self.type_name}': a controller without a "
                                      "compiled state implements control(signals, dt)")
        control(self.state, sig, dt)

    def signals(self) -> dict[str, np.ndarray]:
        """Arrays logged every logged step, by log key suffix (1-D float arrays, read in place)."""
        return {}

    def check(self, plant: SampledPlant, run: dict[str, np.ndarray] | None = None) -> list[str]:
        """Warnings about this controller's gains on ``plant`` (M^-1 at a state, the step and the
        integrator): one line per degree of freedom, or for the coupled loop, whose sampled loop
        is unstable or cannot settle (docs/control.md, "Sampled stability").

        Args:
            run: this controller's logged :meth:`signals` over a run (key -> (samples, size)
                array); given, an adaptive controller is checked on the gains it reached.
        """
        return []

    @classmethod
    def from_yaml(cls, sec: Section, robot: Robot) -> DynamicController:
        raise NotImplementedError(f"controller type '{cls.type_name}' cannot be built from YAML")


def dof_vector(sec: Section, key: str, robot: Robot, default=None, positive: bool = True,
               size: int | None = None) -> np.ndarray:
    """A gain per degree of freedom: one number for all, or a list of ``size`` (default 6 + n)."""
    size = robot.nv if size is None else size
    if default is not None and key not in sec:
        return np.full(size, float(sec.raw(key, default)))
    raw = sec.raw(key)
    if isinstance(raw, list) and len(raw) != size:
        raise sec.fail(key, f"expected {size} numbers (one per degree of freedom of {robot.name}), "
                       f"found {len(raw)}")
    v = sec.vector(key, size, broadcast=True)
    if positive and np.any(v <= 0):
        raise sec.fail(key, f"expected positive values, found {v.tolist()}")
    if not positive and np.any(v < 0):
        raise sec.fail(key, f"expected values >= 0, found {v.tolist()}")
    return v


def gain_key(name: str, meaning: str, unit: str = "", default=REQUIRED, size: str = "6 + n") -> Key:
    """A gain per degree of freedom read by :func:`dof_vector`: one number for all, or ``size``."""
    return Key(name, "number or numbers", meaning, unit, default, size=size)


CONTROLLER_TYPE = Key("type", "string", "The controller type (this table's).")


def build_controller(sec: Section, robot: Robot) -> DynamicController:
    """The controller of a YAML ``controller`` section, by its ``type``."""
    ctrl = registered(sec, CONTROLLER_TYPES, "controller").from_yaml(sec, robot)
    sec.finish()
    return ctrl
