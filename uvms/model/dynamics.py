"""The dynamics of eq. (1)-(2) of one robot: M(theta), h = C zeta + D zeta + g, and zeta_dot.

Equations of motion in the body-fixed quaternion form of the paper (eq. 1-2),

    xi_dot = J_xi(q) zeta,
    M(theta) zeta_dot + C(theta, zeta) zeta + D(theta, zeta) zeta + g(xi) = tau,

with xi = [p, quaternion, theta] stored in Pinocchio's layout and zeta = [v, omega, theta_dot]
(v, omega in the base frame; Pinocchio's free-flyer velocity). The terms:

* M = M_RB + sum_i J_i^T M_A,i J_i = sum_i J_i^T (I_i + M_A,i) J_i + the joints' armature, J_i
  the body Jacobian of body i in its own frame and I_i its rigid-body inertia (M_RB, as
  Pinocchio's ``crba`` gives it, includes the armature);
* C zeta = C_RB zeta + sum_i J_i^T [M_A,i (Jdot_i zeta - a_c,i) + C_A,i(nu_r,i) nu_r,i], with
  C_RB zeta = sum_i J_i^T [I_i Jdot_i zeta + nu_i x* I_i nu_i] (Newton-Euler: the bias of
  Pinocchio's RNEA) and C_A in the same (Kirchhoff) form, nu_r,i = nu_i - [R_i^T v_c; 0] the
  velocity relative to the water;
* D zeta = sum_i J_i^T Ad_i^T (D_L,i nu_h + d_q,i nu_h|nu_h| + cross-flow strips), evaluated in
  each link's hydrodynamic frame on the relative velocity nu_h = Ad_i nu_r,i;
* g = gravity at every centre of gravity (sum_i J_i^T I_i [-R_i^T g_n; 0], g_n = +z in NED)
  minus buoyancy rho g V_i acting upward at every centre of buoyancy.

Ocean current: irrotational, v_c(t) in NED. Added-mass forces act on the relative acceleration
nu_r_dot = nu_dot - a_c with a_c = [R^T vdot_c - omega x R^T v_c; 0] (Fossen 2011, sec. 10.3); the
rigid body itself does not feel the current.

Every sum over the bodies runs in compiled code on the placements of
:mod:`uvms.model.kinematics`: M by one composite-rigid-body recursion over I_i + M_A,i
(:func:`uvms.model.tree.composite_inertia_matrix`), and every body's bias wrench, rigid
(:func:`rigid_body_wrenches`) and hydrodynamic (:func:`uvms.model.hydrodynamics.hydro_terms`),
summed into h by one backward pass of Newton-Euler (:func:`uvms.model.tree.generalized_forces`).
These are the recursions of Pinocchio's ``crba`` and ``rnea``, run on the body inertias that
Pinocchio's model holds, so that a step makes no call from compiled code back to Python
(docs/performance.md, "The rigid-body terms"). ``tests/`` checks M_RB against ``pin.crba``, C_RB
zeta + g against ``pin.nonLinearEffects`` and the whole of M and h against
``oracles.dynamics_terms``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..compiled import njit, python_field, struct
from .actuators import Actuators
from .hydrodynamics import ADDED_MASS, ALL_PARTS, RIGID_BODY, Hydro, HydroWork, hydro_terms
from .kinematics import Kinematics, body_kinematics
from .linalg import add_row6, bias_wrench, solve_spd_into
from .tree import composite_inertia_matrix, generalized_forces


@struct
@dataclass(frozen=True)
class Plant:
    """One robot's dynamics at the kinematics of ``kin``: buffers and the constant data.

    Attributes:
        kin: the kinematics (its q, v are the plant's state).
        hydro, act: the hydrodynamic data and the actuators (with the buffer of B(theta)).
        inertia: every body's rigid-body spatial inertia (nb x 6 x 6) in its frame at its origin,
            Pinocchio's ``model.inertias[i + 1].matrix()`` [kg, kg m, kg m^2].
        armature: the reflected rotor inertia on the diagonal of M, Pinocchio's
            ``model.armature`` (nv) [kg m^2 or kg].
        gravity: the gravity vector in NED, Pinocchio's ``model.gravity.linear`` [m/s^2].
            ``inertia``, ``armature`` and ``gravity`` are copies taken when the plant is built: a
            later edit of the Pinocchio model does not reach the plant; build a new one
            (:meth:`uvms.model.robot.Robot.new_plant`) instead.
        vc, ac: the current's velocity and acceleration in NED [m/s, m/s^2].
        parts: which terms beyond M_RB (armature included) are included (all of them but in
            :meth:`uvms.model.robot.Robot.terms`).
        I_body: every body's I_i + M_A,i (nb x 6 x 6, constant in its frame), which the
            composite recursion sums into M; a copy taken when the plant is built, as above.
        M, h, acc: M, h = C zeta + D zeta + g and zeta_dot of eq. (2).
    """

    kin: Kinematics
    hydro: Hydro
    act: Actuators
    work: HydroWork
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    I_body: np.ndarray  # (nb, 6, 6) I_i + M_A,i
    vc: np.ndarray
    ac: np.ndarray
    parts: np.ndarray  # (1,) int64
    M: np.ndarray
    h: np.ndarray
    acc: np.ndarray
    rhs: np.ndarray
    M_L: np.ndarray  # scratch: the Cholesky factor of M
    model: pin.Model = python_field()

    @classmethod
    def build(cls, model: pin.Model, kin: Kinematics, hydro: Hydro,
              act: Actuators, vc: np.ndarray | None = None, ac: np.ndarray | None = None) -> Plant:
        """``vc``, ``ac``: the current's arrays to read (kept, not copied: a simulation's plants
        share those of its :class:`~uvms.model.water.Water`); default: still water of its own."""
        nv = model.nv
        vc = np.zeros(3) if vc is None else vc
        ac = np.zeros(3) if ac is None else ac
        inertia = np.array([model.inertias[j].matrix() for j in range(1, model.njoints)])
        I_body = inertia + np.where(hydro.has_MA[:, None, None], hydro.MA, 0.0)
        return cls(kin, hydro, act, HydroWork.build(hydro), inertia, np.array(model.armature, dtype=float),
                   model.gravity.linear.copy(), I_body, vc, ac,
                   np.array([ALL_PARTS], dtype=np.int64), np.zeros((nv, nv)), np.zeros(nv), np.zeros(nv),
                   np.zeros(nv), np.zeros((nv, nv)), model)


@njit(cache=True, fastmath=False)
def dynamics(plant):  # pragma: no cover - compiled
    """M and h of eq. (2) at the placements and velocities of ``plant.kin``: M by one
    composite-rigid-body recursion over every body's I_i + M_A,i, plus the armature; every body's
    hydrodynamic and rigid-body bias wrench, summed into h by one backward pass."""
    # The recursions are inlined (numba IR): every reference held across a call that numba checks
    # for an error stays counted, a pair per field read and per argument. M comes after the
    # wrenches (they are independent) so that no reference held before the branch ends in it
    # (numba's pruning cannot pair a count that ends on one path only).
    h, M, arm, kin, work = plant.h, plant.M, plant.armature, plant.kin, plant.work
    nv = M.shape[0]
    for i in range(nv):
        h[i] = 0.0
        for k in range(nv):
            M[i, k] = 0.0
        M[i, i] = arm[i]
    tree, F, parts = kin.tree, work.f_body, plant.parts[0]
    hydro_terms(kin, plant.hydro, work, plant.vc, plant.ac, parts)
    if parts & RIGID_BODY:
        rigid_body_wrenches(kin, plant.inertia, plant.gravity, F)
    body_inertia = plant.I_body if parts & ADDED_MASS else plant.inertia
    composite_inertia_matrix(tree, kin, body_inertia, M, work.I_composite, work.scratch)
    generalized_forces(tree, kin, F, h)


@njit(cache=True, fastmath=False, inline="always")
def rigid_body_wrenches(kin, inertia, gravity, F):  # pragma: no cover - compiled
    """F[i] += I_i (a_i - [R_i^T g_n; 0]) + nu_i x* I_i nu_i for every body i: the rigid bodies'
    Newton-Euler wrenches at zero joint accelerations (Featherstone's RNEA; per body what
    Pinocchio's ``nonLinearEffects`` sums), with a_i = Jdot_i zeta and nu_i = J_i zeta from
    ``kin`` (body frames). Gravity enters as an upward acceleration of the world, as in Pinocchio,
    so its generalized force is g(xi) of eq. (2) on the left-hand side. Per body the oracle is
    ``oracles.bias_wrench(I_i, a_i - [R_i^T g_n; 0], nu_i)``; summed by
    :func:`uvms.model.tree.generalized_forces`, Pinocchio's ``nonLinearEffects``
    (tests/test_tree_kernels.py)."""
    R_world, a_bias, v_body = kin.R_world, kin.a_bias, kin.v_body
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    for i in range(R_world.shape[0]):  # indexed in place: a view per body costs a reference-count pair
        f0, f1, f2, f3, f4, f5 = bias_wrench(
            inertia, i,
            a_bias[i, 0] - (R_world[i, 0, 0] * gx + R_world[i, 1, 0] * gy + R_world[i, 2, 0] * gz),
            a_bias[i, 1] - (R_world[i, 0, 1] * gx + R_world[i, 1, 1] * gy + R_world[i, 2, 1] * gz),
            a_bias[i, 2] - (R_world[i, 0, 2] * gx + R_world[i, 1, 2] * gy + R_world[i, 2, 2] * gz),
            a_bias[i, 3], a_bias[i, 4], a_bias[i, 5],
            v_body[i, 0], v_body[i, 1], v_body[i, 2], v_body[i, 3], v_body[i, 4], v_body[i, 5])
        add_row6(F, i, f0, f1, f2, f3, f4, f5)


@njit(cache=True, fastmath=False, inline="always")
def acceleration(plant, tau):  # pragma: no cover - compiled
    """zeta_dot = M^-1 (tau - C zeta - D zeta - g) of eq. (2) into ``plant.acc``."""
    dynamics(plant)
    for i in range(tau.shape[0]):
        plant.rhs[i] = tau[i] - plant.h[i]
    solve_spd_into(plant.M, plant.rhs, plant.M_L, plant.acc)


@njit(cache=True, fastmath=False)
def acceleration_at(plant, q, v, tau):  # pragma: no cover - compiled
    """:func:`acceleration` at another state (q, v) (the rk4 stages): the body placements of
    ``plant.kin`` are overwritten, its other fields are not."""
    body_kinematics(plant.kin, q, v)
    acceleration(plant, tau)
