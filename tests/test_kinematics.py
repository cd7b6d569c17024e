"""Kinematics: end-effector Jacobians, the configuration manifold and the attitude conventions.

uvms' kinematics (:meth:`uvms.model.robot.Robot.kinematics` and the functions built on it) are
checked against Pinocchio's frame placements, Jacobians and velocities, against finite differences
of Pinocchio's poses along ``pin.integrate``, and against hand-derived closed forms; never against
uvms itself. The last tests check the oracles' T_eps, T_nb and quat_error_world (tests/oracles.py,
the references of the task tests) against first principles.

Conventions under test: NED world, FRD bodies; Pinocchio q = [p, quat(x, y, z, w), theta] and
v = zeta = [v_body, omega_body, theta_dot]; standalone quaternions scalar first [eta, eps].
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest
from conftest import (
    FULL_BASE_ACTUATION,
    random_configuration,
    random_velocity,
    urdf_joint,
    urdf_link,
    urdf_robot,
)
from oracles import R_to_quat, T_eps, T_nb, quat_error_world

from uvms import load_robot
from uvms.model.conventions import (
    matrix_to_quat,
    matrix_to_rpy,
    quat_conjugate,
    quat_from_pin,
    quat_multiply,
    quat_to_matrix,
    quat_to_pin,
    rpy_to_matrix,
    rpy_to_quat,
    skew,
)
from uvms.model.kinematics import integrate_configuration


# -- hand-made rotations (independent of uvms and of pin.rpy) -----------------------------------
def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def random_unit_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[0] > 0 else -q


def pinocchio_ee_pose(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The end-effector frame's placement by Pinocchio (data.oMf), not by uvms."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    M = data.oMf[robot.ee_frame]
    return M.translation.copy(), M.rotation.copy()


def finite_difference_jacobian(robot, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central differences of Pinocchio's end-effector pose along every tangent direction e_k of
    the configuration manifold (``pin.integrate``).

    Linear rows: d p_ee / d eps; angular rows: log3(R(q+) R(q-)^T) / (2 eps), both in world axes.
    """
    J = np.zeros((6, robot.nv))
    for k in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[k] = eps
        p_plus, R_plus = pinocchio_ee_pose(robot, pin.integrate(robot.model, q, dq))
        p_minus, R_minus = pinocchio_ee_pose(robot, pin.integrate(robot.model, q, -dq))
        J[:3, k] = (p_plus - p_minus) / (2 * eps)
        J[3:, k] = pin.log3(R_plus @ R_minus.T) / (2 * eps)
    return J


# -- the robot's kinematics vs Pinocchio -------------------------------------------------------
def test_kinematics_are_pinocchios_frame_placement_jacobian_and_velocity(robot, rng):
    """Every field of ``Robot.kinematics(q, v)`` against Pinocchio's frame functions: the placement
    data.oMf, the LOCAL_WORLD_ALIGNED frame Jacobian, the frame velocity (so ee_J maps zeta, the
    body-frame base velocity, and not dq/dt), the base rotation data.oMi and its ZYX angles."""
    model = robot.model
    data = model.createData()
    for _ in range(5):
        q = random_configuration(robot, rng)
        v = random_velocity(robot, rng)
        kin = robot.kinematics(q, v)
        pin.forwardKinematics(model, data, q, v)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        M = data.oMf[robot.ee_frame]
        np.testing.assert_array_equal(kin.q, q)
        np.testing.assert_array_equal(kin.v, v)
        np.testing.assert_allclose(kin.ee_pos, M.translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.ee_R, M.rotation, rtol=0, atol=1e-13)
        J = pin.getFrameJacobian(model, data, robot.ee_frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(kin.ee_J, J, rtol=0, atol=1e-12)
        twist = pin.getFrameVelocity(model, data, robot.ee_frame, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(kin.ee_J @ v, twist.vector, rtol=0, atol=1e-12)
        # the quaternion of ee_R, whichever of q and -q the sign continuity picked
        quat = R_to_quat(M.rotation)
        np.testing.assert_allclose(kin.ee_quat * np.sign(kin.ee_quat @ quat), quat, rtol=0, atol=1e-13)
        np.testing.assert_allclose(kin.R_base, data.oMi[1].rotation, rtol=0, atol=1e-14)
        np.testing.assert_allclose(kin.rpy, pin.rpy.matrixToRpy(data.oMi[1].rotation), rtol=0, atol=1e-12)
        # the functions that return one quantity return the same
        p_ee, R_ee = robot.end_effector_pose(q)
        np.testing.assert_allclose(p_ee, M.translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(R_ee, M.rotation, rtol=0, atol=1e-13)
        np.testing.assert_allclose(robot.end_effector_jacobian(q), J, rtol=0, atol=1e-12)


def test_returned_pose_and_jacobian_are_not_overwritten_by_later_calls(eelume, rng):
    """``Robot.kinematics`` hands out its workspace, but ``end_effector_pose`` and
    ``end_effector_jacobian`` return arrays of the caller's own: a later call leaves them alone."""
    q1, q2 = random_configuration(eelume, rng), random_configuration(eelume, rng)
    p1, R1 = eelume.end_effector_pose(q1)
    J1 = eelume.end_effector_jacobian(q1)
    kept = p1.copy(), R1.copy(), J1.copy()
    eelume.end_effector_pose(q2)
    eelume.end_effector_jacobian(q2)
    eelume.kinematics(q2, random_velocity(eelume, rng))
    assert not np.allclose(eelume.end_effector_pose(q2)[0], kept[0])  # q2 is elsewhere
    for now, then in zip((p1, R1, J1), kept, strict=True):
        np.testing.assert_array_equal(now, then)


def test_end_effector_quaternion_sign_is_continuous_over_a_full_turn(eelume):
    """ee_quat is the quaternion of ee_R with its sign kept continuous between calls (a smooth task
    value), not the eta >= 0 one. Turning the base about the vertical by delta turns ee_R by
    Rz(delta) in world axes, so the quaternion becomes qz(delta) (x) q and moves by exactly
    |qz(delta) - 1| = 2 sin(delta/4); after a full turn it is -q of where it started (unit
    quaternions cover the rotations twice)."""
    q = eelume.configuration(joints=[0.3, -0.2, 0.4, 0.1])
    start = eelume.kinematics(q).ee_quat.copy()
    assert abs(start[0]) > 0.5  # far from eta = 0 (where q and -q both have eta >= 0)
    prev = start
    steps = np.linspace(0.0, 2.0 * np.pi, 73)
    for psi in steps[1:]:
        q[3:7] = quat_to_pin(rpy_to_quat([0.0, 0.0, psi]))
        kin = eelume.kinematics(q)
        quat = kin.ee_quat.copy()
        assert np.linalg.norm(quat - prev) == pytest.approx(2.0 * np.sin(steps[1] / 4.0), abs=1e-12)
        np.testing.assert_allclose(quat_to_matrix(quat), kin.ee_R, rtol=0, atol=1e-13)
        prev = quat
    np.testing.assert_allclose(prev, -start, rtol=0, atol=1e-12)


# -- end-effector Jacobian vs finite differences -----------------------------------------------
def test_end_effector_jacobian_matches_finite_differences(robot, rng):
    for _ in range(5):
        q = random_configuration(robot, rng)
        J = robot.end_effector_jacobian(q)
        assert J.shape == (6, robot.nv)
        J_fd = finite_difference_jacobian(robot, q)
        np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-7 * max(1.0, np.abs(J_fd).max()))
        # the base columns are never trivial: a floating base moves its end effector
        assert np.linalg.matrix_rank(J[:, :6]) == 6


def test_end_effector_jacobian_predicts_motion(robot, rng):
    """A small finite motion along random zeta: p_ee moves by J_lin zeta dt to second order."""
    q = random_configuration(robot, rng)
    zeta = rng.normal(size=robot.nv)
    J = robot.end_effector_jacobian(q)
    p0, R0 = pinocchio_ee_pose(robot, q)
    errs = []
    for dt in (1e-3, 5e-4):
        p1, R1 = pinocchio_ee_pose(robot, pin.integrate(robot.model, q, zeta * dt))
        e_lin = p1 - p0 - J[:3] @ zeta * dt
        e_ang = pin.log3(R1 @ R0.T) - J[3:] @ zeta * dt
        errs.append(np.linalg.norm(np.concatenate((e_lin, e_ang))))
    # the remainder is O(dt^2): halving dt divides it by about 4
    assert 3.0 < errs[0] / errs[1] < 5.0


# -- hand-derived Jacobians ----------------------------------------------------------------------
# Floating base at p with attitude R (base to world), zeta = [v, omega, theta_dot] in the base
# frame. An end effector at r(theta) in the base frame sits at p_ee = p + R r, so
#     p_ee_dot = R v + R (omega x r) + R dr/dtheta theta_dot = R v - R S(r) omega + R dr/dtheta theta_dot,
#     omega_ee (world) = R omega + sum_i R a_i theta_dot_i           (a_i: joint axis in the base frame)
# and, in world axes,
#     J = [[R, -R S(r), R dr/dtheta], [0, R, R [a_1 ... a_n]]].
#
# Planar 3R arm of y-revolute joints (like Phoenix's): joint 1 at o in the base frame, links along
# +z of lengths l1, l2, and the end effector l3 beyond joint 3. With s_k = theta_1 + ... + theta_k
# and Ry(a) [0, 0, l] = [l sin a, 0, l cos a]:
#     r = o + sum_k l_k [sin s_k, 0, cos s_k],
#     dr/dtheta_i = sum_{k >= i} l_k [cos s_k, 0, -sin s_k],       a_i = [0, 1, 0].
ARM_O = np.array([0.4, 0.1, 0.3])
ARM_L = np.array([0.6, 0.5, 0.25])


def planar_arm_urdf() -> str:
    l1, l2, l3 = ARM_L
    cyl = '<cylinder radius="0.04" length="0.5"/>'
    return urdf_robot(
        "planar3r",
        urdf_link("base", 50.0, com=(0.0, 0.0, 0.05), inertia=(2.0, 4.0, 4.0),
                  geometry='<box size="1.0 0.6 0.4"/>'),
        urdf_joint("j1", "base", "link1", xyz=ARM_O, axis=(0, 1, 0), effort=30.0),
        urdf_link("link1", 2.0, com=(0, 0, l1 / 2), inertia=(0.06, 0.06, 0.002), geometry=cyl),
        urdf_joint("j2", "link1", "link2", xyz=(0, 0, l1), axis=(0, 1, 0), effort=20.0),
        urdf_link("link2", 1.5, com=(0, 0, l2 / 2), inertia=(0.03, 0.03, 0.001), geometry=cyl),
        urdf_joint("j3", "link2", "link3", xyz=(0, 0, l2), axis=(0, 1, 0), effort=10.0),
        urdf_link("link3", 0.8, com=(0, 0, l3 / 2), inertia=(0.005, 0.005, 0.0005), geometry=cyl),
        urdf_joint("ee_joint", "link3", "ee", kind="fixed", xyz=(0, 0, l3)),
        urdf_link("ee", None),
    )


def planar_arm_closed_form(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """r(theta) and dr/dtheta (3 x 3) of the planar arm, in the base frame."""
    s = np.cumsum(theta)
    r = ARM_O + sum(ARM_L[k] * np.array([np.sin(s[k]), 0.0, np.cos(s[k])]) for k in range(3))
    dr = np.zeros((3, 3))
    for i in range(3):
        for k in range(i, 3):
            dr[:, i] += ARM_L[k] * np.array([np.cos(s[k]), 0.0, -np.sin(s[k])])
    return r, dr


def floating_base_jacobian(R: np.ndarray, r: np.ndarray, dr: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """J = [[R, -R S(r), R dr], [0, R, R axes]] (see the derivation above)."""
    n = dr.shape[1]
    J = np.zeros((6, 6 + n))
    J[:3, :3] = R
    J[:3, 3:6] = -R @ skew(r)
    J[:3, 6:] = R @ dr
    J[3:, 3:6] = R
    J[3:, 6:] = R @ axes
    return J


@pytest.fixture
def planar_arm(write_robot):
    d = write_robot(planar_arm_urdf(), {"base_link": "base", "end_effector": "ee",
                                        "base_actuation": FULL_BASE_ACTUATION}, name="planar3r")
    return load_robot(d)


def test_planar_arm_jacobian_closed_form(planar_arm, rng):
    robot = planar_arm
    assert robot.nv == 9
    for _ in range(6):
        q = random_configuration(robot, rng)
        R, p, theta = robot.base_rotation(q), q[:3], q[7:]
        r, dr = planar_arm_closed_form(theta)
        p_ee, R_ee = robot.end_effector_pose(q)
        np.testing.assert_allclose(p_ee, p + R @ r, atol=1e-12)
        np.testing.assert_allclose(R_ee, R @ rot_y(theta.sum()), atol=1e-12)
        J_hand = floating_base_jacobian(R, r, dr, np.tile([[0.0], [1.0], [0.0]], (1, 3)))
        np.testing.assert_allclose(robot.end_effector_jacobian(q), J_hand, atol=1e-12)


def test_planar_arm_is_planar(planar_arm, rng):
    """y-revolute joints move the end effector in the base x-z plane and rotate it about base y."""
    q = random_configuration(planar_arm, rng)
    J = planar_arm.end_effector_jacobian(q)
    RT = planar_arm.base_rotation(q).T
    J_base = np.vstack((RT @ J[:3, 6:], RT @ J[3:, 6:]))
    np.testing.assert_allclose(J_base[[1, 3, 5]], 0.0, atol=1e-12)
    np.testing.assert_allclose(J_base[4], 1.0, atol=1e-12)


# One-joint toys. Joint frame at o with axes R_o = Rz(c) Ry(b) Rx(a) (URDF rpy = (a, b, c)) in the
# base frame, end effector at d in the child frame.
#   revolute about the joint z-axis: r = o + R_o Rz(theta) d, axis a = R_o z,
#       dr/dtheta = a x (R_o Rz(theta) d), angular column R a;
#   prismatic along the joint x-axis: r = o + R_o (theta x + d), dr/dtheta = R_o x, no rotation.
TOY_O = np.array([0.3, -0.2, 0.15])
TOY_RPY = np.array([0.3, -0.2, 0.5])
TOY_D = np.array([0.25, 0.1, -0.05])


@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_one_joint_toy_jacobian_closed_form(write_robot, rng, kind):
    axis = (0, 0, 1) if kind == "revolute" else (1, 0, 0)
    urdf = urdf_robot(
        "toy",
        urdf_link("base", 20.0, inertia=(1.0, 2.0, 2.0), geometry='<box size="0.8 0.5 0.3"/>'),
        urdf_joint("j", "base", "tool", kind=kind, xyz=TOY_O, rpy=TOY_RPY, axis=axis,
                   lower=-1.0, upper=1.0, effort=5.0),
        urdf_link("tool", 1.0, com=TOY_D / 2, inertia=(0.01, 0.01, 0.01)),
        urdf_joint("tip", "tool", "ee", kind="fixed", xyz=TOY_D),
        urdf_link("ee", None),
    )
    robot = load_robot(write_robot(urdf, {"base_link": "base", "end_effector": "ee",
                                          "base_actuation": FULL_BASE_ACTUATION}))
    R_o = rot_z(TOY_RPY[2]) @ rot_y(TOY_RPY[1]) @ rot_x(TOY_RPY[0])
    for _ in range(5):
        q = random_configuration(robot, rng)
        R, theta = robot.base_rotation(q), q[7]
        if kind == "revolute":
            a = R_o @ np.array([0.0, 0.0, 1.0])
            r = TOY_O + R_o @ rot_z(theta) @ TOY_D
            dr = np.cross(a, R_o @ rot_z(theta) @ TOY_D)[:, None]
            axes = a[:, None]
            R_ee = R @ R_o @ rot_z(theta)
        else:
            r = TOY_O + R_o @ (theta * np.array([1.0, 0.0, 0.0]) + TOY_D)
            dr = (R_o @ np.array([1.0, 0.0, 0.0]))[:, None]
            axes = np.zeros((3, 1))
            R_ee = R @ R_o
        p_ee, R_ee_uvms = robot.end_effector_pose(q)
        np.testing.assert_allclose(p_ee, q[:3] + R @ r, atol=1e-12)
        np.testing.assert_allclose(R_ee_uvms, R_ee, atol=1e-12)
        np.testing.assert_allclose(robot.end_effector_jacobian(q), floating_base_jacobian(R, r, dr, axes),
                                   atol=1e-12)


# -- configuration manifold ----------------------------------------------------------------------
def test_configuration_velocity_is_body_frame(eelume, rng):
    """q moves with zeta in the base frame: p_dot = R v and R_dot = R S(omega)."""
    q = random_configuration(eelume, rng)
    R = eelume.base_rotation(q)
    v, w = rng.normal(size=3), rng.normal(size=3)
    h = 1e-7
    zeta = np.concatenate((v, w, np.zeros(eelume.n_joints)))
    q1 = pin.integrate(eelume.model, q, zeta * h)
    q0 = pin.integrate(eelume.model, q, -zeta * h)
    np.testing.assert_allclose((q1[:3] - q0[:3]) / (2 * h), R @ v, atol=1e-7)
    R_dot = (eelume.base_rotation(q1) - eelume.base_rotation(q0)) / (2 * h)
    np.testing.assert_allclose(R_dot, R @ skew(w), atol=1e-7)
    # a pure rotation step is exactly R exp(S(omega) dt)
    q2 = pin.integrate(eelume.model, q, np.concatenate((np.zeros(3), w, np.zeros(eelume.n_joints))))
    np.testing.assert_allclose(eelume.base_rotation(q2), R @ pin.exp3(w), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(q2[3:7]), 1.0, atol=1e-14)


EPS = np.finfo(float).eps


def assert_integrates_as_pinocchio(robot, q: np.ndarray, v: np.ndarray, dt: float) -> None:
    """uvms' q (+) v dt (integrate_configuration, the loop's) against ``pin.integrate(q, v dt)``.

    Round-off of both: the position to 8 eps (1 + |p| + |v dt| (1 + |omega dt|)) (the SE(3)
    exponential's terms are of the step's size), the quaternion to 4 eps, the joints to 4 eps
    |theta|. Pinocchio multiplies by exp(omega dt / 2) and keeps whatever sign results; uvms
    keeps the hemisphere of q (documented: the sign is kept), the same rotation.
    """
    out = np.empty(robot.nq)
    integrate_configuration(q, v, dt, out)
    want = pin.integrate(robot.model, q, v * dt)
    step = np.linalg.norm(v[:3]) * dt * (1.0 + np.linalg.norm(v[3:6]) * dt)
    np.testing.assert_allclose(out[:3], want[:3], rtol=0,
                               atol=8 * EPS * (1.0 + np.linalg.norm(q[:3]) + step))
    sign = 1.0 if out[3:7] @ want[3:7] >= 0.0 else -1.0
    np.testing.assert_allclose(out[3:7], sign * want[3:7], rtol=0, atol=4 * EPS)
    assert out[3:7] @ q[3:7] >= 0.0  # the hemisphere of q
    np.testing.assert_allclose(out[7:], want[7:], rtol=0, atol=4 * EPS * (1.0 + np.abs(want[7:]).max()))
    in_place = q.copy()  # ``out`` may be ``q``: the Euler step integrates in place
    integrate_configuration(in_place, v, dt, in_place)
    np.testing.assert_array_equal(in_place, out)


@pytest.mark.parametrize("dt", [1e-3, 2e-3, 0.05, 0.5, 3.0])
def test_integrate_configuration_is_pinocchios(robot, rng, dt):
    """The configuration step of the loop and of RK4's stages is Pinocchio's exponential map of
    the free-flyer + joints model, at random configurations and velocities (1 m/s, 1 rad/s, 1
    rad/s per axis): |omega dt| of 2e-3 (the series branch below 1e-2), 0.1, 1 and 5 rad
    (beyond pi, where the hemisphere is chosen)."""
    for _ in range(20):
        q = random_configuration(robot, rng)
        v = random_velocity(robot, rng, linear=1.0, angular=1.0, joints=1.0)
        assert_integrates_as_pinocchio(robot, q, v, dt)


def test_integrate_configuration_on_both_sides_of_its_series_branch(robot, rng):
    """|omega dt| just below and just above 1e-2 (series / closed form of V(omega)), a pure
    rotation, a pure translation (R v dt) and no motion at all: Pinocchio's step each time."""
    q = random_configuration(robot, rng)
    for _ in range(5):
        v = random_velocity(robot, rng, linear=1.0, angular=1.0, joints=1.0)
        w = np.linalg.norm(v[3:6])
        for angle in (1e-2 * (1 - 1e-9), 1e-2 * (1 + 1e-9), 1e-6, 0.0):
            assert_integrates_as_pinocchio(robot, q, v, angle / w if angle else 0.0)
        rot = v.copy()
        rot[:3] = 0.0
        assert_integrates_as_pinocchio(robot, q, rot, 0.3)
        lin = v.copy()
        lin[3:6] = 0.0
        assert_integrates_as_pinocchio(robot, q, lin, 0.3)
        out = np.empty(robot.nq)
        integrate_configuration(q, lin, 0.3, out)
        np.testing.assert_allclose(out[:3], q[:3] + robot.base_rotation(q) @ lin[:3] * 0.3, rtol=0,
                                   atol=1e-14)


# -- quaternion and Euler-angle conventions -----------------------------------------------------
def test_quaternion_order_round_trip(rng):
    for _ in range(10):
        q = random_unit_quaternion(rng)
        q_pin = quat_to_pin(q)
        np.testing.assert_array_equal(quat_from_pin(q_pin), q)
        np.testing.assert_array_equal(quat_to_pin(quat_from_pin(q_pin)), q_pin)
        # Pinocchio's constructor pin.Quaternion(w, x, y, z) stores the coefficients scalar last
        np.testing.assert_allclose(pin.Quaternion(*q).coeffs(), q_pin, atol=1e-15)
        np.testing.assert_allclose(pin.Quaternion(*q).toRotationMatrix(), quat_to_matrix(q), atol=1e-14)


def test_quat_to_matrix_is_the_axis_angle_rotation(rng):
    """q = [cos(a/2), sin(a/2) n] is the rotation by a about n: R = exp(a S(n))."""
    for _ in range(10):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        a = rng.uniform(-np.pi, np.pi)
        q = np.concatenate(([np.cos(a / 2)], np.sin(a / 2) * n))
        R = quat_to_matrix(q)
        np.testing.assert_allclose(R, pin.exp3(a * n), atol=1e-14)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        q_back = matrix_to_quat(R)
        assert q_back[0] >= 0
        np.testing.assert_allclose(q_back, q if q[0] >= 0 else -q, atol=1e-12)


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, -2.0, 0.5)])
@pytest.mark.parametrize("angle", [np.pi, np.pi - 1e-3, -(np.pi - 0.3), 2.2])
def test_matrix_to_quat_of_large_rotations(axis, angle):
    """Rotations with trace <= 0 (angle >= 120 deg), where the quaternion must be read from the
    largest diagonal entry of R (about each axis in turn): the rotation by ``angle`` about n is
    [cos(angle/2), sin(angle/2) n], eta >= 0; at exactly pi, eta = 0 and q, -q are both right."""
    n = np.asarray(axis) / np.linalg.norm(axis)
    R = pin.exp3(angle * n)
    assert np.trace(R) <= 0.0
    q = matrix_to_quat(R)
    expected = np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * n))
    expected = expected if expected[0] >= 0 else -expected
    if abs(expected[0]) < 1e-12:  # the half turn: either sign
        expected *= np.sign(expected[1:] @ q[1:])
    np.testing.assert_allclose(q, expected, rtol=0, atol=1e-14)
    assert q[0] >= 0
    np.testing.assert_allclose(quat_to_matrix(q), R, rtol=0, atol=1e-14)


def test_compiled_conventions_are_the_oracles(rng):
    """The compiled conversions (through their public wrappers) against the oracles' forms by
    Pinocchio, on random rotations: quat_rotation (``oracles.quat_to_R``), rotation_to_quat
    (``oracles.R_to_quat``, eta >= 0), qmul (``oracles.qmul``), rotation_to_rpy
    (``oracles.R_to_rpy``)."""
    for _ in range(50):
        a, b = random_unit_quaternion(rng), random_unit_quaternion(rng)
        R = quat_to_matrix(a)
        np.testing.assert_allclose(R, oracles.quat_to_R(a), rtol=0, atol=1e-14)
        np.testing.assert_allclose(matrix_to_quat(R), oracles.R_to_quat(R), rtol=0, atol=1e-14)
        np.testing.assert_allclose(quat_multiply(a, b), oracles.qmul(a, b), rtol=0, atol=1e-15)
        np.testing.assert_allclose(matrix_to_rpy(R), oracles.R_to_rpy(R), rtol=0, atol=1e-12)


def test_quaternion_product_composes_rotations(rng):
    for _ in range(10):
        a, b = random_unit_quaternion(rng), random_unit_quaternion(rng)
        np.testing.assert_allclose(quat_to_matrix(quat_multiply(a, b)),
                                   quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-14)
        np.testing.assert_allclose(quat_multiply(a, quat_conjugate(a)), [1.0, 0, 0, 0], atol=1e-15)


def test_quat_error_world_is_the_rotation_to_go(rng):
    """The oracle's eq. (14): q_d = q_e (x) q with q_e the rotation by e (world axes)  =>  the error
    is sin(|e|/2) e/|e|."""
    for _ in range(10):
        q = random_unit_quaternion(rng)
        e = rng.normal(size=3)
        e *= rng.uniform(0.1, 2.5) / np.linalg.norm(e)
        n = e / np.linalg.norm(e)
        q_e = np.concatenate(([np.cos(np.linalg.norm(e) / 2)], np.sin(np.linalg.norm(e) / 2) * n))
        q_d = quat_multiply(q_e, q)
        np.testing.assert_allclose(quat_to_matrix(q_d), pin.exp3(e) @ quat_to_matrix(q), atol=1e-14)
        np.testing.assert_allclose(quat_error_world(q_d, q), q_e[1:], atol=1e-14)
        np.testing.assert_allclose(quat_error_world(q, q), 0.0, atol=1e-15)


def test_rpy_is_zyx_fixed_frame(rng):
    """R_nb = Rz(psi) Ry(theta) Rx(phi), built here from elementary rotations."""
    for _ in range(10):
        rpy = rng.uniform([-np.pi, -1.4, -np.pi], [np.pi, 1.4, np.pi])
        R_hand = rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])
        np.testing.assert_allclose(rpy_to_matrix(rpy), R_hand, atol=1e-14)
        np.testing.assert_allclose(quat_to_matrix(rpy_to_quat(rpy)), R_hand, atol=1e-14)
        np.testing.assert_allclose(matrix_to_rpy(R_hand), rpy, atol=1e-12)
    # NED: a positive yaw turns the nose (x, north) towards y (east); a positive pitch raises it
    # (the nose's z, down, becomes negative); a positive roll dips the starboard side (y) down
    np.testing.assert_allclose(rpy_to_matrix([0, 0, 0.1])[:, 0], [np.cos(0.1), np.sin(0.1), 0.0])
    assert rpy_to_matrix([0, 0.1, 0])[2, 0] < 0
    assert rpy_to_matrix([0.1, 0, 0])[2, 1] > 0


def test_base_rpy_and_configuration(eelume, rng):
    for _ in range(10):
        rpy = rng.uniform([-np.pi, -1.4, -np.pi], [np.pi, 1.4, np.pi])
        q = eelume.configuration(position=[1.0, 2.0, 3.0], quaternion=rpy_to_quat(rpy))
        np.testing.assert_allclose(q[:3], [1.0, 2.0, 3.0])
        np.testing.assert_allclose(eelume.base_rpy(q), rpy, atol=1e-12)
        np.testing.assert_allclose(eelume.base_rotation(q), rpy_to_matrix(rpy), atol=1e-14)
        # the configuration stores the quaternion scalar last
        np.testing.assert_allclose(quat_from_pin(q[3:7]) * np.sign(quat_from_pin(q[3:7])[0]),
                                   rpy_to_quat(rpy), atol=1e-14)


def test_T_eps_is_the_quaternion_rate_for_body_rates(rng):
    """The oracle's eq. (18): eps_dot = T_eps(q) omega for R_dot = R S(omega): central differences
    on exp(S(omega) h)."""
    h = 1e-6
    for _ in range(10):
        q = random_unit_quaternion(rng)
        w = rng.normal(size=3)
        R = quat_to_matrix(q)
        q_plus, q_minus = matrix_to_quat(R @ pin.exp3(w * h)), matrix_to_quat(R @ pin.exp3(-w * h))
        q_plus *= np.sign(q_plus @ q)
        q_minus *= np.sign(q_minus @ q)
        q_dot = (q_plus - q_minus) / (2 * h)
        np.testing.assert_allclose(q_dot[1:], T_eps(q) @ w, atol=1e-8)
        np.testing.assert_allclose(q_dot[0], -0.5 * q[1:] @ w, atol=1e-8)
        # equivalently q_dot = 1/2 q (x) [0, omega]
        np.testing.assert_allclose(q_dot, 0.5 * quat_multiply(q, np.concatenate(([0.0], w))), atol=1e-8)


def test_T_nb_is_the_euler_rate_for_body_rates(rng):
    """The oracle's Fossen eq. 2.29: Theta_dot = T_nb(Theta) omega (omega in body axes), by central
    differences."""
    h = 1e-6
    for _ in range(10):
        rpy = rng.uniform([-2.5, -1.2, -2.5], [2.5, 1.2, 2.5])
        w = rng.normal(size=3)
        R = rpy_to_matrix(rpy)
        d = (matrix_to_rpy(R @ pin.exp3(w * h)) - matrix_to_rpy(R @ pin.exp3(-w * h))) / (2 * h)
        np.testing.assert_allclose(d, T_nb(rpy) @ w, atol=1e-7)
    # at zero attitude the body rates are the Euler rates
    np.testing.assert_allclose(T_nb(np.zeros(3)), np.eye(3))
