"""The dynamics of eq. (1)-(2) of one robot: M(theta), h = C zeta + D zeta + g, and zeta_dot.

Equations of motion in the body-fixed quaternion form of the paper (eq. 1-2),

    xi_dot = J_xi(q) zeta,
    M(theta) zeta_dot + C(theta, zeta) zeta + D(theta, zeta) zeta + g(xi) = tau,

with xi = [p, quaternion, theta] stored in Pinocchio's layout and zeta = [v, omega, theta_dot]
(v, omega in the base frame; Pinocchio's free-flyer velocity). The terms:

* M = M_RB (Pinocchio's CRBA) + sum_i J_i^T M_A,i J_i, J_i the body Jacobian of body i in its
  own frame;
* C zeta = C_RB zeta (Pinocchio's RNEA bias) + sum_i J_i^T [M_A,i (Jdot_i zeta - a_c,i)
  + C_A,i(nu_r,i) nu_r,i], C_A in Kirchhoff form, nu_r,i = nu_i - [R_i^T v_c; 0] the velocity
  relative to the water;
* D zeta = sum_i J_i^T Ad_i^T (D_L,i nu_h + d_q,i nu_h|nu_h| + cross-flow strips), evaluated in
  each link's hydrodynamic frame on the relative velocity nu_h = Ad_i nu_r,i;
* g = gravity at every centre of gravity (Pinocchio, gravity +z in NED) minus buoyancy
  rho g V_i acting upward at every centre of buoyancy.

Ocean current: irrotational, v_c(t) in NED. Added-mass forces act on the relative acceleration
nu_r_dot = nu_dot - a_c with a_c = [R^T vdot_c - omega x R^T v_c; 0] (Fossen 2011, sec. 10.3); the
rigid body itself does not feel the current.

Pinocchio computes the rigid-body terms (one pass per step: :func:`pinocchio_pass`); the
hydrodynamic terms are ours (:func:`uvms.model.hydrodynamics.hydro_terms`), summed over the same
tree in compiled code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..compiled import njit, python_field, struct
from .actuators import Actuators
from .hydrodynamics import ALL_PARTS, Hydro, HydroWork, hydro_terms
from .kinematics import Kinematics, body_kinematics
from .linalg import solve_spd_into


@struct
@dataclass(frozen=True)
class Plant:
    """One robot's dynamics at the kinematics of ``kin``: buffers and the constant data.

    Attributes:
        kin: the kinematics (its q, v are the plant's state).
        hydro, act: the hydrodynamic data and the actuators (with the buffer of B(theta)).
        M_rb, nle: views of Pinocchio's data.M and data.nle (= C_RB zeta + g_RB), refreshed by
            ``pinocchio_pass()`` (:func:`pinocchio_pass` at the state ``kin.q``, ``kin.v``).
        vc, ac: the current's velocity and acceleration in NED [m/s, m/s^2].
        parts: which hydrodynamic terms are included (all of them but in
            :meth:`uvms.model.robot.Robot.terms`).
        M, h, acc: M, h = C zeta + D zeta + g and zeta_dot of eq. (2).
    """

    kin: Kinematics
    hydro: Hydro
    act: Actuators
    work: HydroWork
    M_rb: np.ndarray
    nle: np.ndarray
    vc: np.ndarray
    ac: np.ndarray
    parts: np.ndarray  # (1,) int64
    M: np.ndarray
    h: np.ndarray
    acc: np.ndarray
    rhs: np.ndarray
    M_L: np.ndarray
    model: pin.Model = python_field()
    data: pin.Data = python_field()
    pinocchio_pass: object = python_field()  # () -> None, at the state: see pinocchio_pass_at

    @classmethod
    def build(cls, model: pin.Model, kin: Kinematics, data: pin.Data, hydro: Hydro,
              act: Actuators, vc: np.ndarray | None = None, ac: np.ndarray | None = None) -> Plant:
        """``vc``, ``ac``: the current's arrays to read (kept, not copied: a simulation's plants
        share those of its :class:`~uvms.model.water.Water`); default: still water of its own."""
        nv = model.nv
        vc = np.zeros(3) if vc is None else vc
        ac = np.zeros(3) if ac is None else ac
        return cls(kin, hydro, act, HydroWork.build(hydro), data.M, data.nle, vc, ac,
                   np.array([ALL_PARTS], dtype=np.int64), np.zeros((nv, nv)), np.zeros(nv), np.zeros(nv),
                   np.zeros(nv), np.zeros((nv, nv)), model, data, _state_pass(model, data, kin.q, kin.v))

    def pinocchio_pass_at(self, q: np.ndarray, v: np.ndarray) -> None:
        """:func:`pinocchio_pass` at another state (q, v) (the rk4 stages)."""
        pinocchio_pass(self.model, self.data, q, v)


def pinocchio_pass(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> None:
    """Pinocchio's rigid-body work at (q, v): M_RB by ``crba`` in the WORLD convention, which
    fills the joint Jacobians data.J on the way, and nle = C_RB zeta + g by ``nonLinearEffects``.
    One pass serves a whole step."""
    pin.crba(model, data, q, pin.Convention.WORLD)
    pin.nonLinearEffects(model, data, q, v)


def _state_pass(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray):
    """:func:`pinocchio_pass` at the state arrays (q, v), with every name bound in advance: the
    loop calls it once per robot and step, where an attribute lookup costs as much as Pinocchio's
    work on a small robot."""
    crba, nle, world = pin.crba, pin.nonLinearEffects, pin.Convention.WORLD

    def run() -> None:
        crba(model, data, q, world)
        nle(model, data, q, v)

    run.__doc__ = pinocchio_pass.__doc__
    return run


@njit(cache=True, fastmath=False)
def dynamics(plant):  # pragma: no cover - compiled
    """M and h of eq. (2) at the placements of ``plant.kin`` after the Pinocchio pass."""
    nv = plant.M.shape[0]
    for i in range(nv):
        plant.h[i] = plant.nle[i]
        for k in range(nv):
            plant.M[i, k] = plant.M_rb[i, k]
    hydro_terms(plant.kin, plant.hydro, plant.work, plant.vc, plant.ac, plant.parts[0], plant.M, plant.h)


@njit(cache=True, fastmath=False, inline="always")
def acceleration(plant, tau):  # pragma: no cover - compiled
    """zeta_dot = M^-1 (tau - C zeta - D zeta - g) of eq. (2) into ``plant.acc``."""
    dynamics(plant)
    for i in range(tau.shape[0]):
        plant.rhs[i] = tau[i] - plant.h[i]
    solve_spd_into(plant.M, plant.rhs, plant.M_L, plant.acc)


@njit(cache=True, fastmath=False)
def acceleration_at(plant, q, v, tau):  # pragma: no cover - compiled
    """:func:`acceleration` at another state (q, v), after the Pinocchio pass there: the body
    placements of ``plant.kin`` are overwritten, its other fields are not."""
    body_kinematics(plant.kin, q, v)
    acceleration(plant, tau)
