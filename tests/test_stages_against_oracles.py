"""uvms' compiled stages against the independent oracles of ``tests/oracles.py``, joint armature,
and input checks (angle-only ``_deg`` keys, self-quadratic damping, end effector must be a link).

Each stage of the loop has one implementation, the compiled one; here it meets the numpy/Pinocchio
oracle at random states: the terms of eq. (2) (each link in its own hydrodynamic frame in the
oracle, the body-tree recursions in uvms), B(theta), the kinematics, the task rows, the task
priority with the joint-limit weights, the allocation, the tracking errors and AGSTA, and the
reference models. Tolerances are round-off, from the measured differences.
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest
import yaml
from conftest import ROBOTS, ROOT, random_configuration, random_velocity

from uvms import load_robot
from uvms.app.mission import load_mission
from uvms.control.allocation import AllocationRule, allocate
from uvms.control.controllers.agsta import Agsta
from uvms.control.controllers.base import ControlSignals
from uvms.control.priority import DampingRule, TaskStack
from uvms.control.references import QuaternionReference, ReferenceModelParams, VectorReference
from uvms.control.weights import RULES
from uvms.exceptions import RobotDescriptionError
from uvms.model.conventions import rpy_to_quat, skew
from uvms.model.hydrodynamics import sname_matrix
from uvms.model.robot import Current
from uvms.sim.integrate import exp

PAPER = ROOT / "config" / "missions" / "paper.yaml"
RULE_NAMES = {v: k for k, v in RULES.items()}


def _close(got, want, tol: float, what: str = "") -> None:
    """|got - want| <= tol max(1, |want|), elementwise bound on the largest entry's scale."""
    np.testing.assert_allclose(got, want, rtol=0, atol=tol * max(1.0, np.abs(want).max()), err_msg=what)


# -- dynamics and actuation -----------------------------------------------------------------------
def test_dynamics_terms_match_the_oracle(robot, rng):
    """M, M_RB, C zeta, D zeta, g and zeta_dot in an accelerating current equal the oracle's.

    Measured over 100 random states per robot (relative to max(1, |term|)): M 1.2e-15, M_RB 0,
    coriolis 1.6e-14, damping 5.4e-15, restoring 8.5e-14, zeta_dot 6.3e-14, and at most 1.3e-13
    over another 150; the bound is 1e-12. Since M_RB is uvms' own composite recursion and no
    longer Pinocchio's crba: M 2.1e-15, M_RB 3.6e-15, coriolis 2.3e-14, damping 4.1e-15, restoring
    8.3e-14 (the terms only, 100 states per robot, seed 0).
    """
    for _ in range(5):
        q = random_configuration(robot, rng)
        v = random_velocity(robot, rng)
        vc0, ac = rng.normal(scale=0.3, size=3), rng.normal(scale=0.1, size=3)
        current = lambda time, vc0=vc0, ac=ac: vc0 + ac * time  # noqa: E731
        t = 0.4
        vc_t, ac_t = Current(current)(t)  # what the robot sees: the oracle gets the same values
        np.testing.assert_allclose(ac_t, ac, rtol=1e-9)
        got = robot.terms(q, v, current, t)
        want = oracles.dynamics_terms(robot, q, v, vc_t, ac_t)
        for key, w in want.items():
            _close(getattr(got, key), w, 1e-12, key)
        np.testing.assert_allclose(got.M, got.M.T, rtol=0, atol=1e-13 * np.abs(got.M).max())
        tau = rng.normal(size=robot.nv) * 0.1 * np.diag(want["M"])
        _close(robot.forward_dynamics(q, v, tau, current, t),
               oracles.forward_dynamics(robot, q, v, tau, vc_t, ac_t), 1e-12, "zeta_dot")


def test_thrust_matrix_matches_the_oracle(robot, rng):
    """B(theta) == the oracle's (measured: 2e-15 at most, bound 1e-12)."""
    for _ in range(5):
        q = random_configuration(robot, rng)
        np.testing.assert_allclose(robot.thrust_matrix(q), oracles.thrust_matrix(robot, q), rtol=0,
                                   atol=1e-12)


def test_thrust_matrix_is_virtual_work_of_each_thruster(eelume, rng):
    """Column k of B is J^T of the thruster's unit wrench: a virtual displacement dq does the work
    f_k . (velocity of the thruster point along its axis)."""
    q = random_configuration(eelume, rng)
    B = eelume.thrust_matrix(q)
    m, d = eelume.model, eelume.model.createData()
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    for k, th in enumerate(eelume.description.thrusters):
        fid = m.getFrameId(th.link, pin.BODY)
        J = pin.getFrameJacobian(m, d, fid, pin.LOCAL)
        # velocity of the thruster point along its axis, in the link frame
        Jp = J[:3] - skew(th.position) @ J[3:]  # v_p = v + w x p = v - p x w
        np.testing.assert_allclose(B[:, k], Jp.T @ th.axis, atol=1e-12)


# -- kinematics -----------------------------------------------------------------------------------
def test_kinematics_match_pinocchio(robot, rng):
    """robot.kinematics (the loop's computation): body placements, velocities and Jdot zeta ==
    Pinocchio's data.oMi, data.v, data.a; end-effector pose and Jacobian == the oracle's; the
    quaternion is R_e's (up to its sign); rpy is the base's."""
    model = robot.model
    d = model.createData()
    for _ in range(5):
        q = random_configuration(robot, rng)
        v = random_velocity(robot, rng)
        kin = robot.kinematics(q, v)
        pin.forwardKinematics(model, d, q, v, np.zeros(model.nv))
        for i in range(model.njoints - 1):
            np.testing.assert_allclose(kin.R_world[i], d.oMi[i + 1].rotation, atol=1e-13)
            np.testing.assert_allclose(kin.p_world[i], d.oMi[i + 1].translation, atol=1e-12)
            np.testing.assert_allclose(kin.a_bias[i], d.a[i + 1].vector, atol=1e-12)
            np.testing.assert_allclose(kin.v_body[i], d.v[i + 1].vector, atol=1e-13)
        p, R, J = oracles.ee_kinematics(robot, q)
        np.testing.assert_allclose(kin.ee_pos, p, atol=1e-12)
        np.testing.assert_allclose(kin.ee_R, R, atol=1e-13)
        np.testing.assert_allclose(kin.ee_J, J, atol=1e-12)
        q_ref = oracles.R_to_quat(R)
        np.testing.assert_allclose(kin.ee_quat * np.sign(kin.ee_quat @ q_ref), q_ref, atol=1e-12)
        np.testing.assert_allclose(kin.rpy, oracles.base_rpy(q), atol=1e-12)
        p2, R2 = robot.end_effector_pose(q)
        np.testing.assert_allclose(p2, p, atol=1e-12)
        np.testing.assert_allclose(R2, R, atol=1e-13)
        np.testing.assert_allclose(robot.end_effector_jacobian(q), J, atol=1e-12)


# -- control stages -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper():
    return load_mission(PAPER)


def _randomize_references(task, kin, rng) -> None:
    """Non-trivial references: set-points and rates off the current values."""
    st = task.state
    kind = type(task).__name__
    if kind == "EndEffectorConfiguration":
        st.external[0] = rng.integers(0, 2)  # both: the cooperation's (p_d, v_d) or the reference model's
        p_d, v_d = kin.ee_pos + rng.normal(scale=0.1, size=3), rng.normal(scale=0.1, size=3)
        st.p_d[:], st.v_d[:] = p_d, v_d
        st.position.out[:], st.position.xd[:] = p_d, v_d
        q_d = oracles.qmul(kin.ee_quat, np.concatenate(([1.0], rng.normal(scale=0.2, size=3))))
        q_d /= np.linalg.norm(q_d)
        st.attitude.out[:] = q_d if rng.random() < 0.5 else -q_d  # the task must fix the sign
        st.attitude.omega[:] = rng.normal(scale=0.1, size=3)
    else:
        ref = st.reference
        ref.out[:] = ref.out + rng.normal(scale=0.1, size=ref.out.size)
        ref.xd[:] = rng.normal(scale=0.1, size=ref.out.size)


def _oracle_rows(task, robot, q) -> tuple[np.ndarray, np.ndarray]:
    """J and c of a task by the oracle, from the task's parameters and references."""
    st = task.state
    kind = type(task).__name__
    if kind == "EndEffectorConfiguration":
        p, R, J = oracles.ee_kinematics(robot, q)
        q_d = st.attitude.out if st.attitude.out[0] >= 0 else -st.attitude.out  # eq. (14): eta_d >= 0
        q_e = oracles.R_to_quat(R)
        q_e = q_e if q_e @ q_d >= 0 else -q_e
        external = bool(st.external[0])
        p_d, v_d = (st.p_d, st.v_d) if external else (st.position.out, st.position.xd)
        return oracles.ee_task(p, q_e, J, R, p_d, v_d, external, q_d, st.attitude.omega, st.gain)
    ref = st.reference
    if kind == "BaseAttitude":
        return oracles.base_attitude_task(oracles.base_rpy(q), robot.nv, st.axes, ref.out, ref.xd, st.gain)
    if kind == "JointPosture":
        return oracles.joint_posture_task(q, robot.nv, st.joints, ref.out, ref.xd, st.gain)
    assert kind == "BasePosition", kind
    return oracles.base_position_task(q, robot.nv, st.axes, ref.out, ref.xd, st.gain)


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_task_rows_and_task_priority_match_the_oracle(paper, name, rng):
    """The paper's task stacks: every task's J and c, the joint-limit weights (Sarkar's direction
    test run in step with the oracle's) and zeta_d of eq. (25) equal the oracle's SVD-by-SVD
    solution.

    Measured over 500 random states per robot: J 1.3e-14, c 2.6e-15, W 0 (all absolute), zeta_d
    3.5e-13 relative to max(1, |zeta_d|); the bounds are 1e-12 and 1e-11.
    """
    setup = paper.robots[name]
    robot = setup.robot
    w = setup.weight
    w.reset()
    weight_oracle = oracles.JointLimitWeights(w.lower, w.upper, w.base_weight, RULE_NAMES[w.rule], w.margin)
    stack = TaskStack.build(setup.levels, robot.nv, w)
    rule = DampingRule()
    kinds = {type(t).__name__ for t in stack.tasks}
    assert "EndEffectorConfiguration" in kinds and "BaseAttitude" in kinds
    theta = robot.neutral()[7:]
    for _ in range(20):
        q = random_configuration(robot, rng, position_scale=1.0)
        # joints by small steps, so that Sarkar's test sees both directions
        theta = np.clip(theta + rng.normal(scale=0.05, size=theta.size), robot.joint_lower + 0.01,
                        robot.joint_upper - 0.01)
        q[7:] = theta
        kin = robot.kinematics(q, random_velocity(robot, rng))
        for task in stack.tasks:
            _randomize_references(task, kin, rng)
        stack.fill(kin)
        Js, cs = [], []
        for task in stack.tasks:
            J, c = _oracle_rows(task, robot, q)
            rows = stack.rows(task)
            np.testing.assert_allclose(stack.J[rows], J, rtol=0, atol=1e-12, err_msg=task.name)
            np.testing.assert_allclose(stack.c[rows], c, rtol=0, atol=1e-12, err_msg=task.name)
            Js.append(J)
            cs.append(c)
        zeta_d = stack.solve(q)
        W = weight_oracle(q[7:])
        np.testing.assert_allclose(stack.w, W, rtol=1e-12)
        want = oracles.task_priority(np.vstack(Js), np.concatenate(cs), stack.bounds, W, rule.epsilon,
                                     rule.lambda_max, rule.rank_tol)
        _close(zeta_d, want, 1e-11, "zeta_d")


def test_allocation_matches_the_oracle(robot, rng):
    """u_cmd, u = clip(u_cmd) and tau = B u of the damped least-squares allocation, undamped and
    near a singularity (a direction of generalized force almost lost), with saturation.

    Measured over 180 cases per robot: 4.2e-13 relative to max(1, |value|) (Eelume, damped); the
    bound is 1e-11.
    """
    rule = AllocationRule()
    lim = robot.actuator_limits
    for k in range(6):
        B = robot.thrust_matrix(random_configuration(robot, rng))
        if k % 2:  # B L loses the direction n but for 1e-9 of it: s_min(B L) ~ 0, damped
            n = rng.normal(size=robot.nv)
            n /= np.linalg.norm(n)
            B = B - (1.0 - 1e-9) * np.outer(n, n @ B)
        tau = rng.normal(size=robot.nv) * 0.5 * np.abs(B * lim).max()
        s_min = np.linalg.svd(B * lim, compute_uv=False)[-1]
        assert (s_min < rule.epsilon) == bool(k % 2)
        got = allocate(B, tau, lim, rule)
        want = oracles.allocate(B, tau, lim, rule.epsilon, rule.lambda_max)
        for g, w, what in zip(got, want, ("u_cmd", "u", "tau"), strict=True):
            _close(g, w, 1e-11, what)


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_tracking_errors_and_agsta_match_the_oracle(paper, name, rng):
    """xi_tilde of eq. (30), the sliding surface (31) and AGSTA's u, z and k1 (eq. 26-34) over 50
    steps at random states, then xi_tilde for far references (measured: u 1.8e-15 relative to
    max(1, |u|), xi_tilde 8.7e-16 at most)."""
    setup = paper.robots[name]
    robot = setup.robot
    assert isinstance(setup.controller, Agsta)
    ctrl = Agsta(setup.controller.gains)  # the paper's gains, fresh states
    oracle = oracles.Agsta(ctrl.gains)
    q, v = robot.neutral(), np.zeros(robot.nv)
    zeta_d, tau = np.zeros(robot.nv), np.zeros(robot.nv)
    sig = ControlSignals.build(q, v, zeta_d, tau)
    dt = 1e-3
    for _ in range(50):
        q[:] = random_configuration(robot, rng)
        sig.q_d[:] = pin.integrate(robot.model, q, rng.normal(scale=0.02, size=robot.nv))
        v[:] = random_velocity(robot, rng, linear=0.02, angular=0.02, joints=0.02)
        zeta_d[:] = random_velocity(robot, rng, linear=0.02, angular=0.02, joints=0.02)
        xi_err = oracles.configuration_error(q, sig.q_d)
        np.testing.assert_allclose(sig.update_errors(), xi_err, rtol=0, atol=1e-14)
        ctrl.control(sig, dt)
        sigma = oracle.sliding_surface(v, zeta_d, xi_err)
        u = oracle.control(sigma, dt)
        np.testing.assert_allclose(ctrl.state.sigma, sigma, rtol=0, atol=1e-14)
        np.testing.assert_allclose(sig.tau_c, u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ctrl.state.k1, oracle.k1, rtol=1e-12)
    np.testing.assert_allclose(ctrl.state.z, oracle.z, rtol=1e-12, atol=1e-12)
    assert np.any(ctrl.state.k1 > np.asarray(ctrl.gains.k1_initial))  # the adaptation ran
    # far references, either sign of q_d's quaternion (the same attitude: the same xi_tilde)
    signs = set()
    for _ in range(20):
        q[:] = random_configuration(robot, rng)
        sig.q_d[:] = random_configuration(robot, rng)
        xi_err = oracles.configuration_error(q, sig.q_d)
        np.testing.assert_allclose(sig.update_errors(), xi_err, rtol=0, atol=1e-13)
        signs.add(bool(oracles.qmul(oracles.qconj(oracles.quat_from_pin(sig.q_d[3:7])),
                                    oracles.quat_from_pin(q[3:7]))[0] >= 0))
        sig.q_d[3:7] *= -1.0
        np.testing.assert_allclose(sig.update_errors(), xi_err, rtol=0, atol=1e-13)
    assert signs == {True, False}  # both branches of sgn(eta_tilde)


def test_reference_models_match_the_oracle(rng):
    """The third-order models of a vector and of an attitude, 3000 explicit Euler steps towards a
    set-point (the attitude more than 90 deg away); measured: the vector model exactly, the
    attitude model within 1.6e-13."""
    params = ReferenceModelParams(1.0, 1.0)
    x0, target = rng.normal(size=3), rng.normal(size=3)
    ref = VectorReference.build([0.0], [x0], params)
    ref.setpoint[:] = target
    oracle = oracles.VectorModel(x0, params.natural_frequency, params.damping)
    oracle.r = target
    for _ in range(3000):
        ref.step(1e-3)
        oracle.step(1e-3)
    np.testing.assert_allclose(ref.out, oracle.out, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.xd, oracle.xd, rtol=0, atol=1e-12)
    assert np.linalg.norm(ref.out - x0) > 0.3 * np.linalg.norm(target - x0)  # it moved (58 % of the way)

    q0, q_target = rpy_to_quat([0.1, -0.2, 1.6]), rpy_to_quat([0.3, 0.4, -2.9])
    assert abs(q0 @ q_target) < np.cos(np.pi / 4)
    att = QuaternionReference.build([0.0], [q0], params)
    att.setpoint[:] = q_target
    oracle_q = oracles.QuaternionModel(q0, params.natural_frequency, params.damping)
    oracle_q.r = q_target
    for _ in range(3000):
        att.step(1e-3)
        oracle_q.step(1e-3)
    np.testing.assert_allclose(att.out, oracle_q.out, rtol=0, atol=1e-10)
    np.testing.assert_allclose(att.omega, oracle_q.w, rtol=0, atol=1e-10)
    assert abs(att.out @ q0) < np.cos(np.pi / 8)  # it turned by more than 45 deg


# -- description: armature and input checks ------------------------------------------------------
def test_armature_adds_reflected_inertia_to_the_joint_diagonal(tmp_path):
    src = ROBOTS / "eelume"
    data = yaml.safe_load((src / "robot.yaml").read_text())
    data["urdf"] = str(src / "eelume.urdf")
    data.pop("joints", None)
    bare_dir = tmp_path / "bare"
    bare_dir.mkdir()
    (bare_dir / "robot.yaml").write_text(yaml.safe_dump(data))
    bare = load_robot(bare_dir)
    geared = load_robot(src)
    q = geared.neutral()
    dM = geared.mass_matrix(q) - bare.mass_matrix(q)
    arm = np.array([geared.description.armature[n] for n in geared.joint_names])
    assert np.all(arm > 0)
    np.testing.assert_allclose(np.diag(dM)[6:], arm, atol=1e-12)
    np.testing.assert_allclose(dM - np.diag(np.diag(dM)), 0.0, atol=1e-12)


def _eelume_yaml(tmp_path, edit):
    src = ROBOTS / "eelume"
    data = yaml.safe_load((src / "robot.yaml").read_text())
    data["urdf"] = str(src / "eelume.urdf")
    edit(data)
    d = tmp_path / "eel"
    d.mkdir(exist_ok=True)
    (d / "robot.yaml").write_text(yaml.safe_dump(data))
    return d


def test_deg_suffix_only_on_angle_keys(tmp_path):
    d = _eelume_yaml(tmp_path, lambda y: y["links"]["link1"].update(volume_deg=10.0))
    with pytest.raises(RobotDescriptionError, match=r"links\.link1\.volume_deg: unknown key"):
        load_robot(d)


def test_unknown_joint_in_joints_section(tmp_path):
    d = _eelume_yaml(tmp_path, lambda y: y["joints"].update(joint9={"armature": 1.0}))
    with pytest.raises(RobotDescriptionError, match=r"joints\.joint9: .*valid joints"):
        load_robot(d)


def test_cross_quadratic_damping_is_refused(tmp_path):
    def edit(y):
        y["links"]["link1"]["damping"]["quadratic"] = {"sname": {"Nvv": -1.0}}
    with pytest.raises(RobotDescriptionError, match="self-quadratic"):
        load_robot(_eelume_yaml(tmp_path, edit))


def test_end_effector_must_be_a_link(tmp_path):
    d = _eelume_yaml(tmp_path, lambda y: y.update(end_effector="joint4"))
    with pytest.raises(RobotDescriptionError, match=r"end_effector: link 'joint4' is not in the URDF"):
        load_robot(d)


def test_quadratic_prime_scaling_of_angular_terms():
    """N = (rho/2) L^5 Nrr r|r|: an angular rate enters squared, so k = 2 + 1 + 2."""
    Q = sname_matrix({"Nrr": -1.0}, "quadratic", rho=1000.0, length=2.0)
    assert Q[5, 5] == pytest.approx(-0.5 * 1000.0 * 2.0**5)


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_an_attitude_set_point_is_reached_whichever_sign_it_is_given_with(paper, name):
    """q and -q are the same attitude: the end-effector task turns the end effector towards a
    set-point given with eta_d < 0 exactly as towards its twin with eta_d > 0 (eq. 14 holds for
    eta_d >= 0; the task takes that sign). Kinematic loop: 3 s of zeta = zeta_d, 17 deg away."""
    setup = paper.robots[name]
    robot, ee = setup.robot, setup.cooperative_task
    angles = {}
    for sign in (1.0, -1.0):
        q = setup.q0.copy()
        stack = TaskStack.build(setup.levels, robot.nv, setup.weight)
        kin = robot.kinematics(q)
        target = oracles.qmul(kin.ee_quat.copy(), np.array([np.cos(0.15), np.sin(0.15), 0.0, 0.0]))
        st = ee.state
        st.external[0] = 0
        st.position.out[:], st.position.xd[:] = kin.ee_pos, 0.0
        st.attitude.out[:], st.attitude.omega[:] = sign * target, 0.0
        for _ in range(3000):
            kin = robot.kinematics(q)
            stack.fill(kin)
            q = exp(q, stack.solve(q), 1e-3)
        kin = robot.kinematics(q)
        angles[sign] = np.degrees(2 * np.arccos(min(1.0, abs(kin.ee_quat @ target))))
    assert angles[1.0] < 14.0  # measured 11.3 (Phoenix) and 9.4 deg (Eelume) from 17.2
    assert angles[-1.0] == pytest.approx(angles[1.0], abs=1e-9)


def test_task_values_are_the_task_quantities_and_their_rates_are_J_zeta(rng):
    """Task.value(kin) is x of eq. (10) for every built-in task (the end-effector position and
    eps_e, the base angles, the base position, the joints), and moving along a random zeta for
    1e-6 s changes it by J zeta 1e-6 (pink's finite-difference check along pin.integrate).
    Measured over 200 states: values 4e-16 apart from the oracle's; the finite differences
    1.6e-6 relative (the O(h) of a forward difference)."""
    from uvms.control.references import QuaternionReference
    from uvms.control.tasks.base_attitude import BaseAttitude
    from uvms.control.tasks.base_position import BasePosition
    from uvms.control.tasks.end_effector import EndEffectorConfiguration
    from uvms.control.tasks.joint_posture import JointPosture

    robot = load_robot(ROBOTS / "eelume")
    const = VectorReference.constant
    level = QuaternionReference.build([0.0], [np.array([1.0, 0.0, 0.0, 0.0])], None)
    tasks = [EndEffectorConfiguration("ee", np.ones(6), const(np.zeros(3)), level),
             BaseAttitude("att", np.ones(2), ["roll", "yaw"], const(np.zeros(2))),
             BasePosition("pos", np.ones(3), ["north", "east", "down"], const(np.zeros(3))),
             JointPosture("jp", np.ones(2), [1, 3], const(np.zeros(2)))]
    for _ in range(10):
        q = random_configuration(robot, rng, rotation_scale=1.0)
        p, R, _ = oracles.ee_kinematics(robot, q)
        qe = oracles.R_to_quat(R)
        want = {"ee": np.concatenate((p, qe[1:])), "att": oracles.base_rpy(q)[[0, 2]], "pos": q[:3],
                "jp": q[7:][[1, 3]]}
        h = 1e-6
        zeta = random_velocity(robot, rng)
        for task in tasks:
            x0 = task.value(robot.kinematics(q))
            np.testing.assert_allclose(x0, want[task.name], rtol=0, atol=1e-12, err_msg=task.name)
            J = task.jacobian(robot.kinematics(q))
            x1 = task.value(robot.kinematics(pin.integrate(robot.model, q, zeta * h)))
            np.testing.assert_allclose((x1 - x0) / h, J @ zeta, rtol=1e-5, atol=1e-6, err_msg=task.name)
