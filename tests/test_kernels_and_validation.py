"""The compiled dynamics kernel against the numpy reference, joint armature, and input checks
added with them (angle-only ``_deg`` keys, self-quadratic damping, end effector must be a link)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import ROBOTS, random_configuration, random_velocity

from uvms import load_robot
from uvms.conventions import skew
from uvms.exceptions import RobotDescriptionError


def test_kernel_matches_numpy_reference(robot, rng):
    """M and h = C + D + g from the numba kernel equal the numpy terms to round-off."""
    for _ in range(5):
        q = random_configuration(robot, rng)
        v = random_velocity(robot, rng)
        vc, ac = rng.normal(scale=0.3, size=3), rng.normal(scale=0.1, size=3)
        M, h = robot._evaluate(q, v, vc, ac)
        T = robot._evaluate(q, v, vc, ac, separate=True)
        np.testing.assert_allclose(M, T.M, rtol=1e-12, atol=1e-9 * np.abs(T.M).max())
        ref = T.coriolis + T.damping + T.restoring
        np.testing.assert_allclose(h, ref, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(ref).max()))


def test_thrust_matrix_is_virtual_work_of_each_thruster(eelume, rng):
    """Column k of B is J^T of the thruster's unit wrench: a virtual displacement dq does the work
    f_k . (velocity of the thruster point along its axis)."""
    q = random_configuration(eelume, rng)
    B = eelume.thrust_matrix(q).copy()
    m, d = eelume.model, eelume.model.createData()
    for k, th in enumerate(eelume.description.thrusters):
        fid = m.getFrameId(th.link, pin.BODY)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        J = pin.getFrameJacobian(m, d, fid, pin.LOCAL)
        # velocity of the thruster point along its axis, in the link frame
        Jp = J[:3] - skew(th.position) @ J[3:]  # v_p = v + w x p = v - p x w
        np.testing.assert_allclose(B[:, k], Jp.T @ th.axis, atol=1e-12)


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
    from uvms.hydrodynamics import sname_matrix
    Q = sname_matrix({"Nrr": -1.0}, "quadratic", rho=1000.0, length=2.0)
    assert Q[5, 5] == pytest.approx(-0.5 * 1000.0 * 2.0**5)


def _paper_setups():
    from uvms.mission import load_mission
    return load_mission(ROBOTS.parent / "config/missions/paper.yaml").robots


def test_compiled_controller_kernels_match_numpy_references(rng):
    """Task priority, allocation and AGSTA: compiled kernels == numpy references (round-off)."""
    import copy

    from uvms.agsta import Agsta
    from uvms.allocation import allocate, allocate_reference
    from uvms.kinematics import Kinematics

    for setup in _paper_setups().values():
        robot = setup.robot
        kin = Kinematics(robot)
        for _ in range(5):
            q = random_configuration(robot, rng, position_scale=1.0)
            kin.update(q, random_velocity(robot, rng))
            refs = {t.name: t.default_reference(kin) for t in setup.solver.tasks}
            for ref in refs.values():  # non-trivial commands
                if ref.position is not None:
                    ref.position = ref.position + rng.normal(scale=0.1, size=3)
                    ref.velocity = rng.normal(scale=0.1, size=3)
                if ref.values is not None:
                    ref.values = ref.values + rng.normal(scale=0.1, size=ref.values.size)
            if setup.solver.weight is not None:
                setup.solver.weight.rule = "smooth"  # stateless, so both calls see the same W
            z_fast = setup.solver.solve(kin, refs)
            z_ref = setup.solver.solve_reference(kin, refs)
            np.testing.assert_allclose(z_fast, z_ref, rtol=1e-10, atol=1e-12)
            B = robot.thrust_matrix_from_data().copy()
            tau = rng.normal(scale=20.0, size=robot.nv)
            for a, b in zip(allocate(B, tau, robot.actuator_limits),
                            allocate_reference(B, tau, robot.actuator_limits), strict=True):
                np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-9)
        ag1 = Agsta(setup.gains)
        ag2 = copy.deepcopy(ag1)
        for _ in range(50):
            sigma = rng.normal(scale=1e-2, size=robot.nv)
            np.testing.assert_allclose(ag1.control(sigma, 1e-3), ag2.control_reference(sigma, 1e-3),
                                       rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ag1.k1, ag2.k1, rtol=1e-12)
        np.testing.assert_allclose(ag1.z, ag2.z, rtol=1e-12, atol=1e-12)


def test_compiled_reference_model_error_and_weights_match_numpy(rng):
    import copy

    from uvms.agsta import configuration_error
    from uvms.conventions import rpy_to_quat
    from uvms.kernels import configuration_error as configuration_error_k
    from uvms.reference import QuaternionReferenceModel, ReferenceModelParams

    m1 = QuaternionReferenceModel(ReferenceModelParams(0.3, 1.0), rpy_to_quat([0.1, -0.2, 1.6]))
    m2 = copy.deepcopy(m1)
    target = rpy_to_quat([0.3, 0.4, -2.9])  # more than 90 deg away, both ways round tested
    for _ in range(3000):
        m1.step(target, 1e-3)
        m2.step_reference(target, 1e-3)
    np.testing.assert_allclose(m1.q, m2.q, atol=1e-10)
    np.testing.assert_allclose(m1.omega, m2.omega, atol=1e-10)

    for setup in _paper_setups().values():
        robot = setup.robot
        for _ in range(5):
            q = random_configuration(robot, rng)
            q_d = random_configuration(robot, rng)
            e_ref, s_ref = configuration_error(q, q_d)
            e = np.empty(robot.nv)
            assert configuration_error_k(q, q_d, e) == s_ref
            np.testing.assert_allclose(e, e_ref, atol=1e-12)
        w = setup.solver.weight
        w.reset()
        w2 = copy.deepcopy(w)
        theta = robot.neutral()[7:]
        for _ in range(20):
            theta = np.clip(theta + rng.normal(scale=0.05, size=theta.size), robot.joint_lower + 0.01,
                            robot.joint_upper - 0.01)
            np.testing.assert_allclose(w.weights(theta), w2.weights_reference(theta), rtol=1e-12)


def test_fused_task_fill_matches_jacobian_and_command(rng):
    from uvms.kinematics import Kinematics

    for setup in _paper_setups().values():
        robot = setup.robot
        kin = Kinematics(robot)
        for _ in range(5):
            kin.update(random_configuration(robot, rng), random_velocity(robot, rng))
            for task in setup.solver.tasks:
                ref = task.default_reference(kin)
                if ref.position is not None:
                    ref.position = ref.position + rng.normal(scale=0.1, size=3)
                    ref.velocity = rng.normal(scale=0.1, size=3)
                    ref.omega = rng.normal(scale=0.1, size=3)
                    ref.quaternion = -ref.quaternion  # the task must fix the sign
                J = np.zeros((task.dim, robot.nv))
                c = np.zeros(task.dim)
                task.fill(kin, ref, J, c)
                np.testing.assert_allclose(J, task.jacobian(kin, ref), atol=1e-14)
                np.testing.assert_allclose(c, task.command(kin, ref), atol=1e-14)


def test_compiled_body_kinematics_match_pinocchio(robot, rng):
    """Body placements, velocities and Jdot zeta of the compiled recursion == Pinocchio's data.oMi,
    data.v, data.a."""
    from uvms.kinematics import Kinematics

    kin = Kinematics(robot)
    for _ in range(5):
        q = random_configuration(robot, rng)
        v = random_velocity(robot, rng)
        kin.update(q, v)
        d = robot.data
        for i in range(robot.model.njoints - 1):
            np.testing.assert_allclose(robot._Rw[i], d.oMi[i + 1].rotation, atol=1e-13)
            np.testing.assert_allclose(robot._pw[i], d.oMi[i + 1].translation, atol=1e-13)
            np.testing.assert_allclose(robot._A0[i], d.a[i + 1].vector, atol=1e-12)
            np.testing.assert_allclose(robot._Vb[i], d.v[i + 1].vector, atol=1e-13)
        p, R = robot.end_effector_pose(q)
        np.testing.assert_allclose(kin.ee_pos, p, atol=1e-13)
        np.testing.assert_allclose(kin.ee_R, R, atol=1e-13)
        np.testing.assert_allclose(kin.J_ee_world, robot.end_effector_jacobian(q), atol=1e-12)
