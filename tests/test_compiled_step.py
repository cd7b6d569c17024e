"""The compiled closed-loop step (uvms.step) against the per-stage reference loop and Pinocchio.

The compiled path does the reference loop's algebra in another order (Cholesky solves where the
reference uses SVDs, its own free-flyer exponential instead of pin.integrate), so the two agree to
round-off amplified by the closed loop. Measured on the 2-s paper mission: Eelume 3e-14 m,
Phoenix 1.5e-8 m (its base loop gain k1 beta = 4e4 N s/m amplifies round-off; the same figure was
measured between the numpy and the first compiled kernels, see tests/test_regression.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configuration, random_velocity

from uvms import kernels
from uvms.conventions import matrix_to_quat, matrix_to_rpy
from uvms.mission import load_mission
from uvms.simulation import CompiledRobot, ReferenceRobot, Simulation
from uvms.solver import DampingRule, task_priority_reference
from uvms.tasks import register_task
from uvms.tasks.base import TASK_TYPES
from uvms.tasks.joint_posture import JointPosture

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config/missions/paper.yaml"
# per robot: (configuration [m, rad], velocity, actuator [N, Nm]) tolerances. Over 2 s, from the
# measured amplification above with a margin of about 30 (Phoenix q 1.7e-8, v 1.8e-6, u 0.03;
# Eelume q 2.8e-14, v 1.4e-13, u 3.8e-10). Runs of under a second, before Phoenix's base loop has
# amplified anything, agree to about 1e-14 (u 2e-10) and get SHORT.
TOL = {"phoenix": (5e-7, 5e-5, 1.0), "eelume": (1e-12, 5e-12, 1e-8)}
SHORT = {"phoenix": (1e-12, 1e-12, 1e-8), "eelume": (1e-12, 1e-12, 1e-8)}


def _mission(duration: float, **changes):
    m = load_mission(PAPER)
    m.duration = duration
    for k, v in changes.items():
        setattr(m, k, v)
    return m


def _compare(a: dict, b: dict, robots=("phoenix", "eelume"), tol=TOL) -> None:
    for name in robots:
        tq, tv, tu = tol[name]
        np.testing.assert_allclose(a[f"{name}.q"], b[f"{name}.q"], rtol=0, atol=tq, err_msg=name)
        np.testing.assert_allclose(a[f"{name}.v"], b[f"{name}.v"], rtol=0, atol=tv, err_msg=name)
        np.testing.assert_allclose(a[f"{name}.u"], b[f"{name}.u"], rtol=0, atol=tu, err_msg=name)
        np.testing.assert_allclose(a[f"{name}.k1"], b[f"{name}.k1"], rtol=1e-9, err_msg=name)
        for key in ("ee_pos_d", "ee_quat_d"):
            np.testing.assert_allclose(a[f"{name}.{key}"], b[f"{name}.{key}"], rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def both_loops():
    fast = Simulation(_mission(2.0))
    ref = Simulation(_mission(2.0), compiled=False)
    assert all(isinstance(r, CompiledRobot) for r in fast.loops.values())
    assert all(isinstance(r, ReferenceRobot) for r in ref.loops.values())
    return fast.run(), ref.run()


def test_compiled_loop_equals_the_reference_loop(both_loops):
    fast, ref = both_loops
    assert fast.status == ref.status == "completed"
    assert set(fast.log) == set(ref.log)
    for key in fast.log:
        assert fast.log[key].shape == ref.log[key].shape, key
        assert np.isnan(fast.log[key]).sum() == np.isnan(ref.log[key]).sum(), key
    _compare(fast.log, ref.log)
    for key in ("P", "L"):
        np.testing.assert_allclose(fast.log[key], ref.log[key], rtol=0, atol=5e-7)
    for key in ("t", "P_d", "L_d", "P_set", "L_set"):
        np.testing.assert_allclose(fast.log[key], ref.log[key], rtol=0, atol=1e-12)


def test_the_loop_really_moves_the_robots(both_loops):
    """Guard against a comparison of two idle runs: the mission moves both end effectors."""
    fast, _ = both_loops
    for name in ("phoenix", "eelume"):
        travel = np.linalg.norm(fast.log[f"{name}.ee_pos"][-1] - fast.log[f"{name}.ee_pos"][0])
        assert travel > 0.05, name


def test_rk4_compiled_equals_reference():
    fast = Simulation(_mission(0.3, integrator="rk4")).run()
    ref = Simulation(_mission(0.3, integrator="rk4"), compiled=False).run()
    assert fast.status == ref.status == "completed"
    _compare(fast.log, ref.log, tol=SHORT)
    euler = Simulation(_mission(0.3)).run()
    # and rk4 is not Euler in disguise: the integrators differ at the size of the Euler error
    assert np.abs(euler.log["eelume.v"] - fast.log["eelume.v"]).max() > 1e-9


def test_a_task_without_compiled_form_runs_on_the_reference_loop(tmp_path):
    """New task types need no compiled code: that robot runs the per-stage loop, the others stay
    compiled, and the mixed mission gives the same results."""

    class PlainJointPosture(JointPosture):
        def compiled_form(self, ref):
            return None

    register_task("plain_joint_posture_test")(PlainJointPosture)
    try:
        text = PAPER.read_text().replace("- - {type: base_attitude, axes: [pitch], gain: 0.3}",
                                         "- - {type: base_attitude, axes: [pitch], gain: 0.3}\n"
                                         "      - - {type: JP, gain: 0.05}")
        assert text != PAPER.read_text()
        (tmp_path / "a.yaml").write_text(text.replace("JP", "joint_posture").replace("../../", f"{ROOT}/"))
        (tmp_path / "b.yaml").write_text(text.replace("JP", "plain_joint_posture_test")
                                         .replace("../../", f"{ROOT}/"))
        ma, mb = load_mission(tmp_path / "a.yaml"), load_mission(tmp_path / "b.yaml")
        ma.duration = mb.duration = 1.0
        sa, sb = Simulation(ma), Simulation(mb)
        assert isinstance(sa.loops["eelume"], CompiledRobot)
        assert isinstance(sb.loops["eelume"], ReferenceRobot)
        assert isinstance(sb.loops["phoenix"], CompiledRobot)
        ra, rb = sa.run(), sb.run()
        assert ra.status == rb.status == "completed"
        _compare(ra.log, rb.log)
    finally:
        TASK_TYPES.pop("plain_joint_posture_test")


def test_single_robot_mission_without_cooperation():
    def single(compiled):
        m = _mission(1.0)
        m.robots.pop("phoenix")
        m.cooperation = None
        return Simulation(m, compiled=compiled).run()

    fast, ref = single(True), single(False)
    assert "P" not in fast.log and fast.status == "completed"
    _compare(fast.log, ref.log, robots=("eelume",))


def test_pinocchio_pass_gives_what_computeAllTerms_gives(robot, rng):
    """The compiled loop's crba (WORLD) + nonLinearEffects: same M, nle and joint Jacobians."""
    m = robot.model
    d1, d2 = m.createData(), m.createData()
    for _ in range(5):
        q, v = random_configuration(robot, rng), random_velocity(robot, rng)
        pin.computeAllTerms(m, d1, q, v)
        pin.crba(m, d2, q, pin.Convention.WORLD)
        pin.nonLinearEffects(m, d2, q, v)
        scale = np.abs(d1.M).max()
        np.testing.assert_allclose(d2.M, d1.M, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(d2.M, d2.M.T, rtol=0, atol=0)
        np.testing.assert_allclose(d2.nle, d1.nle, rtol=0, atol=1e-12 * max(1.0, np.abs(d1.nle).max()))
        np.testing.assert_allclose(d2.J, d1.J, rtol=0, atol=1e-14)


def test_free_flyer_integration_matches_pinocchio(robot, rng):
    m = robot.model
    out = np.empty(m.nq)
    for scale in (1e-9, 1e-4, 1e-2, 0.3, 2.0):
        for _ in range(20):
            q = random_configuration(robot, rng)
            dq = rng.normal(scale=scale, size=m.nv)
            kernels.integrate_configuration(q, dq / 0.25, 0.25, out)
            want = pin.integrate(m, q, dq)
            np.testing.assert_allclose(out, want, rtol=0, atol=1e-14 * max(1.0, 10 * scale))
            assert abs(np.linalg.norm(out[3:7]) - 1.0) < 1e-15


def test_rotation_conversions_match_conventions(rng):
    out = np.empty(4)
    rpy = np.empty(3)
    rotations = [pin.exp3(rng.normal(size=3) * 2.0) for _ in range(500)]
    rotations += [pin.exp3(np.pi * u / np.linalg.norm(u)) for u in rng.normal(size=(20, 3))]  # trace -1
    for R in rotations:
        kernels.rotation_to_quat(R, out)
        np.testing.assert_allclose(out, matrix_to_quat(R), rtol=0, atol=1e-15 * 4)
        kernels.rotation_to_rpy(R, rpy)
        np.testing.assert_allclose(pin.rpy.rpyToMatrix(rpy), R, rtol=0, atol=1e-14)
        if abs(rpy[1]) < 1.5:  # away from the pitch singularity the angles themselves agree
            np.testing.assert_allclose(rpy, matrix_to_rpy(R), rtol=0, atol=1e-13)


@pytest.mark.parametrize("case", ["regular", "near_singular", "rank_deficient_augmented", "four_levels"])
def test_task_priority_fast_path_and_fallback_match_the_svd_reference(rng, case):
    """The Cholesky path (well-conditioned levels) and the SVD fallback (damping active, or an
    augmented Jacobian of lower rank, as Phoenix's 8 x 9 stack of rank 7) both equal the numpy
    SVD algebra of uvms.solver."""
    rule = DampingRule()
    nv = 9
    for _ in range(20):
        w = 1.0 + rng.random(nv)
        J = rng.normal(size=(10, nv))
        bounds = np.array([0, 6, 8, 10])
        if case == "near_singular":
            J[5] = J[4] + 1e-4 * rng.normal(size=nv)  # s_min < epsilon: damping on level 1
        elif case == "rank_deficient_augmented":
            J[6] = J[0] + J[3]  # level 2 lies in level 1's row space: augmented rank 7 of 8
        elif case == "four_levels":
            bounds = np.array([0, 3, 5, 6, 9])
        c = rng.normal(size=J.shape[0])
        got = kernels.task_priority(J, c, bounds, w, rule.epsilon, rule.lambda_max, rule.rank_tol)
        want = task_priority_reference(J, c, bounds, w, rule)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("damped", [False, True])
def test_allocation_fast_path_and_fallback_match_the_svd_reference(rng, damped):
    from uvms.allocation import AllocationRule, allocate_reference

    rule = AllocationRule()
    for _ in range(20):
        B = rng.normal(size=(10, 12))
        if damped:
            B[9] = B[8] * (1 + 1e-6)  # two rows almost equal: s_min < epsilon
        lim = 1.0 + 10.0 * rng.random(12)
        tau = rng.normal(scale=5.0, size=10)
        for got, want in zip(kernels.allocate(B, tau, lim, rule.epsilon, rule.lambda_max),
                             allocate_reference(B, tau, lim, rule), strict=True):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * max(1.0, np.abs(want).max()))


def test_spd_solve(robot, rng):
    M = robot.mass_matrix(random_configuration(robot, rng))
    b = rng.normal(size=robot.nv)
    np.testing.assert_allclose(M @ kernels.solve_spd(M, b), b, rtol=0, atol=1e-9 * np.abs(b).max())
    A = rng.normal(size=(5, 5))  # not symmetric positive definite: LU instead
    np.testing.assert_allclose(A @ kernels.solve_spd(A, b[:5]), b[:5], atol=1e-10)


def test_divergence_in_the_compiled_loop_names_time_robot_and_quantity():
    m = _mission(2.0)
    m.robots["eelume"].v0[3] = 150.0  # a roll rate beyond MAX_ANGULAR_SPEED after the first step
    res = Simulation(m).run()
    assert res.status == "diverged"
    assert "eelume" in res.message and "rad/s" in res.message and "t = 0.001" in res.message
    assert res.log["t"].size == 1  # the instant before the divergence was logged


def test_three_robot_mission_with_a_thruster_rov_and_a_wide_allocation(tmp_path):
    """A third robot of another kind (8 thrusters and a 6-joint arm: B is 12 x 14, so the
    allocation is a minimum-norm solution) joins the paper mission; all three states share one
    compiled type, and the loop equals the reference loop for every robot."""
    import yaml

    data = yaml.safe_load(PAPER.read_text().replace("../../", f"{ROOT}/"))
    data["robots"]["rov"] = {
        "path": str(ROOT / "robots/examples/box_rov_so100"),
        "initial": {"base_position": [10.0, 0.0, 2.0], "joints_deg": [0.0, 90.0, -90.0, 0.0, 0.0, 0.0]},
        "tasks": [[{"type": "end_effector_configuration", "gain": 0.5}],
                  [{"type": "base_attitude", "axes": ["roll", "pitch"], "gain": 1.0}]],
        "weight": {"type": "joint_limits", "rule": "smooth"},
        # the SO-100's links weigh 20-160 g: joint gains within k1 beta dt / M_ii < 2 (docs/control.md)
        "controller": {"type": "agsta", "beta": 20.0, "lambda": [1.0] * 6 + [1e-3] * 6, "gamma1": 1.0,
                       "omega1": 2.0, "gamma2": 1e-8, "omega2": 2.0, "alpha_m": 1.0,
                       "k1_initial": [10.0] * 6 + [0.002] * 6, "K_p": 1.0, "K_o": 1.0, "K_theta": 1.0},
    }
    path = tmp_path / "three.yaml"
    path.write_text(yaml.safe_dump(data))

    def run(compiled):
        m = load_mission(path)
        m.duration = 0.5
        sim = Simulation(m, compiled=compiled)
        assert all(isinstance(r, CompiledRobot) == compiled for r in sim.loops.values())
        return sim.run()

    fast, ref = run(True), run(False)
    assert fast.status == ref.status == "completed"
    _compare(fast.log, ref.log, tol=SHORT)
    for key in ("q", "v", "u", "zeta_d"):
        np.testing.assert_allclose(fast.log[f"rov.{key}"], ref.log[f"rov.{key}"], rtol=0, atol=1e-9)
    assert np.abs(fast.log["rov.u"][-1, :8]).max() > 0.1  # the thrusters are working


def test_prepare_compiles_without_stepping():
    """Simulation.prepare loads the kernels before run's clock starts and moves nothing."""
    sim = Simulation(_mission(0.05))
    before = {n: (r.q.copy(), r.v.copy()) for n, r in sim.loops.items()}
    sim.prepare()
    for n, r in sim.loops.items():
        np.testing.assert_array_equal(r.q, before[n][0])
        np.testing.assert_array_equal(r.v, before[n][1])
    assert sim.log.n == 0 and sim.prepare() == 0.0
    assert sim.run().status == "completed" and sim.log.n == 6
