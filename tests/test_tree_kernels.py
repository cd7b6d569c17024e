"""The compiled tree recursions and the Weyl-tracked s_min bounds of uvms.kernels, against their
definitions.

* composite_inertia_matrix, generalized_forces and thrust_columns walk the body tree instead of
  forming body Jacobians; they must equal sum_i J_i^T I_i J_i, sum_i J_i^T f_i and J_b^T w with
  Pinocchio's LOCAL joint Jacobians, on the shipped robots and on a branched tree with unaligned
  revolute and prismatic joints (the shipped robots are chains). (The whole hydrodynamic kernel
  against the numpy reference: tests/test_kernels_and_validation.py.)
* _smin_sq_lower_bound must never claim more than the SVD shows, and must spare the exact bound
  when the matrix has barely moved.
* The square allocation (Eelume's B = [[B_1, 0], [B_2, I]]) must give the SVD reference's
  answer, undamped and, near a singularity, damped.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configuration

from uvms import kernels
from uvms.allocation import AllocationRule, allocate_reference
from uvms.robot import kinematic_tree
from uvms.simulation import _square_block


def _branched_model(rng) -> pin.Model:
    """Free-flyer base with two branches and a side branch; joint axes not along frame axes."""
    model = pin.Model()

    def add(parent, joint, name):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        j = model.addJoint(parent, joint, placement, name)
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
        return j

    def axis():
        a = rng.normal(size=3)
        return a / np.linalg.norm(a)

    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(base, pin.Inertia.Random(), pin.SE3.Identity())
    a1 = add(base, pin.JointModelRevoluteUnaligned(axis()), "a1")
    add(a1, pin.JointModelRY(), "a2")
    b1 = add(base, pin.JointModelPrismaticUnaligned(axis()), "b1")
    b2 = add(b1, pin.JointModelRevoluteUnaligned(axis()), "b2")
    add(b2, pin.JointModelPX(), "b3")
    add(a1, pin.JointModelRevoluteUnaligned(axis()), "a_side")
    return model


def _state(model, rng):
    q = pin.integrate(model, pin.neutral(model), rng.normal(size=model.nv))
    return q, rng.normal(size=model.nv)


def _tree_pass(model, q, v):
    """kernels.body_kinematics on the tree of ``model``: (tree, Rl, pl) and Pinocchio's data with
    the joint Jacobians at q."""
    tree = kinematic_tree(model)
    nb = model.njoints - 1
    Rw, pw, Rl, pl = np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3, 3)), np.zeros((nb, 3))
    A0, V = np.zeros((nb, 6)), np.zeros((nb, 6))
    kernels.body_kinematics(q, v, tree["parent"], tree["kind"], tree["S"], tree["R0"], tree["p0"],
                            tree["iq"], tree["iv"], Rw, pw, Rl, pl, A0, V)
    d = model.createData()
    pin.computeJointJacobians(model, d, q)
    return tree, Rl, pl, d


def _models(robot, rng):
    return [("robot", robot.model), ("branched", _branched_model(rng))]


def test_body_placements_in_the_parent_are_pinocchios_liMi(robot, rng):
    for _, model in _models(robot, rng):
        q, v = _state(model, rng)
        tree, Rl, pl, _ = _tree_pass(model, q, v)
        d = model.createData()
        pin.forwardKinematics(model, d, q)
        for i in range(1, model.njoints - 1):
            np.testing.assert_allclose(Rl[i], d.liMi[i + 1].rotation, atol=1e-13)
            np.testing.assert_allclose(pl[i], d.liMi[i + 1].translation, atol=1e-13)


def test_composite_inertia_recursion_is_the_sum_of_congruences(robot, rng):
    """M += sum_i J_i^T I_i J_i for symmetric 6 x 6 inertias of no rigid-body structure (added
    mass is not one), some bodies without any."""
    for label, model in _models(robot, rng):
        nb, nv = model.njoints - 1, model.nv
        for _ in range(3):
            q, v = _state(model, rng)
            tree, Rl, pl, d = _tree_pass(model, q, v)
            G = rng.normal(size=(nb, 6, 6))
            inertia = G @ G.transpose(0, 2, 1) + rng.normal(size=(nb, 1, 1)) * np.eye(6)
            has = rng.random(nb) < 0.7
            has[-1] = True
            M0 = rng.normal(size=(nv, nv))
            M0 = M0 + M0.T
            M = M0.copy()
            kernels.composite_inertia_matrix(tree["parent"], tree["iv"], tree["S"], Rl, pl, inertia, has, M,
                                             np.zeros((nb, 6, 6)), np.zeros(6))
            want = M0.copy()
            for i in range(nb):
                if has[i]:
                    J = pin.getJointJacobian(model, d, i + 1, pin.LOCAL)
                    want += J.T @ inertia[i] @ J
            scale = np.abs(want).max()
            np.testing.assert_allclose(M, want, rtol=0, atol=1e-12 * scale, err_msg=label)
            np.testing.assert_array_equal(M, M.T)


def test_generalized_forces_and_thrust_columns_are_jacobian_transposes(robot, rng):
    for label, model in _models(robot, rng):
        nb, nv = model.njoints - 1, model.nv
        q, v = _state(model, rng)
        tree, Rl, pl, d = _tree_pass(model, q, v)
        Js = [pin.getJointJacobian(model, d, i + 1, pin.LOCAL) for i in range(nb)]
        F = rng.normal(size=(nb, 6))
        h0 = rng.normal(size=nv)
        h = h0.copy()
        kernels.generalized_forces(tree["parent"], tree["iv"], tree["S"], Rl, pl, F.copy(), h)
        want = h0 + sum(J.T @ f for J, f in zip(Js, F, strict=True))
        np.testing.assert_allclose(h, want, rtol=0, atol=1e-12 * np.abs(want).max(), err_msg=label)
        bodies = rng.integers(0, nb, size=5)
        wrench = rng.normal(size=(5, 6))
        col0 = 2
        B = rng.normal(size=(nv, col0 + 5))  # columns before col0 must stay as they are
        B_in = B.copy()
        kernels.thrust_columns(tree["parent"], tree["iv"], tree["S"], Rl, pl, bodies, wrench, B, col0,
                               np.zeros(6))
        np.testing.assert_array_equal(B[:, :col0], B_in[:, :col0])
        for t, (b, w) in enumerate(zip(bodies, wrench, strict=True)):
            np.testing.assert_allclose(B[:, col0 + t], Js[b].T @ w, rtol=0, atol=1e-12, err_msg=label)


def test_weyl_tracked_bound_is_proven_and_spares_the_exact_one(rng):
    """Along a slowly moving matrix (1e-3 per step, as a Jacobian at 1 kHz), the bound never exceeds
    the SVD's s_min^2, and the exact evaluation runs only when the distance has eaten the margin."""
    m, n, eps = 6, 10, 0.05
    J = rng.normal(size=(m, n))
    ref, sbound = np.zeros((1, m, n)), np.full(1, -1.0)
    L, A, x = np.zeros((m, m)), np.zeros((m, m)), np.zeros(m)
    exact = 0
    for k in range(400):
        J += 1e-3 * rng.normal(size=(m, n)) if k % 100 else 0.3 * rng.normal(size=(m, n))  # and jumps
        before = sbound[0]
        assert kernels._gram_cholesky(J, m, n, L, A)
        lb = kernels._smin_sq_lower_bound(J, m, n, L, x, ref, sbound, 0, eps)
        s_min = np.linalg.svd(J, compute_uv=False)[-1]
        assert lb <= s_min**2 * (1.0 + 1e-12)
        if sbound[0] != before:
            exact += 1
            np.testing.assert_array_equal(ref[0], J)  # the new reference
            assert lb == pytest.approx(1.0 / np.trace(np.linalg.inv(J @ J.T)), rel=1e-12)
    assert 4 <= exact <= 10, exact  # the four jumps (measured: exactly those); else the distance

    J = rng.normal(size=(m, n))
    J[5] = J[4] + 1e-4 * rng.normal(size=n)  # s_min < eps: never proven, exact every time
    sbound[0] = -1.0
    for _ in range(3):
        J += 1e-6 * rng.normal(size=(m, n))
        assert kernels._gram_cholesky(J, m, n, L, A)
        assert kernels._smin_sq_lower_bound(J, m, n, L, x, ref, sbound, 0, eps) < eps**2
        np.testing.assert_array_equal(ref[0], J)


def _allocate(B, tau, lim, n_square, ref, sbound, Bs):
    """allocate_into with scratch Bs, which only the general (Gram or SVD) path writes."""
    rule = AllocationRule()
    nv, na = B.shape
    out = np.zeros(na), np.zeros(na), np.zeros(nv)
    kernels.allocate_into(B, tau, lim, rule.epsilon, rule.lambda_max, n_square, Bs,
                          np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros(2 * nv), ref, sbound, *out)
    return out


def test_square_allocation_is_b_inverse_and_keeps_the_damping_rule(eelume, rng):
    robot = eelume
    n_square = _square_block(robot)
    assert n_square == robot.n_joints == 4
    nv, na = robot.nv, robot.n_actuators
    lim = robot.actuator_limits
    ref, sbound, Bs = np.zeros((1, nv, na)), np.full(1, -1.0), np.zeros((nv, na))
    q = random_configuration(robot, rng)
    used_block = 0
    for _ in range(30):
        q = pin.integrate(robot.model, q, 1e-3 * rng.normal(size=nv))  # 1 kHz-like motion
        B = robot.thrust_matrix(q).copy()
        tau = rng.normal(scale=50.0, size=nv)
        Bs[:] = np.nan
        got = _allocate(B, tau, lim, n_square, ref, sbound, Bs)
        used_block += bool(np.isnan(Bs).all())  # the general path would have written B L into Bs
        want = allocate_reference(B, tau, lim)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-9 * max(1.0, np.abs(w).max()))
        np.testing.assert_allclose(B @ got[0], tau, rtol=0, atol=1e-9 * np.abs(tau).max())
    assert used_block == 29  # the block solve did every step but the first (no reference yet)
    # near a singularity the damped SVD answer, as without the block form
    B = robot.thrust_matrix(q).copy()
    B[:, 1] = B[:, 0] * (1.0 + 1e-9)  # two thrusters alike: s_min(B L) ~ 0
    tau = rng.normal(scale=50.0, size=nv)
    for g, w in zip(_allocate(B, tau, lim, n_square, ref, sbound, Bs), allocate_reference(B, tau, lim),
                    strict=True):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-9 * max(1.0, np.abs(w).max()))


def test_base_actuation_does_not_take_the_square_block(phoenix):
    assert _square_block(phoenix) == -1  # base actuation and joint torques: B = I, its own path
