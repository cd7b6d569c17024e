"""The tasks of the kinematic layer (eq. 14-24, and the base position task) and their references
as read from YAML.

Every task's compiled Jacobian is checked as the rate of its task value along
``pin.integrate`` (central differences, as pink checks its tasks), and its J, error and command
against the numpy/Pinocchio oracles of ``tests/oracles.py``. Schedulable references are followed
through the third-order model (the oracle's ``VectorModel``) step by step, in the loop's order:
set-points at t, the control reads the reference, then the model steps.
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest
import yaml
from conftest import ROOT, random_configuration

from uvms.app.mission import load_mission
from uvms.config import Section
from uvms.control.priority import TaskStack
from uvms.control.references import QuaternionReference, VectorReference
from uvms.control.tasks import TASK_TYPES, build_task
from uvms.control.tasks.base_attitude import BaseAttitude
from uvms.control.tasks.base_position import BasePosition
from uvms.control.tasks.end_effector import EndEffectorConfiguration
from uvms.control.tasks.joint_posture import JointPosture
from uvms.control.weights import JointLimitWeight
from uvms.exceptions import MissionError

PAPER = ROOT / "config" / "missions" / "paper.yaml"
H = 1e-6  # central-difference step along pin.integrate


@pytest.fixture(scope="module")
def mission():
    return load_mission(PAPER)


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis / np.linalg.norm(axis)))


def quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle [rad] between two attitudes (double cover handled)."""
    return 2.0 * np.arccos(min(1.0, abs(float(a @ b))))


def central_difference(rb, q, zeta, value) -> np.ndarray:
    """d/dt value(q (+) zeta t) at t = 0."""
    ahead, behind = pin.integrate(rb.model, q, zeta * H), pin.integrate(rb.model, q, -zeta * H)
    return (value(ahead) - value(behind)) / (2 * H)


def constant_attitude(q: np.ndarray) -> QuaternionReference:
    return QuaternionReference.build([0.0], [np.asarray(q, dtype=float)], None)


def entry_task(entry: dict, robot, kin, key: str = "robots.r.tasks[1][0]"):
    """A task from a YAML entry, as the mission reader builds it."""
    return build_task(Section(entry, "mission.yaml", key, MissionError), robot, kin)


# == Jacobians and commands ========================================================================
@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_end_effector_jacobian_is_the_task_rate(mission, name, rng):
    """x_a = [p_e; eps_e] (eq. 15) with q_e in the hemisphere of q_d: J_a zeta is its rate along
    pin.integrate; J, the error and c equal the oracle (eq. 14-18)."""
    rb = mission.robots[name].robot
    gain = mission.robots[name].levels[0][0].gain
    for _ in range(6):
        q = random_configuration(rb, rng)
        zeta = rng.normal(size=rb.nv)
        p, R, J_world = oracles.ee_kinematics(rb, q)
        q_d = oracles.qmul(axis_angle_quat(rng.normal(size=3), rng.uniform(0.2, 3.0)), oracles.R_to_quat(R))
        p_d, v_d, w_d = p + rng.normal(scale=0.3, size=3), rng.normal(size=3), rng.normal(size=3)
        pos = VectorReference.constant(p_d)
        pos.xd[:] = v_d
        att = constant_attitude(q_d)
        att.omega[:] = w_d
        task = EndEffectorConfiguration("ee", gain, pos, att)
        kin = rb.kinematics(q, zeta)
        J = task.jacobian(kin)
        q_e = task.state.q_e.copy()
        # the task takes q_d with eta_d >= 0 (eq. 14) and the end-effector attitude in its hemisphere
        q_d = q_d if q_d[0] >= 0 else -q_d
        np.testing.assert_allclose(task.state.q_d, q_d, rtol=0, atol=1e-15)  # (normalised once more)
        assert q_e @ q_d >= 0 and abs(abs(q_e @ oracles.R_to_quat(R)) - 1.0) < 1e-12

        def value(qq, sign_like=q_e):
            pp, RR, _ = oracles.ee_kinematics(rb, qq)
            quat = oracles.R_to_quat(RR)
            return np.concatenate((pp, np.sign(quat @ sign_like) * quat[1:]))

        np.testing.assert_allclose(J @ zeta, central_difference(rb, q, zeta, value), rtol=1e-6, atol=1e-7)
        J_o, c_o = oracles.ee_task(p, q_e, J_world, R, p_d, v_d, False, q_d, w_d, gain)
        np.testing.assert_allclose(J, J_o, rtol=0, atol=1e-12)
        np.testing.assert_allclose(task.command(kin), c_o, rtol=0, atol=1e-12)
        e_o = np.concatenate((p_d - p, oracles.quat_error_world(q_d, q_e)))
        np.testing.assert_allclose(task.error(kin), e_o, rtol=0, atol=1e-12)
        # with the cooperation scheme's references the position command is v_d alone (eq. 9)
        coop_pd, coop_vd = task.attach_cooperation()
        coop_pd[:], coop_vd[:] = p_d, v_d
        np.testing.assert_allclose(task.command(kin)[:3], v_d, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_base_attitude_jacobian_is_the_euler_rate(mission, name, rng):
    rb = mission.robots[name].robot
    full = BaseAttitude("rpy", np.ones(3), ["roll", "pitch", "yaw"], VectorReference.constant(np.zeros(3)))
    paper = mission.robots[name].levels[1][0]
    assert isinstance(paper, BaseAttitude) and paper.axes == ([0, 1] if name == "phoenix" else [1])
    checked = 0
    for _ in range(8):
        q = random_configuration(rb, rng, rotation_scale=1.2)
        if abs(oracles.base_rpy(q)[1]) > 1.2:
            continue
        zeta = rng.normal(size=rb.nv)
        kin = rb.kinematics(q, zeta)

        d = oracles.base_rpy(pin.integrate(rb.model, q, zeta * H)) - oracles.base_rpy(
            pin.integrate(rb.model, q, -zeta * H))
        fd = ((d + np.pi) % (2 * np.pi) - np.pi) / (2 * H)  # yaw may cross +-pi
        np.testing.assert_allclose(full.jacobian(kin) @ zeta, fd, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(paper.jacobian(kin) @ zeta, fd[paper.axes], rtol=1e-6, atol=1e-7)
        others = [0, 1, 2] + list(range(6, rb.nv))
        assert np.array_equal(paper.jacobian(kin)[:, others], np.zeros((paper.dim, rb.nv - 3)))
        checked += 1
    assert checked >= 4


def test_base_attitude_error_is_wrapped(phoenix, rng):
    """x_tilde = Theta_d - Theta wrapped to [-pi, pi): a yaw target 350 deg away is 10 deg the other way."""
    rpy0 = np.radians([10.0, -20.0, 170.0])
    q = phoenix.neutral()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(rpy0)).coeffs()
    kin = phoenix.kinematics(q)
    for targets in (np.radians([15.0, -25.0, -170.0]), rng.uniform(-np.pi, np.pi, 3)):
        ref = VectorReference.constant(targets)
        ref.xd[:] = rng.normal(size=3)
        gain = np.array([3.0, 0.3, 1.0])
        task = BaseAttitude("rpy", gain, ["roll", "pitch", "yaw"], ref)
        J_o, c_o = oracles.base_attitude_task(rpy0, phoenix.nv, [0, 1, 2], targets, ref.xd, gain)
        np.testing.assert_allclose(task.jacobian(kin), J_o, rtol=0, atol=1e-14)
        np.testing.assert_allclose(task.command(kin), c_o, rtol=0, atol=1e-12)
        assert np.all(np.abs(task.error(kin)) <= np.pi)
    yaw = BaseAttitude("yaw", np.ones(1), ["yaw"], VectorReference.constant(np.radians([-170.0])))
    np.testing.assert_allclose(np.degrees(yaw.error(kin)), [20.0], rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
@pytest.mark.parametrize("axes", [["north", "east", "down"], ["down"], ["east", "north"]])
def test_base_position_jacobian_is_the_position_rate(mission, name, axes, rng):
    """x = S p_nb^n: J zeta is the rate of the base position along pin.integrate (p_dot = R_nb v,
    eq. 1); J, error and c = p_d_dot + K (p_d - p) equal the oracle; only linear-velocity columns."""
    rb = mission.robots[name].robot
    idx = [("north", "east", "down").index(a) for a in axes]
    gain = rng.uniform(0.1, 2.0, len(axes))
    for _ in range(6):
        q = random_configuration(rb, rng)
        zeta = rng.normal(size=rb.nv)
        target = q[idx] + rng.normal(size=len(idx))
        ref = VectorReference.constant(target)
        ref.xd[:] = rng.normal(size=len(idx))
        task = BasePosition("p", gain, axes, ref)
        kin = rb.kinematics(q, zeta)
        J = task.jacobian(kin)
        np.testing.assert_allclose(J @ zeta, central_difference(rb, q, zeta, lambda qq: qq[idx]),
                                   rtol=1e-6, atol=1e-8)
        assert np.array_equal(J[:, 3:], np.zeros((len(idx), rb.nv - 3)))
        J_o, c_o = oracles.base_position_task(q, rb.nv, idx, target, ref.xd, gain)
        np.testing.assert_allclose(J, J_o, rtol=0, atol=1e-14)
        np.testing.assert_allclose(task.command(kin), c_o, rtol=0, atol=1e-12)
        np.testing.assert_allclose(task.error(kin), target - q[idx], rtol=0, atol=1e-14)


def test_base_position_task_holds_a_station(phoenix, rng):
    """Closing the kinematic loop on the base position alone: zeta_d = J^+ K (p_d - p) moves the
    base straight to p_d, whatever the base attitude (the task is in NED, the velocity in body axes)."""
    q = random_configuration(phoenix, rng)
    target = q[:3] + np.array([1.0, -0.5, 0.3])
    task = BasePosition("p", np.full(3, 0.5), ["north", "east", "down"], VectorReference.constant(target))
    stack = TaskStack.build([[task]], phoenix.nv, JointLimitWeight.none(phoenix))
    start = q[:3].copy()
    dist0 = np.linalg.norm(target - start)
    for _ in range(40):
        kin = phoenix.kinematics(q)
        stack.fill(kin)
        zeta = stack.solve(q)
        q = pin.integrate(phoenix.model, q, zeta * 0.2)
        off_line = np.cross(q[:3] - start, target - start) / np.linalg.norm(target - start)
        assert np.linalg.norm(off_line) < 1e-9
    # J J^T = I: zeta_d = R^T K (p_d - p), so each step of 0.2 s leaves (1 - 0.5 * 0.2) of the distance
    assert np.linalg.norm(q[:3] - target) == pytest.approx(0.9**40 * dist0, rel=1e-9)


def test_joint_posture_task(mission, rng):
    rb = mission.robots["eelume"].robot
    joints = [3, 1]
    gain = np.array([0.5, 2.0])
    for _ in range(4):
        q = random_configuration(rb, rng)
        zeta = rng.normal(size=rb.nv)
        target = rng.uniform(-0.5, 0.5, 2)
        ref = VectorReference.constant(target)
        ref.xd[:] = rng.normal(size=2)
        task = JointPosture("jp", gain, joints, ref)
        kin = rb.kinematics(q, zeta)
        J = task.jacobian(kin)
        np.testing.assert_allclose(J @ zeta, central_difference(rb, q, zeta, lambda qq: qq[7:][joints]),
                                   rtol=1e-8, atol=1e-9)
        J_o, c_o = oracles.joint_posture_task(q, rb.nv, joints, target, ref.xd, gain)
        assert np.array_equal(J, J_o)
        np.testing.assert_allclose(task.command(kin), c_o, rtol=0, atol=1e-14)


def test_end_effector_attitude_error(mission, rng):
    """Eq. (14): zero for q_d = q_e (either sign); for q_d = exp(a delta/2) (x) q_e (a rotation by
    delta about the world axis a) it is sin(delta/2) a; and its feedback drives q_e to q_d."""
    for name in ("phoenix", "eelume"):
        setup = mission.robots[name]
        rb = setup.robot
        q = setup.q0.copy()
        kin = rb.kinematics(q)
        # eta >= 0 (the workspace's ee_quat keeps the sign of its previous calls)
        quat0 = oracles.R_to_quat(kin.ee_R)
        att = constant_attitude(quat0)
        task = EndEffectorConfiguration("ee", setup.levels[0][0].gain,
                                        VectorReference.constant(kin.ee_pos.copy()), att)
        for sign in (1.0, -1.0):
            att.out[:] = sign * quat0
            assert np.allclose(task.error(kin), 0.0, atol=1e-14)
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        att.out[:] = oracles.qmul(axis_angle_quat(a, 0.1), quat0)
        assert np.allclose(task.error(kin)[3:], np.sin(0.05) * a, atol=1e-12)

        # closing the loop on the kinematics: zeta = J_a^+ (K e) with the position held
        att.out[:] = oracles.qmul(axis_angle_quat(a, np.radians(60.0)), quat0)
        stack = TaskStack.build([[task]], rb.nv, JointLimitWeight.none(rb))
        angles = []
        for _ in range(60):
            kin = rb.kinematics(q)
            angles.append(quat_angle(kin.ee_quat, att.out))
            stack.fill(kin)
            q = pin.integrate(rb.model, q, stack.solve(q) * 0.5)
        angles = np.array(angles)
        assert np.all(np.diff(angles) < 0), name
        assert angles[-1] < 0.05 * angles[0]
        assert np.linalg.norm(kin.ee_pos - task.state.position.out) < 1e-3


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_an_attitude_set_point_of_either_sign_is_reached(mission, name):
    """q and -q are one attitude: an ``orientation: {quaternion: ..}`` given with eta < 0 is reached
    as well as the same attitude with eta > 0 (eq. 14 with the rows T_eps(q_e) J_ang is a descent
    direction only for eta_d, eta_e > 0: the task must pick that sign itself)."""
    setup = mission.robots[name]
    rb = setup.robot
    kin = rb.kinematics(setup.q0)
    q_set = oracles.qmul(axis_angle_quat([0.2, -0.3, 1.0], np.radians(40.0)), oracles.R_to_quat(kin.ee_R))
    for sign in (1.0, -1.0):
        entry = {"type": "end_effector_configuration", "gain": [0.5, 0.5, 0.5, 0.2, 0.2, 0.2],
                 "orientation": {"quaternion": (sign * q_set).tolist()}}
        task = entry_task(entry, rb, rb.kinematics(setup.q0), "robots.r.tasks[0][0]")
        stack = TaskStack.build([[task]], rb.nv, JointLimitWeight.none(rb))
        q = setup.q0.copy()
        for _ in range(80):
            k = rb.kinematics(q)
            stack.fill(k)
            q = pin.integrate(rb.model, q, stack.solve(q) * 0.5)
        assert quat_angle(rb.kinematics(q).ee_quat, q_set) < np.radians(1.0), sign


# == schedulable references ========================================================================
def _triple_pole_step(T: np.ndarray) -> np.ndarray:
    """Unit step response of omega^3 / (s + omega)^3 at T = omega t."""
    return 1.0 - np.exp(-T) * (1.0 + T + T**2 / 2)


W_REF, T_STEP, DT = 0.5, 2.0, 0.01

SCHEDULED = {
    "base_attitude": ({"axes": ["roll", "pitch"], "gain": 3.0}, {"target_deg": [5.0, -10.0]},
                      lambda kin: kin.rpy[[0, 1]], np.radians([5.0, -10.0])),
    "joint_posture": ({"joints": ["joint2", "joint3"], "gain": 0.5}, {"target": [0.4, -0.3]},
                      lambda kin: kin.q[[8, 9]], np.array([0.4, -0.3])),
    "base_position": ({"axes": ["north", "down"], "gain": 0.4}, {"target": [1.5, -2.0]},
                      lambda kin: kin.q[[0, 2]], np.array([1.5, -2.0])),
}


@pytest.mark.parametrize("kind", sorted(SCHEDULED))
def test_a_scheduled_set_point_step_is_followed_smoothly(mission, kind, rng):
    """A set-point step at t = 2 s through ``reference_model``: the task's x_d and x_d_dot follow
    the oracle's third-order model (to 1e-12), start at rest at the initial value (``initial:
    true``), are continuous (velocity and acceleration change by O(dt) per step: the jerk alone
    jumps), never overshoot, and are within 1e-3 of the step after omega (t - 2) = 12 (the closed
    form e^-12 (1 + 12 + 72) = 5.2e-4); the command is x_d_dot + K (x_d - x) throughout."""
    setup = mission.robots["eelume"]
    rb = setup.robot
    assert "joint2" in rb.joint_names and rb.joint_names.index("joint2") == 1
    q = random_configuration(rb, rng, rotation_scale=0.5)
    kin = rb.kinematics(q)
    base, final, current, target = SCHEDULED[kind]
    start = current(kin).copy()
    entry = dict(type=kind, **base, reference_model={"natural_frequency": W_REF, "damping": 1.0},
                 schedule=[{"t": 0.0, "initial": True}, {"t": T_STEP, **final}])
    task = entry_task(entry, rb, kin)
    assert isinstance(task, TASK_TYPES[kind])
    ref = task.state.reference
    model = oracles.VectorModel(start, W_REF, 1.0)
    step = target - start
    n = int(round((T_STEP + 12.0 / W_REF) / DT))
    xs, xds, xdds = [], [], []
    for k in range(n + 1):
        t = k * DT
        for s in task.schedules():
            s.update(t)
        model.r = start if t < T_STEP - 1e-12 else target
        c = task.command(kin)
        np.testing.assert_allclose(ref.out, model.out, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ref.xd, model.xd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c, model.xd + task.gain * (model.out - current(kin)), rtol=0, atol=1e-12)
        xs.append(ref.out.copy())
        xds.append(ref.xd.copy())
        xdds.append(ref.xdd.copy())
        task.step(DT)
        model.step(DT)
    xs, xds, xdds = np.array(xs), np.array(xds), np.array(xdds)
    t = np.arange(n + 1) * DT
    before = t <= T_STEP + 1e-9  # the model reacts one step after the set-point changes
    assert np.array_equal(xs[before], np.broadcast_to(start, xs[before].shape))
    assert np.array_equal(xds[before], np.zeros_like(xds[before]))
    assert np.abs(np.diff(xds, axis=0)).max() <= DT * W_REF**2 * np.abs(step).max()
    assert np.abs(np.diff(xdds, axis=0)).max() <= DT * W_REF**3 * np.abs(step).max() * (1 + 1e-9)
    prog = (xs - start) / step
    assert np.all(np.diff(prog, axis=0) >= -1e-15) and np.all(prog <= 1.0 + 1e-12)
    assert np.abs(xs[-1] - target).max() <= 1e-3 * np.abs(step).max()
    # and the explicit-Euler response is the closed form within O(dt)
    exact = start + np.outer(_triple_pole_step(W_REF * np.maximum(t - T_STEP, 0.0)), step)
    assert np.abs(xs - exact).max() < 5 * W_REF * DT * np.abs(step).max()


@pytest.mark.parametrize("kind", sorted(SCHEDULED))
def test_without_reference_model_a_schedule_is_a_step(mission, kind, rng):
    """No ``reference_model``: x_d is the set-point itself from its time on, and x_d_dot = 0."""
    rb = mission.robots["eelume"].robot
    kin = rb.kinematics(random_configuration(rb, rng, rotation_scale=0.5))
    base, final, current, target = SCHEDULED[kind]
    start = current(kin).copy()
    task = entry_task(dict(type=kind, **base, schedule=[{"t": 0.0, "initial": True}, {"t": T_STEP, **final}]),
                      rb, kin)
    ref = task.state.reference
    for t in (0.0, 1.0, T_STEP - 1e-3, T_STEP, 5.0):
        for s in task.schedules():
            s.update(t)
        np.testing.assert_array_equal(ref.out, start if t < T_STEP else target)
        c = task.command(kin)
        np.testing.assert_allclose(c, task.gain * (ref.out - current(kin)), rtol=0, atol=1e-12)
        task.step(DT)
        assert np.array_equal(ref.xd, np.zeros(2))


# == YAML readers of the references ================================================================
def _paper_with(tmp_path, edit) -> object:
    data = yaml.safe_load(PAPER.read_text())
    for r in data["robots"].values():
        r["path"] = str((PAPER.parent / r["path"]).resolve())
    edit(data)
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize("where, key", [
    ("constant", "robots.phoenix.tasks[2][0].target_deg"),
    ("schedule", "robots.phoenix.tasks[2][0].schedule[1].target_deg"),
])
def test_target_deg_on_a_position_is_refused_naming_the_key(tmp_path, where, key):
    """A position is not an angle: ``target_deg`` is refused (not read as metres or radians), in one
    line naming the file and the key."""
    def edit(d):
        task = {"type": "base_position", "axes": ["down"], "gain": 0.1}
        if where == "constant":
            task["target_deg"] = [1.0]
        else:
            task.update(reference_model={"natural_frequency": 0.2},
                        schedule=[{"t": 0.0, "initial": True}, {"t": 5.0, "target_deg": [1.0]}])
        d["robots"]["phoenix"]["tasks"].append([task])

    path = _paper_with(tmp_path, edit)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {key}: ")
    assert "not an angle" in msg and "'target'" in msg


def test_target_deg_on_an_end_effector_position_is_refused(phoenix):
    kin = phoenix.kinematics(phoenix.neutral())
    entry = {"type": "end_effector_configuration", "gain": 0.5, "position": {"target_deg": [1.0, 2.0, 3.0]}}
    key = r"robots\.r\.tasks\[0\]\[0\]\.position\.target_deg"
    with pytest.raises(MissionError, match=rf"^mission\.yaml: {key}: an end-effector position is not"):
        entry_task(entry, phoenix, kin, "robots.r.tasks[0][0]")


def test_angle_targets_are_read_in_degrees_or_radians(eelume):
    kin = eelume.kinematics(eelume.neutral())
    a = entry_task({"type": "base_attitude", "axes": ["pitch", "yaw"], "gain": 1.0,
                    "target_deg": [10.0, -90.0]}, eelume, kin)
    np.testing.assert_allclose(a.state.reference.out, np.radians([10.0, -90.0]), rtol=1e-15)
    j = entry_task({"type": "joint_posture", "gain": 1.0, "target_deg": [10.0, 20.0, -30.0, 0.0]},
                   eelume, kin)
    np.testing.assert_allclose(j.state.reference.out, np.radians([10.0, 20.0, -30.0, 0.0]), rtol=1e-15)
    j = entry_task({"type": "joint_posture", "gain": 1.0, "joints": ["joint4"], "target": [0.25]},
                   eelume, kin)
    assert j.joints == [3] and np.array_equal(j.state.reference.out, [0.25])
    p = entry_task({"type": "base_position", "gain": 1.0, "target": [1.0, 2.0, 3.0]}, eelume, kin)
    assert p.axes == [0, 1, 2] and np.array_equal(p.state.reference.out, [1.0, 2.0, 3.0])


def test_references_default_to_what_the_task_is_for(eelume, rng):
    """No target: the base is levelled (attitude 0), the joints go to zero, the base position and
    the end-effector pose are held where they start (station keeping)."""
    q = random_configuration(eelume, rng, rotation_scale=0.5)
    kin = eelume.kinematics(q)
    quat = kin.ee_quat.copy()
    p_e = kin.ee_pos.copy()
    assert np.array_equal(entry_task({"type": "base_attitude", "axes": ["roll"], "gain": 1.0}, eelume, kin)
                          .state.reference.out, [0.0])
    assert np.array_equal(entry_task({"type": "joint_posture", "gain": 1.0}, eelume, kin).state.reference.out,
                          np.zeros(4))
    assert np.array_equal(entry_task({"type": "base_position", "gain": 1.0}, eelume, kin).state.reference.out,
                          q[:3])
    ee = entry_task({"type": "end_effector_configuration", "gain": 1.0}, eelume, kin)
    assert np.array_equal(ee.state.position.out, p_e)
    np.testing.assert_allclose(ee.state.attitude.out, quat, rtol=0, atol=1e-15)  # normalised
    held = entry_task({"type": "base_attitude", "axes": ["yaw"], "gain": 1.0,
                       "schedule": [{"t": 0.0, "initial": True}]}, eelume, kin)
    np.testing.assert_allclose(held.state.reference.out, oracles.base_rpy(q)[[2]], rtol=0, atol=1e-12)


def test_initial_true_holds_every_reference_at_its_start(eelume, rng):
    """`initial: true` at the task level (docs/missions.md) holds the value at t = 0 for each
    reference kind: the base attitude (whose default would be level), the joint posture (default
    zero), the base position and the end-effector position."""
    q = random_configuration(eelume, rng, rotation_scale=0.5)
    kin = eelume.kinematics(q)
    att = entry_task({"type": "base_attitude", "axes": ["roll", "yaw"], "gain": 1.0, "initial": True},
                     eelume, kin)
    np.testing.assert_allclose(att.state.reference.out, oracles.base_rpy(q)[[0, 2]], rtol=0, atol=1e-12)
    joints = entry_task({"type": "joint_posture", "joints": ["joint2"], "gain": 1.0, "initial": True},
                        eelume, kin)
    assert np.array_equal(joints.state.reference.out, q[7 + 1:7 + 2])
    base = entry_task({"type": "base_position", "axes": ["down"], "gain": 1.0, "initial": True}, eelume, kin)
    assert np.array_equal(base.state.reference.out, q[2:3])
    ee = entry_task({"type": "end_effector_configuration", "gain": 1.0, "position": {"initial": True}},
                    eelume, kin)
    assert np.array_equal(ee.state.position.out, kin.ee_pos)


@pytest.mark.parametrize("entry, key, fragment", [
    ({"target": [1.0], "schedule": [{"t": 0.0, "target": [1.0]}]}, "target", "not both"),
    ({"initial": True, "target": [1.0]}, "target", "not both 'target' and 'initial'"),
    ({"initial": True, "schedule": [{"t": 0.0, "target": [1.0]}]}, "initial", "not both"),
    ({"initial": False}, "initial", "only 'initial: true'"),
    ({"target": [1.0], "reference_model": {"natural_frequency": 0.2}}, "reference_model", "none given"),
    ({"schedule": [{"t": 1.0, "target": [1.0]}]}, "schedule[0].t", "t = 0"),
    ({"schedule": [{"t": 0.0, "target": [1.0]}, {"t": 0.0, "target": [2.0]}]}, "schedule[1].t", "increasing"),
    ({"schedule": []}, "schedule", "at least one"),
    ({"schedule": [{"t": 0.0, "initial": False}]}, "schedule[0].initial", "initial: true"),
    ({"schedule": [{"t": 0.0, "target": [1.0], "targte": [2.0]}]}, "schedule[0].targte", "unknown key"),
    ({"schedule": [{"t": 0.0, "target": [1.0, 2.0]}]}, "schedule[0].target", "expected 1 numbers"),
    ({"reference_model": {"natural_frequency": 0.0}, "schedule": [{"t": 0.0, "initial": True}]},
     "reference_model.natural_frequency", "> 0"),
    ({"reference_model": {"natural_frequency": 0.2, "dampnig": 1.0},
      "schedule": [{"t": 0.0, "initial": True}]}, "reference_model.dampnig", "did you mean 'damping'"),
])
def test_bad_vector_references_are_one_line_errors(eelume, entry, key, fragment):
    kin = eelume.kinematics(eelume.neutral())
    full = {"type": "base_attitude", "axes": ["pitch"], "gain": 1.0, **entry}
    with pytest.raises(MissionError) as info:
        entry_task(full, eelume, kin)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"mission.yaml: robots.r.tasks[1][0].{key}: "), msg
    assert fragment in msg, msg


@pytest.mark.parametrize("orientation, key, fragment", [
    ({"rpy_deg": [0.0, 0.0, 10.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "orientation", "exactly one"),
    ({"schedule": [{"t": 0.0, "quaternion": [0.0, 0.0, 0.0, 0.0]}]}, "orientation.schedule[0].quaternion",
     "zero quaternion"),
    ({"rpy": [0.0, 0.0, 1.0], "reference_model": {"natural_frequency": 0.2}}, "orientation.reference_model",
     "none given"),
    ({"rpy": [0.0, 0.0, 1.0], "schedule": [{"t": 0.0, "initial": True}]}, "orientation.rpy",
     "constant attitude ('rpy') or 'schedule', not both"),
])
def test_bad_attitude_references_are_one_line_errors(phoenix, orientation, key, fragment):
    kin = phoenix.kinematics(phoenix.neutral())
    entry = {"type": "end_effector_configuration", "gain": 0.5, "orientation": orientation}
    with pytest.raises(MissionError) as info:
        entry_task(entry, phoenix, kin, "robots.r.tasks[0][0]")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"mission.yaml: robots.r.tasks[0][0].{key}: "), msg
    assert fragment in msg, msg


def test_paper_end_effector_attitude_schedules(mission):
    """The ``orientation`` sections of config/missions/paper.yaml: Phoenix's rpy_deg set-points,
    Eelume's ``initial: true`` (its end effector's attitude at q0), both through omega = 0.2."""
    to_quat = lambda deg: oracles.R_to_quat(pin.rpy.rpyToMatrix(np.radians(deg)))  # noqa: E731
    ph = mission.robots["phoenix"].cooperative_task.state.attitude
    assert ph.filtered and ph.w == 0.2 and ph.zeta == 1.0
    assert ph.schedule.times == [0.0, 60.0] and ph.schedule.events == [60.0]
    for v, deg in zip(ph.schedule.values, ([0.0, 0.0, 90.0], [5.0, -20.0, 100.0]), strict=True):
        np.testing.assert_allclose(v * np.sign(v @ to_quat(deg)), to_quat(deg), atol=1e-12)
    ee = mission.robots["eelume"]
    att = ee.cooperative_task.state.attitude
    assert att.schedule.times == [0.0, 60.0, 120.0]
    q_e0 = oracles.R_to_quat(oracles.ee_kinematics(ee.robot, ee.q0)[1])
    v0 = att.schedule.values[0]
    np.testing.assert_allclose(v0 * np.sign(v0 @ q_e0), q_e0, atol=1e-12)
    np.testing.assert_allclose(abs(att.out @ q_e0), 1.0, atol=1e-12)  # the model starts there, at rest
    assert np.array_equal(att.omega, np.zeros(3))
