"""Task priority (eq. 12, 13, 25) and the joint-limit weight W(theta) (eq. 25, Sarkar et al. 1999).

The compiled solver (``uvms.control.priority``: :class:`TaskStack` and ``task_priority``)
and the compiled weights (``uvms.control.weights``) are checked against the SVD oracles of
``tests/oracles.py``, finite differences of H(theta), and the identities of weighted
pseudoinverses and null-space projectors. The projector is never formed by the package: it is
read column by column from the solver itself (a second level J = I with command e_i returns
N_W e_i). The tasks, gains and weights are those of ``config/missions/paper.yaml``.
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest
from conftest import ROOT, random_configuration

from uvms.app.mission import load_mission
from uvms.control.priority import DampingRule, TaskStack
from uvms.control.references import QuaternionReference, VectorReference
from uvms.control.tasks.base_attitude import AXES, BaseAttitude
from uvms.control.tasks.end_effector import EndEffectorConfiguration
from uvms.control.weights import RULES, JointLimitWeight
from uvms.model.conventions import quat_to_pin, rpy_to_quat

PAPER = ROOT / "config" / "missions" / "paper.yaml"
RULE = DampingRule()
ORACLE_RULE = (RULE.epsilon, RULE.lambda_max, RULE.rank_tol)


@pytest.fixture(scope="module")
def mission():
    return load_mission(PAPER)


# -- the compiled solver on given matrices ------------------------------------------------------
def solve(J, c, bounds, w, rule: DampingRule = RULE) -> np.ndarray:
    """zeta_d of the compiled ``task_priority`` on a fresh stack of the given rows."""
    J = np.asarray(J, dtype=float)
    stack = TaskStack.for_rows(list(bounds), J.shape[1], rule)
    stack.J[:], stack.c[:], stack.w[:] = J, c, w
    return stack.solve_rows().copy()


def projector(J, w) -> np.ndarray:
    """N_W of the rows J, read from the compiled solver: levels [J; I], c = [0; e_i] give N_W e_i
    (the identity level is undamped while every w < 1/eps^2, so its own inverse is exactly I)."""
    m, n = J.shape
    assert np.max(w) < 1.0 / RULE.epsilon**2
    stacked = np.vstack((J, np.eye(n)))
    cols = [solve(stacked, np.concatenate((np.zeros(m), e)), [0, m, m + n], w) for e in np.eye(n)]
    return np.array(cols).T


# -- the paper's stacks, built afresh --------------------------------------------------------------
class PaperStack:
    """A robot's paper tasks (EE configuration, then base attitude) with constant references that
    a test sets, its joint-limit weight (fresh memory) and the compiled TaskStack over them."""

    def __init__(self, setup) -> None:
        self.setup = setup
        self.robot = rb = setup.robot
        ee, base = setup.levels[0][0], setup.levels[1][0]
        assert isinstance(ee, EndEffectorConfiguration) and isinstance(base, BaseAttitude)
        self.ee = EndEffectorConfiguration("ee", ee.gain.copy(), VectorReference.constant(np.zeros(3)),
                                           QuaternionReference.build([0.0], [np.array([1.0, 0, 0, 0])], None))
        self.base = BaseAttitude("base", base.gain.copy(), [AXES[i] for i in base.axes],
                                 VectorReference.constant(np.zeros(base.dim)))
        w = setup.weight
        self.weight = JointLimitWeight(w.rule, w.lower.copy(), w.upper.copy(), w.margin,
                                       w.base_weight.copy(), np.full(rb.n_joints, -1.0))
        self.stack = TaskStack.build([[self.ee], [self.base]], rb.nv, self.weight)
        self.rule_name = {v: k for k, v in RULES.items()}[w.rule]
        self.kin = None

    def at(self, q: np.ndarray, hold: bool = True):
        """Kinematics at q (zero velocity); ``hold``: references at the current EE pose, level base."""
        self.kin = self.robot.kinematics(q, np.zeros(self.robot.nv))
        if hold:
            s = self.ee.state
            s.position.out[:] = self.kin.ee_pos
            s.position.xd[:] = 0.0
            s.attitude.out[:] = self.kin.ee_quat
            s.attitude.omega[:] = 0.0
            self.base.state.reference.out[:] = 0.0
            self.base.state.reference.xd[:] = 0.0
        return self.kin

    def perturb(self, rng) -> None:
        """Move every reference away from 'hold': a position offset, velocities, an attitude step."""
        s = self.ee.state
        s.position.out[:] = self.kin.ee_pos + rng.normal(scale=0.2, size=3)
        s.position.xd[:] = rng.normal(scale=0.1, size=3)
        s.attitude.out[:] = oracles.qmul(self.kin.ee_quat, axis_angle_quat(rng.normal(size=3), 0.3))
        s.attitude.omega[:] = rng.normal(scale=0.05, size=3)
        r = self.base.state.reference
        r.out[:] = r.out + rng.normal(scale=0.2, size=r.out.size)
        r.xd[:] = rng.normal(scale=0.1, size=r.out.size)

    def solve(self) -> np.ndarray:
        self.stack.fill(self.kin)
        return self.stack.solve(self.kin.q).copy()

    def levels(self):
        """(J, c) of each level, from the filled stack."""
        self.stack.fill(self.kin)
        b = self.stack.bounds
        return [(self.stack.J[b[i]:b[i + 1]].copy(), self.stack.c[b[i]:b[i + 1]].copy())
                for i in range(len(b) - 1)]

    def weights(self) -> np.ndarray:
        """W(theta) at the current configuration, memory reset (what the first solve uses)."""
        self.weight.reset()
        w = self.weight.weights(self.kin.q[7:])
        self.weight.reset()
        return w

    def oracle(self, q: np.ndarray, weights: oracles.JointLimitWeights) -> tuple[np.ndarray, np.ndarray]:
        """zeta_d and W of the numpy/Pinocchio oracle for the references currently set."""
        rb, nv = self.robot, self.robot.nv
        p, R, J_world = oracles.ee_kinematics(rb, q)
        att = self.ee.state.attitude
        q_d = att.out if att.out[0] >= 0 else -att.out  # the oracle's eq. (14) takes eta_d >= 0
        q_e = oracles.R_to_quat(R)
        if q_e @ q_d < 0:
            q_e = -q_e
        pos = self.ee.state.position
        J_a, c_a = oracles.ee_task(p, q_e, J_world, R, pos.out, pos.xd, False, q_d, att.omega, self.ee.gain)
        r = self.base.state.reference
        J_b, c_b = oracles.base_attitude_task(oracles.base_rpy(q), nv, self.base.axes, r.out, r.xd,
                                              self.base.gain)
        W = weights(q[7:])
        return oracles.task_priority(np.vstack((J_a, J_b)), np.concatenate((c_a, c_b)),
                                     [0, 6, 6 + J_b.shape[0]], W, *ORACLE_RULE), W

    def oracle_weights(self) -> oracles.JointLimitWeights:
        w = self.weight
        return oracles.JointLimitWeights(w.lower, w.upper, w.base_weight, self.rule_name, w.margin)


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis / np.linalg.norm(axis)))


def singular_phoenix(setup) -> np.ndarray:
    """Phoenix with its end effector a half-turn (about z) from the world axes: eta_e = 0, T_eps singular."""
    q = setup.q0.copy()
    q[3:7] = quat_to_pin(rpy_to_quat(np.array([0.0, 0.0, np.pi])))
    return q


# == the stack against the oracle ==================================================================
@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_stack_solution_equals_the_oracle(mission, name, rng):
    """Tasks, weights and priority together, compiled vs numpy/Pinocchio, along a sequence of
    configurations in which the stack keeps its state between solves as in the loop (the Weyl
    bounds of s_min and Sarkar's direction memory); the singular Phoenix pose included.
    Measured over 21 seeds, relative to the solution's size: 1.5e-12 at most, where s_min(J_a W^-1/2)
    is near epsilon = 0.01 (round-off amplified by the conditioning; the damping switches on
    there), 1e-14 elsewhere; tolerance 1e-11."""
    ps = PaperStack(mission.robots[name])
    weights = ps.oracle_weights()
    rb = ps.robot
    q = random_configuration(rb, rng, rotation_scale=1.5)
    configs = []
    for k in range(30):  # a random walk (small steps: the tracked bounds are reused) with jumps
        step = rng.normal(scale=0.02 if k % 10 else 1.0, size=rb.nv)
        q = pin.integrate(rb.model, q, step)
        q[7:] = np.clip(q[7:], rb.joint_lower + 0.02, rb.joint_upper - 0.02)
        configs.append(q.copy())
    if name == "phoenix":
        configs.insert(15, singular_phoenix(ps.setup))
    for q in configs:
        ps.at(q)
        ps.perturb(rng)
        zeta = ps.solve()
        ref, W = ps.oracle(q, weights)
        np.testing.assert_allclose(ps.stack.w, W, rtol=1e-12)
        assert np.abs(zeta - ref).max() <= 1e-11 * max(1.0, np.abs(ref).max()), np.abs(zeta - ref).max()


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_first_task_is_met_exactly_when_well_conditioned(mission, name, rng):
    ps = PaperStack(mission.robots[name])
    checked = 0
    for _ in range(30):
        ps.at(random_configuration(ps.robot, rng, rotation_scale=2.0))
        ps.perturb(rng)
        w = ps.weights()
        (J_a, c_a), _ = ps.levels()
        s_min = np.linalg.svd(J_a / np.sqrt(w), compute_uv=False).min()
        if s_min < 2 * RULE.epsilon:  # near a singularity the damping trades accuracy for bounds
            continue
        zeta = ps.solve()
        assert np.allclose(J_a @ zeta, c_a, rtol=0, atol=1e-9), (J_a @ zeta - c_a)
        checked += 1
    assert checked >= 10


def test_phoenix_end_effector_roll_is_its_base_roll(mission, rng):
    """Phoenix's arm has y-joints only: the augmented Jacobian [J_a; J_b] (roll, pitch) loses rank
    (7 of 8) at every configuration, Eelume's (6 + 1 rows) keeps full rank (section 6.4)."""
    for name, rank in (("phoenix", 7), ("eelume", 7)):
        ps = PaperStack(mission.robots[name])
        for _ in range(5):
            ps.at(random_configuration(ps.robot, rng, rotation_scale=1.0))
            (J_a, _), (J_b, _) = ps.levels()
            assert np.linalg.matrix_rank(np.vstack((J_a, J_b)), tol=1e-8) == rank


def _full_row_rank(rng, m: int, n: int) -> np.ndarray:
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return U @ np.hstack((np.diag(rng.uniform(0.5, 3.0, m)), np.zeros((m, n - m)))) @ V.T


def test_one_level_is_the_weighted_minimum_norm_solution(mission, rng):
    """Away from singularities zeta = J_W^+ c = W^-1 J^T (J W^-1 J^T)^-1 c (eq. 25): it meets the
    task exactly and no other solution of J zeta = c has a smaller W-norm."""
    cases = [(_full_row_rank(rng, int(rng.integers(1, 7)), 9), rng.uniform(1.0, 10.0, 9)) for _ in range(10)]
    ps = PaperStack(mission.robots["eelume"])
    ps.at(ps.setup.q0)
    cases.append((ps.levels()[0][0], ps.weights()))
    for J, w in cases:
        assert np.linalg.svd(J / np.sqrt(w), compute_uv=False).min() > RULE.epsilon  # undamped branch
        m, n = J.shape
        c = rng.normal(size=m)
        z = solve(J, c, [0, m], w)
        Winv = np.diag(1.0 / w)
        assert np.allclose(J @ z, c, rtol=0, atol=1e-10)
        assert np.allclose(z, Winv @ J.T @ np.linalg.solve(J @ Winv @ J.T, c), rtol=0, atol=1e-10)
        null = np.linalg.svd(J)[2][m:]
        for _ in range(5):
            other = z + null.T @ rng.normal(size=n - m)
            assert np.allclose(J @ other, c, atol=1e-9)
            assert z @ (w * z) <= other @ (w * other) + 1e-12


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_null_space_projector_is_the_weighted_orthogonal_one(mission, name, rng):
    """The projector the solver applies to lower levels, read from the solver: idempotent,
    J N = 0, W N symmetric (W-orthogonal), rank n - rank(J); also at the singular Phoenix pose
    (eta_e = 0) and for the rank-deficient augmented Jacobian [J_a; J_b]."""
    ps = PaperStack(mission.robots[name])
    n = ps.robot.nv
    for i in range(5):
        singular = name == "phoenix" and i == 0
        ps.at(singular_phoenix(ps.setup) if singular else random_configuration(ps.robot, rng))
        w = ps.weights()
        (J_a, _), (J_b, _) = ps.levels()
        for J, ww in ((J_a, w), (J_a, rng.uniform(1.0, 10.0, n)), (np.vstack((J_a, J_b)), w)):
            N = projector(J, ww)
            assert np.allclose(N @ N, N, atol=1e-10)
            assert np.allclose(J @ N, 0.0, atol=1e-9)
            W = np.diag(ww)
            assert np.allclose(W @ N, (W @ N).T, atol=1e-9)
            assert np.linalg.matrix_rank(N, tol=1e-8) == n - np.linalg.matrix_rank(J, tol=RULE.rank_tol)
            np.testing.assert_allclose(N, oracles.weighted_pinv(J, ww, *ORACLE_RULE)[1], rtol=0, atol=1e-10)


def test_a_level_already_implied_by_those_above_adds_nothing(mission, rng):
    """A third level that repeats rows of the levels above (with any command) lies in the row
    space of the augmented Jacobian: its projected step is zero, so zeta_d does not change."""
    ps = PaperStack(mission.robots["eelume"])
    for _ in range(5):
        ps.at(random_configuration(ps.robot, rng))
        ps.perturb(rng)
        w = ps.weights()
        (J_a, c_a), (J_b, c_b) = ps.levels()
        J2, c2 = np.vstack((J_a, J_b)), np.concatenate((c_a, c_b))
        z2 = solve(J2, c2, [0, 6, 7], w)
        for rows in (J_b, J_a[[0, 4]], 2.0 * J_a[[1]] - J_b):
            extra = rng.normal(size=rows.shape[0])
            z3 = solve(np.vstack((J2, rows)), np.concatenate((c2, extra)), [0, 6, 7, 7 + rows.shape[0]], w)
            np.testing.assert_allclose(z3, z2, rtol=0, atol=1e-12)


def test_singular_jacobian_gives_bounded_output(mission, rng):
    """At s_min = 0 the damping is lambda_max and every direction of W^1/2 J_W^+ is bounded by
    1/(2 lambda_max), so ||W^1/2 zeta|| <= ||c|| / (2 lambda_max)."""
    bound = 1.0 / (2.0 * RULE.lambda_max)
    m, n = 6, 9
    J0 = rng.normal(size=(m, 5)) @ rng.normal(size=(5, n))  # rank 5
    U, _, Vt = np.linalg.svd(J0)
    for delta in (0.0, 1e-9, 1e-6):
        J = J0 + delta * np.outer(U[:, -1], Vt[-1])  # smallest singular value = delta
        for w in (np.ones(n), rng.uniform(1.0, 10.0, n)):
            for _ in range(5):
                c = rng.normal(size=m)
                z = solve(J, c, [0, m], w)
                assert np.all(np.isfinite(z))
                assert np.linalg.norm(np.sqrt(w) * z) <= bound * np.linalg.norm(c) * (1 + 1e-12)
                np.testing.assert_allclose(z, oracles.weighted_pinv(J, w, *ORACLE_RULE)[0] @ c,
                                           rtol=0, atol=1e-10 * bound * np.linalg.norm(c))
        if delta > 0:  # the undamped pseudoinverse explodes along the singular direction
            assert np.linalg.norm(np.linalg.pinv(J) @ U[:, -1]) > 100 * bound

    # a real singularity: Phoenix's end effector a half-turn from the world axes (eta_e = 0)
    ps = PaperStack(mission.robots["phoenix"])
    kin = ps.at(singular_phoenix(ps.setup))
    assert abs(kin.ee_quat[0]) < 1e-9
    ps.perturb(rng)
    w = ps.weights()
    (J_a, c_a), _ = ps.levels()
    assert np.linalg.svd(J_a / np.sqrt(w), compute_uv=False).min() < 1e-9
    z = solve(J_a, c_a, [0, 6], w)
    assert np.linalg.norm(np.sqrt(w) * z) <= bound * np.linalg.norm(c_a) * (1 + 1e-12)
    zeta = ps.solve()
    assert np.all(np.isfinite(zeta)) and np.linalg.norm(zeta) < 1e3


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_lower_task_never_disturbs_higher(mission, name, rng):
    ps = PaperStack(mission.robots[name])
    r = ps.base.state.reference
    for i in range(6):
        singular = name == "phoenix" and i == 0
        ps.at(singular_phoenix(ps.setup) if singular else random_configuration(ps.robot, rng))
        ps.perturb(rng)
        (J_a, _), _ = ps.levels()
        ps.weight.reset()
        z1 = ps.solve()
        r.out[:] = r.out + rng.normal(scale=0.5, size=r.out.size)
        r.xd[:] = r.xd + rng.normal(scale=0.5, size=r.out.size)
        ps.weight.reset()
        z2 = ps.solve()
        assert np.linalg.norm(z2 - z1) > 1e-3  # the lower level did act ...
        assert np.allclose(J_a @ z2, J_a @ z1, rtol=0, atol=1e-10)  # ... only inside the null space


@pytest.mark.parametrize("demand", ["roll_rate", "roll_error"])
def test_phoenix_roll_demand_overrides_base_attitude(mission, demand):
    """Section 6.4: the EE task (priority 1) wins over base roll = 0 (priority 2); since Phoenix's
    joints all turn about y, the EE roll rate can only come from a base roll rate."""
    ps = PaperStack(mission.robots["phoenix"])
    kin = ps.at(ps.setup.q0)  # base level (yaw 90 deg), joints sum to 0
    assert np.allclose(kin.rpy[:2], 0.0) and abs(ps.setup.q0[7:].sum()) < 1e-12
    att = ps.ee.state.attitude
    if demand == "roll_rate":
        att.omega[:] = [0.1, 0.0, 0.0]  # about the end effector's x axis
    else:
        att.out[:] = oracles.qmul(kin.ee_quat, axis_angle_quat([1.0, 0.0, 0.0], np.radians(5.0)))
    (J_a, c_a), (J_b, c_b) = ps.levels()
    assert np.allclose(c_b, 0.0)  # the base task demands zero roll and pitch rate
    zeta = ps.solve()
    assert np.allclose(J_a @ zeta, c_a, atol=1e-9)
    omega_e = kin.ee_R.T @ kin.ee_J[3:] @ zeta  # EE angular velocity in its own axes
    if demand == "roll_rate":
        assert np.allclose(omega_e, att.omega, atol=1e-9)
    roll_rate = (oracles.T_nb(kin.rpy) @ zeta[3:6])[0]
    assert abs(omega_e[0]) > 0.005
    assert roll_rate == pytest.approx(omega_e[0], rel=1e-6)  # base roll rate = EE roll rate
    assert abs(J_b @ zeta - c_b)[0] > 0.005  # the lower task gives way


# == joint-limit weight ============================================================================
def _H(theta, lo, hi):
    return np.sum((hi - lo) ** 2 / (4 * (hi - theta) * (theta - lo)))


def _weight(rb, rule: str, base=(1.0,) * 6, margin: float = 1e-3) -> JointLimitWeight:
    return JointLimitWeight(RULES[rule], rb.joint_lower.copy(), rb.joint_upper.copy(), margin,
                            np.array(base, dtype=float), np.full(rb.n_joints, -1.0))


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_smooth_weight_is_one_plus_the_gradient_of_H(mission, name, rng):
    """w_i = 1 + |dH/dtheta_i| with H of Chan and Dubey, against central differences of H."""
    rb = mission.robots[name].robot
    wgt = _weight(rb, "smooth")
    lo, hi = rb.joint_lower, rb.joint_upper
    for _ in range(10):
        th = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
        h = 1e-6
        fd = np.array([(_H(th + h * e, lo, hi) - _H(th - h * e, lo, hi)) / (2 * h) for e in np.eye(th.size)])
        np.testing.assert_allclose(wgt.weights(th)[6:], 1.0 + np.abs(fd), rtol=1e-6, atol=1e-7)


def test_joint_limit_weights(mission):
    rb = mission.robots["phoenix"].robot
    lo, hi = rb.joint_lower, rb.joint_upper
    mid = 0.5 * (lo + hi)
    base = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    grad = lambda th: np.abs(oracles.joint_limit_gradient(th, lo, hi))  # noqa: E731
    for rule in ("sarkar", "smooth"):
        wgt = _weight(rb, rule, base)
        w = wgt.weights(mid)
        assert np.array_equal(w[:6], base)
        assert np.allclose(w[6:], 1.0)  # dH/dtheta = 0 at mid-range
        # towards the upper limit: weights grow without bound but stay finite at the limit
        prev = w[6:]
        for f in (0.3, 0.6, 0.9, 0.99, 0.999, 1.0):
            w = wgt.weights(mid + f * (hi - mid))[6:]
            assert np.all(w > prev) and np.all(np.isfinite(w))
            prev = w
        assert np.all(prev > 100)
    # moving away from a limit: Sarkar's rule gives 1, the smooth rule keeps 1 + |dH/dtheta|
    near, away = mid + 0.9 * (hi - mid), mid + 0.8 * (hi - mid)
    sarkar, smooth = _weight(rb, "sarkar", base), _weight(rb, "smooth", base)
    sarkar.weights(near)
    smooth.weights(near)
    assert np.allclose(sarkar.weights(away)[6:], 1.0)
    assert np.allclose(smooth.weights(away)[6:], 1.0 + grad(away))
    assert np.all(smooth.weights(away)[6:] > 1.5)
    # towards the lower limit from the other side too (|dH/dtheta| grows, w = 1 + |dH/dtheta|)
    sarkar.reset()
    sarkar.weights(mid - 0.5 * (mid - lo))
    th = mid - 0.7 * (mid - lo)
    assert np.allclose(sarkar.weights(th)[6:], 1.0 + grad(th))
    # rule none: W = I whatever the base weights and the joints
    assert np.array_equal(JointLimitWeight.none(rb).weights(near), np.ones(rb.nv))


@pytest.mark.parametrize("rule", ["none", "sarkar", "smooth"])
def test_joint_limit_weights_equal_the_oracle_along_a_motion(mission, rule, rng):
    """Sarkar's direction memory step by step, joints wandering up to and past the limits (the
    margin clamp) and back, for every rule."""
    rb = mission.robots["eelume"].robot
    base = rng.uniform(1.0, 5.0, 6)
    wgt = _weight(rb, rule, base, margin=2e-3)
    ref = oracles.JointLimitWeights(rb.joint_lower, rb.joint_upper, base, rule, 2e-3)
    span = rb.joint_upper - rb.joint_lower
    th = 0.5 * (rb.joint_lower + rb.joint_upper)
    for _ in range(200):
        th = np.clip(th + rng.normal(scale=0.08, size=th.size) * span,
                     rb.joint_lower - 0.01 * span, rb.joint_upper + 0.01 * span)
        np.testing.assert_allclose(wgt.weights(th), ref(th), rtol=1e-12)


def test_weighted_solution_moves_a_joint_near_its_limit_less(mission):
    ps = PaperStack(mission.robots["phoenix"])
    rb = ps.robot
    q = ps.setup.q0.copy()
    q[8] = rb.joint_upper[1] - 0.05  # elbow near its upper limit
    ps.at(q)
    w = ps.weights()
    g = np.abs(oracles.joint_limit_gradient(q[7:], rb.joint_lower, rb.joint_upper))
    assert w[7] > 10 and np.allclose(w[[6, 8]], 1.0 + g[[0, 2]])
    J_a = ps.levels()[0][0]
    c = np.array([0.1, 0.0, 0.1, 0.0, 0.0, 0.0])
    z_w = solve(J_a, c, [0, 6], w)
    z_1 = solve(J_a, c, [0, 6], np.ones(rb.nv))
    assert np.allclose(J_a @ z_w, c) and np.allclose(J_a @ z_1, c)
    assert abs(z_w[7]) < 0.5 * abs(z_1[7])
