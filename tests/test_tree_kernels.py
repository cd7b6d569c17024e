"""The compiled tree recursions, the Weyl-tracked s_min bounds and the allocation kernel, against
their definitions.

* :func:`uvms.model.kinematics.body_kinematics` must give Pinocchio's placements (``oMi``,
  ``liMi``), body velocities (``data.v``) and Jdot zeta (``data.a`` at zero joint accelerations):
  ``oracles.body_kinematics``.
* The spatial-algebra kernels unrolled in scalars (X nu, X^T f, X^T I X, I a + v x* I v and the
  3 x 3 / 6 x 6 helpers) must be their readable forms in ``tests/oracles.py`` (or numpy) to
  round-off, on random inputs.
* :func:`~uvms.model.tree.composite_inertia_matrix`, :func:`~uvms.model.tree.generalized_forces`
  and :func:`uvms.model.actuators.thrust_matrix` walk the body tree instead of forming body
  Jacobians; they must equal sum_i J_i^T I_i J_i, sum_i J_i^T f_i and J_b^T w with Pinocchio's
  LOCAL joint Jacobians, on the shipped robots and on a branched tree with unaligned revolute and
  prismatic joints (the shipped robots are chains).
* :func:`uvms.model.dynamics.rigid_body_wrenches` through that backward pass must be Pinocchio's
  ``nonLinearEffects`` (C_RB zeta + g), on the same trees, for any gravity vector; the composite
  recursion on the rigid inertias plus the armature must be its ``crba``, and
  :func:`uvms.model.kinematics.ee_jacobian` its frame Jacobian. (The whole
  dynamics against the oracle: tests/test_stages_against_oracles.py.)
* :func:`~uvms.model.linalg.smin_sq_lower_bound` must never claim more than the SVD shows, and
  must spare the exact bound when the matrix has barely moved.
* The allocation's special paths, Eelume's square B = [[B_1, 0], [B_2, I]] and Phoenix's B = I,
  must give the SVD oracle's answer (``oracles.allocate``), undamped and, near a singularity,
  damped.
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest
from conftest import random_configuration

from uvms.control.allocation import Allocation, AllocationRule, allocate_step
from uvms.model.actuators import Actuators, thrust_matrix
from uvms.model.dynamics import rigid_body_wrenches
from uvms.model.kinematics import Kinematics, _motion_to_child, body_kinematics, ee_jacobian, update
from uvms.model.linalg import (
    bias_wrench,
    cross3,
    gram_cholesky,
    mat3_mul,
    matvec6,
    sandwich3,
    smin_sq_lower_bound,
)
from uvms.model.tree import (
    add_inertia_to_parent,
    composite_inertia_matrix,
    force_to_parent,
    generalized_forces,
    kinematic_tree,
)


def _branched_model(rng, depth_first: bool = False) -> pin.Model:
    """Free-flyer base with two branches and a side branch; joint axes not along frame axes.
    The side branch comes last, so that a subtree's dofs are not contiguous (uvms' recursions
    do not need them to be); ``depth_first``: in the order of Pinocchio's URDF parser, which its
    ``crba`` needs."""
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
    if depth_first:
        add(a1, pin.JointModelRevoluteUnaligned(axis()), "a_side")
    b1 = add(base, pin.JointModelPrismaticUnaligned(axis()), "b1")
    b2 = add(b1, pin.JointModelRevoluteUnaligned(axis()), "b2")
    add(b2, pin.JointModelPX(), "b3")
    if not depth_first:
        add(a1, pin.JointModelRevoluteUnaligned(axis()), "a_side")
    return model


def _state(model, rng):
    q = pin.integrate(model, pin.neutral(model), rng.normal(size=model.nv))
    return q, rng.normal(size=model.nv)


def _tree_pass(model, q, v):
    """The compiled body kinematics on the tree of ``model`` at (q, v): the :class:`Kinematics`
    (its R_world, p_world, R_parent, p_parent, v_body, a_bias) and Pinocchio's data with the joint
    Jacobians at q."""
    tree = kinematic_tree(model)
    d = model.createData()
    pin.computeJointJacobians(model, d, q)
    kin = Kinematics.build(tree, tree.n_bodies - 1, np.eye(3), np.zeros(3), q, v)
    body_kinematics(kin.ref, q, v)
    return kin, d


def _models(robot, rng):
    return [("robot", robot.model), ("branched", _branched_model(rng))]


def test_body_kinematics_are_pinocchios(robot, rng):
    """Placements in the world (oMi) and in the parent (liMi), body velocities J_i zeta (data.v)
    and Jdot_i zeta (data.a with zero joint accelerations), all in the body frames: the oracle's
    ``body_kinematics`` (Pinocchio's). Body 0's placement in its parent is not one uvms keeps."""
    tol = {"R_world": 1e-13, "p_world": 1e-12, "v_body": 1e-12, "a_bias": 1e-11, "R_parent": 1e-13,
           "p_parent": 1e-13}
    for label, model in _models(robot, rng):
        for _ in range(3):
            q, v = _state(model, rng)
            kin, _ = _tree_pass(model, q, v)
            want = oracles.body_kinematics(model, q, v)
            for name, atol in tol.items():
                first = 1 if name in ("R_parent", "p_parent") else 0
                np.testing.assert_allclose(getattr(kin, name)[first:], want[name][first:], atol=atol,
                                           err_msg=f"{label}: {name}")


def test_spatial_kernels_are_the_oracles_formulas(rng):
    """The kernels that unroll spatial algebra in scalars against their readable forms, on random
    placements (R, p), motions, wrenches and symmetric inertias, to round-off: X nu
    (``_motion_to_child``), X^T f (``force_to_parent``), out += X^T I X (``add_inertia_to_parent``,
    exactly symmetric), I a + v x* I v (``bias_wrench``), and the helpers a x b, A x, R B, R M R^T
    against numpy. The kernels index stacks of every body's arrays: here stacks of two, the operand
    at index 1 (NaN at 0, but the parent's block that ``add_inertia_to_parent`` adds to)."""
    for _ in range(20):
        R, p = pin.exp3(rng.normal(size=3)), rng.normal(scale=2.0, size=3)
        nu, f, a = rng.normal(size=(3, 6))
        G = rng.normal(size=(6, 6))
        inertia = G @ G.T

        def close(got, want, what):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * max(1.0, np.abs(want).max()),
                                       err_msg=what)

        X = np.stack((nu, np.full(6, np.nan)))
        _motion_to_child(X, 0, 1, *R.ravel(), *p)
        close(X[1], oracles.motion_to_child(R, p, nu), "X nu")
        Rs, ps = np.stack((np.full((3, 3), np.nan), R)), np.stack((np.full(3, np.nan), p))
        close(np.array(force_to_parent(Rs, ps, 1, *f)), oracles.force_to_parent(R, p, f), "X^T f")
        out0 = rng.normal(size=(6, 6))
        out0 = out0 + out0.T
        Ic = np.stack((out0, inertia))
        add_inertia_to_parent(Rs, ps, Ic, 1, 0)
        close(Ic[0], out0 + oracles.inertia_to_parent(R, p, inertia), "X^T I X")
        np.testing.assert_array_equal(Ic[0], Ic[0].T)
        np.testing.assert_array_equal(Ic[1], inertia)
        inertias = np.stack((np.full((6, 6), np.nan), inertia))
        close(np.array(bias_wrench(inertias, 1, *a, *nu)), oracles.bias_wrench(inertia, a, nu),
              "I a + v x* I v")
        close(np.array(cross3(*a[:3], *nu[:3])), np.cross(a[:3], nu[:3]), "a x b")
        close(np.array(matvec6(inertias, 1, *nu)), inertia @ nu, "A x")
        B = rng.normal(size=(3, 3))
        close(np.array(mat3_mul(Rs, 1, *B.ravel())), (R @ B).ravel(), "R B")
        close(np.array(sandwich3(Rs, 1, *B.ravel())), (R @ B @ R.T).ravel(), "R M R^T")


def test_composite_inertia_recursion_is_the_sum_of_congruences(robot, rng):
    """M += sum_i J_i^T I_i J_i for symmetric 6 x 6 inertias of no rigid-body structure (added
    mass is not one), some bodies without any."""
    for label, model in _models(robot, rng):
        nb, nv = model.njoints - 1, model.nv
        for _ in range(3):
            q, v = _state(model, rng)
            kin, d = _tree_pass(model, q, v)
            t = kin.tree
            G = rng.normal(size=(nb, 6, 6))
            inertia = G @ G.transpose(0, 2, 1) + rng.normal(size=(nb, 1, 1)) * np.eye(6)
            has = rng.random(nb) < 0.7
            has[-1] = True
            inertia[~has] = 0.0
            M0 = rng.normal(size=(nv, nv))
            M0 = M0 + M0.T
            M = M0.copy()
            composite_inertia_matrix(t.ref, kin.ref, inertia, M, np.zeros((nb, 6, 6)), np.zeros(6))
            want = M0.copy()
            for i in range(nb):
                if has[i]:
                    J = pin.getJointJacobian(model, d, i + 1, pin.LOCAL)
                    want += J.T @ inertia[i] @ J
            scale = np.abs(want).max()
            np.testing.assert_allclose(M, want, rtol=0, atol=1e-12 * scale, err_msg=label)
            np.testing.assert_array_equal(M, M.T)


def test_generalized_forces_and_thrust_columns_are_jacobian_transposes(robot, rng):
    """h += sum_i J_i^T F_i, and thruster column k of B = J_b(k)^T w_k for a unit wrench w_k on body
    b(k); the other columns of B (base actuation, joint torques) are left as they are."""
    for label, model in _models(robot, rng):
        nb, nv = model.njoints - 1, model.nv
        q, v = _state(model, rng)
        kin, d = _tree_pass(model, q, v)
        t = kin.tree
        Js = [pin.getJointJacobian(model, d, i + 1, pin.LOCAL) for i in range(nb)]
        F = rng.normal(size=(nb, 6))
        h0 = rng.normal(size=nv)
        h = h0.copy()
        generalized_forces(t.ref, kin.ref, F.copy(), h)
        want = h0 + sum(J.T @ f for J, f in zip(Js, F, strict=True))
        np.testing.assert_allclose(h, want, rtol=0, atol=1e-12 * np.abs(want).max(), err_msg=label)

        nt, col0, n_after = 5, 2, 3
        bodies = rng.integers(0, nb, size=nt).astype(np.int64)
        bodies[0] = 0  # one on the base
        wrench = rng.normal(size=(nt, 6))
        B = rng.normal(size=(nv, col0 + nt + n_after))  # columns outside the thrusters' stay as they are
        B_in = B.copy()
        act = Actuators(bodies, wrench, col0, np.ones(B.shape[1]), B, np.zeros(12),
                        names=tuple(f"a{k}" for k in range(B.shape[1])), n_thrusters=nt)
        thrust_matrix(act.ref, kin.ref)
        np.testing.assert_array_equal(B[:, :col0], B_in[:, :col0])
        np.testing.assert_array_equal(B[:, col0 + nt:], B_in[:, col0 + nt:])
        for k, (b, w) in enumerate(zip(bodies, wrench, strict=True)):
            np.testing.assert_allclose(B[:, col0 + k], Js[b].T @ w, rtol=0, atol=1e-12, err_msg=label)


def test_rigid_body_bias_is_pinocchios_nonlinear_effects(robot, rng):
    """sum_i J_i^T [I_i (Jdot_i zeta - [R_i^T g; 0]) + nu_i x* I_i nu_i], by the backward pass, is
    Pinocchio's nonLinearEffects: at rest it is the gravity alone, in motion C_RB zeta + g; a
    random gravity vector (not only NED's +z) checks that it is rotated into every body frame."""
    for label, model in _models(robot, rng):
        model = pin.Model(model)
        nb = model.njoints - 1
        inertia = np.array([model.inertias[j].matrix() for j in range(1, model.njoints)])
        for k in range(4):
            model.gravity = pin.Motion(rng.normal(scale=5.0, size=3) if k else np.array([0, 0, 9.81]),
                                       np.zeros(3))
            q, v = _state(model, rng)
            if k == 1:
                v[:] = 0.0
            kin, _ = _tree_pass(model, q, v)
            F = np.zeros((nb, 6))
            rigid_body_wrenches(kin.ref, inertia, model.gravity.linear.copy(), F)
            h = np.zeros(model.nv)
            generalized_forces(kin.tree.ref, kin.ref, F, h)
            want = pin.nonLinearEffects(model, model.createData(), q, v)
            np.testing.assert_allclose(h, want, rtol=0, atol=1e-12 * np.abs(want).max(), err_msg=label)


def test_rigid_body_inertia_recursion_is_pinocchios_crba(robot, rng):
    """The composite-rigid-body recursion on every body's rigid inertia, plus the armature on the
    diagonal, is Pinocchio's ``crba`` (M_RB of eq. 2, which the plant forms this way)."""
    for label, model in [("robot", robot.model), ("branched", _branched_model(rng, depth_first=True))]:
        model = pin.Model(model)
        model.armature = rng.uniform(0.0, 2.0, model.nv)
        nb = model.njoints - 1
        inertia = np.array([model.inertias[j].matrix() for j in range(1, model.njoints)])
        for _ in range(3):
            q, v = _state(model, rng)
            kin, _ = _tree_pass(model, q, v)
            M = np.diag(model.armature)
            composite_inertia_matrix(kin.tree.ref, kin.ref, inertia, M, np.zeros((nb, 6, 6)), np.zeros(6))
            want = pin.crba(model, model.createData(), q)
            want = np.triu(want) + np.triu(want, 1).T  # Pinocchio fills the upper triangle
            np.testing.assert_allclose(M, want, rtol=0, atol=1e-12 * np.abs(want).max(), err_msg=label)


def test_end_effector_jacobian_is_pinocchios_frame_jacobian(robot, rng):
    """``ee_jacobian`` from the compiled placements is Pinocchio's LOCAL_WORLD_ALIGNED frame
    Jacobian, for a frame at a random placement on every body of the branched tree (unaligned
    revolute and prismatic joints on the way) and on the robot's last body: the dofs that do
    not carry the frame give zero columns."""
    cases = [("robot", robot.model, robot.model.njoints - 1)]
    branched = _branched_model(rng)
    cases += [("branched", branched, j) for j in range(1, branched.njoints)]
    for label, model, joint in cases:
        model = pin.Model(model)
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
        frame = model.addFrame(pin.Frame("ee_test", joint, placement, pin.FrameType.OP_FRAME))
        tree = kinematic_tree(model)
        for _ in range(2):
            q, v = _state(model, rng)
            kin = Kinematics.build(tree, joint - 1, placement.rotation, placement.translation, q, v)
            kin.ee_J[:] = np.nan  # every column is written, the zero ones too
            update(kin.ref)
            ee_jacobian(kin.ref)
            d = model.createData()
            pin.computeJointJacobians(model, d, q)
            pin.updateFramePlacements(model, d)
            want = pin.getFrameJacobian(model, d, frame, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(kin.ee_pos, d.oMf[frame].translation, atol=1e-12, err_msg=label)
            np.testing.assert_allclose(kin.ee_J, want, rtol=0, atol=1e-12 * np.abs(want).max(),
                                       err_msg=f"{label}, joint {joint}")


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
        assert gram_cholesky(J, m, n, L, A)
        lb = smin_sq_lower_bound(J, m, n, L, x, ref, sbound, 0, eps)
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
        assert gram_cholesky(J, m, n, L, A)
        assert smin_sq_lower_bound(J, m, n, L, x, ref, sbound, 0, eps) < eps**2
        np.testing.assert_array_equal(ref[0], J)


def _check_against_oracle(al: Allocation, B, tau, lim, rule: AllocationRule) -> None:
    want = oracles.allocate(B, tau, lim, rule.epsilon, rule.lambda_max)
    for got, w in zip((al.u_cmd, al.u, al.tau), want, strict=True):
        np.testing.assert_allclose(got, w, rtol=0, atol=1e-9 * max(1.0, np.abs(w).max()))


def test_square_allocation_is_b_inverse_and_keeps_the_damping_rule(eelume, rng):
    robot = eelume
    rule = AllocationRule()
    al = Allocation.build(robot.actuators, rule)  # as the simulation builds it
    assert al.square == robot.n_joints == 4
    assert not al.identity
    lim = robot.actuator_limits
    q = random_configuration(robot, rng)
    used_block = 0
    for _ in range(30):
        q = pin.integrate(robot.model, q, 1e-3 * rng.normal(size=robot.nv))  # 1 kHz-like motion
        B = robot.thrust_matrix(q)
        tau = rng.normal(scale=50.0, size=robot.nv)
        al.Bs[:] = np.nan
        allocate_step(al.ref, B, tau, lim)
        used_block += bool(np.isnan(al.Bs).all())  # the general path would have written B L into Bs
        _check_against_oracle(al, B, tau, lim, rule)
        np.testing.assert_allclose(B @ al.u_cmd, tau, rtol=0, atol=1e-9 * np.abs(tau).max())
    assert used_block == 29  # the block solve did every step but the first (no reference yet)
    # near a singularity the damped SVD answer, as without the block form
    B = robot.thrust_matrix(q)
    B[:, 1] = B[:, 0] * (1.0 + 1e-9)  # two thrusters alike: s_min(B L) ~ 0
    tau = rng.normal(scale=50.0, size=robot.nv)
    allocate_step(al.ref, B, tau, lim)
    _check_against_oracle(al, B, tau, lim, rule)
    # bounded by the damping: |L^-1 u_cmd| <= |tau| / (2 lambda) (each s / (s^2 + lambda^2) <= 1 / (2 lambda))
    s_min = np.linalg.svd(B * lim, compute_uv=False)[-1]
    lam = np.sqrt(1.0 - (s_min / rule.epsilon) ** 2) * rule.lambda_max
    assert np.linalg.norm(al.u_cmd / lim) <= np.linalg.norm(tau) / (2.0 * lam) * (1.0 + 1e-12)


def test_base_actuation_allocation_is_the_identity(phoenix, rng):
    """Phoenix (base actuation and joint torques, B = I): no square block, the identity path, which
    must be the SVD oracle's answer, saturation included."""
    assert phoenix.actuators.square_joints == -1
    rule = AllocationRule()
    al = Allocation.build(phoenix.actuators, rule)
    assert al.identity
    lim = phoenix.actuator_limits
    B = phoenix.thrust_matrix(random_configuration(phoenix, rng))
    np.testing.assert_array_equal(B, np.eye(phoenix.nv))
    saturated = 0
    for _ in range(20):
        tau = rng.normal(size=phoenix.nv) * lim * 0.8
        allocate_step(al.ref, B, tau, lim)
        _check_against_oracle(al, B, tau, lim, rule)
        saturated += int(np.sum(np.abs(tau) > lim))
    assert saturated > 0  # the clip was exercised


def test_solve_spd_into_solves_spd_indefinite_and_singular_systems():
    """Cholesky for an SPD matrix (L its factor); for a symmetric indefinite one, Gaussian
    elimination with partial pivoting, numpy's answer to round-off (A and b untouched, L NaN);
    NaN for a singular one."""
    from uvms.model.linalg import solve_spd_into

    rng = np.random.default_rng(3)
    Q = np.linalg.qr(rng.normal(size=(6, 6)))[0]
    for eig in (np.linspace(0.5, 40.0, 6), np.array([-3.0, -0.2, 0.4, 1.0, 5.0, 9.0])):
        A = Q @ np.diag(eig) @ Q.T
        A = 0.5 * (A + A.T)
        b = rng.normal(size=6)
        A0, b0 = A.copy(), b.copy()
        x, L = np.full(6, np.nan), np.empty((6, 6))
        solve_spd_into(A, b, L, x)
        assert np.allclose(x, np.linalg.solve(A0, b0), rtol=1e-12, atol=1e-12), eig
        assert np.array_equal(A, A0) and np.array_equal(b, b0)
        if eig.min() > 0:  # the factor, for callers that reuse it
            assert np.allclose(np.tril(L) @ np.tril(L).T, A0, rtol=1e-12, atol=1e-12)
        else:  # no factor: NaN, not a wrong one
            assert np.isnan(L).all()
    x = np.zeros(2)
    solve_spd_into(np.array([[1.0, 2.0], [2.0, 4.0]]), np.array([1.0, 1.0]), np.empty((2, 2)), x)
    assert np.isnan(x).all()
