"""The dynamic controllers: AGSTA (eq. 26-34), the PID baseline, and the tracking errors they read
(eq. 30).

The compiled controllers are checked against the formulas written out here, against the
oracles of ``tests/oracles.py`` (``Agsta``, ``Pid``, ``configuration_error``), on closed-loop
scalar plants whose behaviour is known in closed form (a disturbance rejected, an integrator
frozen at saturation), and for the direction of the restoring generalized force on a displaced
robot of ``config/missions/paper.yaml``.
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest
from conftest import ROOT, random_configuration

from uvms.app.mission import load_mission
from uvms.control.allocation import allocate
from uvms.control.controllers import Agsta, AgstaGains, ControlSignals, Pid
from uvms.control.controllers.agsta import k1_limit
from uvms.control.controllers.base import SampledPlant
from uvms.control.controllers.pid import pd_transition
from uvms.model.conventions import quat_to_pin, rpy_to_quat

PAPER = ROOT / "config" / "missions" / "paper.yaml"


@pytest.fixture(scope="module")
def mission():
    return load_mission(PAPER)


def signals(n: int, q: np.ndarray | None = None) -> ControlSignals:
    """Control signals of n degrees of freedom (q only matters for update_errors)."""
    return ControlSignals.build(np.zeros(1) if q is None else q.copy(), np.zeros(n), np.zeros(n), np.zeros(n))


def agsta_u(ag: Agsta, sig: ControlSignals, sigma: np.ndarray, dt: float) -> np.ndarray:
    """u for the sliding surface sigma: zeta = sigma with zeta_d = 0 and xi_tilde = 0 (eq. 31)."""
    sig.v[:] = sigma
    sig.zeta_d[:] = 0.0
    sig.xi_err[:] = 0.0
    ag.control(sig, dt)
    assert np.array_equal(ag.state.sigma, sigma)
    return sig.tau_c.copy()


# == tracking errors ===============================================================================
def test_configuration_error_is_actual_relative_to_desired(mission, rng):
    """xi_tilde = [R^T (p - p_d); sgn(eta_tilde) eps_tilde; theta - theta_d], q_tilde = q_d^* (x) q."""
    rb = mission.robots["eelume"].robot
    for _ in range(10):
        q, q_d = random_configuration(rb, rng), random_configuration(rb, rng)
        sig = signals(rb.nv, q)
        sig.q_d[:] = q_d
        e = sig.update_errors().copy()
        quat, quat_d = oracles.quat_from_pin(q[3:7]), oracles.quat_from_pin(q_d[3:7])
        qt = oracles.qmul(oracles.qconj(quat_d), quat)
        assert np.allclose(e[3:6], np.sign(qt[0]) * qt[1:], atol=1e-14)
        assert np.allclose(e[:3], oracles.quat_to_R(quat).T @ (q[:3] - q_d[:3]), atol=1e-12)
        assert np.array_equal(e[6:], q[7:] - q_d[7:])
        np.testing.assert_allclose(e, oracles.configuration_error(q, q_d), rtol=0, atol=1e-12)
        # q and -q are one attitude: the error does not see the sign of either quaternion
        for flip_q, flip_d in ((True, False), (False, True), (True, True)):
            sig.q[3:7] = -q[3:7] if flip_q else q[3:7]
            sig.q_d[3:7] = -q_d[3:7] if flip_d else q_d[3:7]
            np.testing.assert_allclose(sig.update_errors(), e, rtol=0, atol=1e-12)
    sig.q_d[:] = sig.q
    assert np.allclose(sig.update_errors(), 0.0, atol=1e-15)


# == AGSTA =========================================================================================
def _scalar_gains(**kw) -> AgstaGains:
    g = dict(beta=80.0, lam=0.1, gamma1=1.0, omega1=2.0, gamma2=4e-7, omega2=2.0, alpha_m=5e-3,
             k1_initial=1.0)
    g.update(kw)
    g = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in g.items()}
    return AgstaGains(**g, K_p=np.ones(3), K_o=np.ones(3), K_theta=np.ones(0))


def test_agsta_control_law_formulas(mission, rng):
    """u = -k1 phi1(sigma) + z (eq. 26-27); z_dot = -k2 phi2 with k2 = 2 eps k1 + lambda + 4 eps^2,
    eps = omega2 / (2 omega1) sqrt(gamma2 / gamma1) (eq. 28, 34b), read back from z."""
    g = mission.robots["phoenix"].controller.gains
    eps = 2.0 / (2 * 2.0) * np.sqrt(np.array([4e-7] * 3 + [8e-9] * 3 + [4e-10] * 3) / 1.0)
    assert np.allclose(g.epsilon, eps, rtol=1e-12)
    assert np.allclose(eps[:3], 3.16227766e-4) and np.allclose(eps[6:], 1e-5)
    ag = Agsta(g)
    k1 = np.array([500.0] * 6 + [10.0] * 3)
    assert np.array_equal(ag.state.k1, k1)
    beta = 80.0
    sigma = rng.normal(scale=0.01, size=9)
    dt = 1e-3
    u = agsta_u(ag, signals(9), sigma, dt)
    phi1 = np.sqrt(np.abs(sigma)) * np.sign(sigma) + beta * sigma
    phi2 = 0.5 * np.sign(sigma) + 1.5 * beta * np.sqrt(np.abs(sigma)) * np.sign(sigma) + beta**2 * sigma
    assert np.allclose(u, -k1 * phi1, rtol=1e-12)
    lam = np.array([0.1] * 6 + [10.0] * 3)
    k2 = -ag.state.z / (dt * phi2)
    assert np.allclose(k2, 2 * eps * k1 + lam + 4 * eps**2, rtol=1e-9)
    # k1 grows by omega1 sqrt(gamma1/2) dt where |sigma| > alpha_m, stays put elsewhere
    outside = np.abs(sigma) > np.array([5e-3] * 6 + [5e-6] * 3)
    assert np.allclose(ag.state.k1, k1 + np.where(outside, 2.0 * np.sqrt(0.5) * dt, 0.0))


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
def test_agsta_equals_the_oracle_over_a_run(mission, name, rng):
    """u, z and k1 step by step on the whole sliding surface sigma = zeta - zeta_d + Lambda xi_tilde
    (eq. 31) against the oracle, sigma crossing zero and alpha_m (measured: bit-identical; the
    tolerances leave room for a compiler's reassociation only)."""
    g = mission.robots[name].controller.gains
    ag, ref = Agsta(g), oracles.Agsta(g)
    n = g.beta.size
    sig = signals(n)
    for k in range(300):
        sig.v[:] = rng.normal(scale=0.02, size=n) * (1.0 if k % 7 else 1e-4)
        sig.zeta_d[:] = rng.normal(scale=0.02, size=n)
        sig.xi_err[:] = rng.normal(scale=0.01, size=n)
        ag.control(sig, 1e-3)
        sigma = ref.sliding_surface(sig.v, sig.zeta_d, sig.xi_err)
        u = ref.control(sigma, 1e-3)
        np.testing.assert_allclose(ag.state.sigma, sigma, rtol=1e-13, atol=1e-18)
        np.testing.assert_allclose(sig.tau_c, u, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ag.state.z, ref.z, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(ag.state.k1, ref.k1, rtol=1e-14)
    assert np.any(ag.state.k1 > g.k1_initial)


def test_agsta_rejects_a_smooth_disturbance():
    """x_dot = u + d(t), d = 0.5 sin t unknown to the controller (|d_dot| <= 0.5), sigma = x - x_ref
    with x_ref = 0.2 sin(t/2), Table 1 base gains and k1(0) = 1: after a reaching phase from
    sigma(0) = 1, |sigma| <= 1e-3 (a fifth of alpha_m = 5e-3) from t = 1 s to t = 12 s; u is then the
    equivalent control -(d - x_ref_dot); k1 grew while |sigma| > alpha_m, then stops (eq. 34a)."""
    g = _scalar_gains()
    ag = Agsta(g)
    sig = signals(1)
    dt = 1e-3
    x = np.array([1.0])
    t = np.arange(12000) * dt
    s_abs, k1, u_err = np.empty(t.size), np.empty(t.size), np.empty(t.size)
    for k, tk in enumerate(t):
        s = x - 0.2 * np.sin(0.5 * tk)
        u = agsta_u(ag, sig, s, dt)
        d = 0.5 * np.sin(tk)
        x = x + dt * (u + d)
        s_abs[k], k1[k] = abs(s[0]), ag.state.k1[0]
        u_err[k] = abs(u[0] + d - 0.1 * np.cos(0.5 * tk))
    assert np.all(np.isfinite(s_abs))
    assert s_abs[t >= 1.0].max() <= 1e-3
    assert u_err[t >= 2.0].max() < 0.01
    assert k1[-1] > g.k1_initial[0] + 0.1  # it adapted during the reaching phase ...
    assert k1[t >= 4.0].max() == k1[t >= 4.0].min()  # ... and not once inside the band


def test_agsta_integral_state_cancels_a_constant_disturbance():
    """x_dot = u + 2: the k1 phi1 term alone would need |sigma| ~ (2 / (k1 beta)) to balance the
    push; the integral state z (eq. 26) converges to -2 instead, so sigma ends inside the band."""
    ag = Agsta(_scalar_gains())
    sig = signals(1)
    dt = 1e-3
    x = np.array([0.0])
    for _ in range(8000):
        u = agsta_u(ag, sig, x, dt)
        x = x + dt * (u + 2.0)
    assert abs(x[0]) <= 5e-3
    assert ag.state.z[0] == pytest.approx(-2.0, abs=0.05)


def _displaced(setup, kind: str):
    """(q, q_d, displacement) with q_d the initial state turned to yaw 90 deg."""
    q_d = setup.q0.copy()
    q_d[3:7] = quat_to_pin(rpy_to_quat(np.radians([0.0, 0.0, 90.0])))
    q = q_d.copy()
    if kind == "position":
        d = np.array([0.1, 0.0, 0.0])  # 0.1 m north
        q[:3] += d
    elif kind == "attitude":
        d = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])  # body axis
        R = pin.rpy.rpyToMatrix(np.radians([0.0, 0.0, 90.0])) @ pin.exp3(0.05 * d)
        q[3:7] = pin.Quaternion(R).coeffs()
    else:
        d = np.zeros(setup.robot.n_joints)
        d[1] = 0.05
        q[7:] += d
    return q, q_d, d


def _displaced_signals(setup, kind: str):
    """(robot, q, displacement, signals with zeta = zeta_d = 0 and the errors of q against q_d)."""
    q, q_d, d = _displaced(setup, kind)
    sig = signals(setup.robot.nv, q)
    sig.q_d[:] = q_d
    sig.update_errors()
    return setup.robot, q, d, sig


def _assert_pushed_back(rb, q, u, kind, d) -> None:
    """The generalized force u (base frame) points from q back towards q_d, and only in the
    displaced coordinates."""
    if kind == "position":
        f_ned = rb.base_rotation(q) @ u[:3]
        assert np.linalg.norm(f_ned) > 0
        assert f_ned @ d / (np.linalg.norm(f_ned) * np.linalg.norm(d)) < -0.999
        assert np.allclose(u[3:], 0.0)
    elif kind == "attitude":
        torque = u[3:6]  # base frame; the rotation axis d is the same in both base frames
        assert np.all(torque * d < 0)
        assert np.allclose(u[:3], 0.0, atol=1e-9) and np.allclose(u[6:], 0.0)
    else:
        assert np.all(u[6:] * d <= 0) and (u[6:] @ d) < 0
        assert np.allclose(u[:6], 0.0)


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
@pytest.mark.parametrize("kind", ["position", "attitude", "joint"])
def test_agsta_pushes_a_displaced_robot_back(mission, name, kind):
    """Section 5 (the sign test): zeta = zeta_d = 0, xi displaced from xi_d; the generalized
    force u = -k1 phi1(sigma) must point back towards xi_d, whatever the quaternions' signs."""
    setup = mission.robots[name]
    rb, q, d, sig = _displaced_signals(setup, kind)
    q_d = sig.q_d.copy()
    ag = Agsta(setup.controller.gains)
    ag.control(sig, 1e-3)
    _assert_pushed_back(rb, q, sig.tau_c, kind, d)
    sigma = ag.state.sigma.copy()
    # q and -q are one attitude: sgn(eta_tilde) in Lambda (eq. 31) makes sigma sign-blind
    for flip_q, flip_d in ((True, False), (False, True), (True, True)):
        sig.q[3:7] = -q[3:7] if flip_q else q[3:7]
        sig.q_d[3:7] = -q_d[3:7] if flip_d else q_d[3:7]
        sig.update_errors()
        ag2 = Agsta(setup.controller.gains)
        ag2.control(sig, 1e-3)
        np.testing.assert_allclose(ag2.state.sigma, sigma, rtol=0, atol=1e-12)


# == PID ===========================================================================================
def test_pid_law_equals_the_oracle(rng):
    """tau_c = -K_p xi_tilde - K_d (zeta - zeta_d) - K_i I, I_dot = xi_tilde with conditional
    integration and |K_i I| <= integral_limit, step by step against the oracle while the actuators
    saturate now and then (the applied tau = clip(tau_c) of the previous step). Measured: bit-identical."""
    n = 9
    K_p, K_i, K_d = rng.uniform(1, 50, n), rng.uniform(0, 20, n), rng.uniform(1, 50, n)
    K_i[2] = 0.0  # no integral action on one DOF
    limit = np.where(np.arange(n) % 3 == 0, 0.5, np.inf)
    pid, ref = Pid(K_p, K_i, K_d, limit), oracles.Pid(K_p, K_i, K_d, limit)
    sig = signals(n)
    lim = rng.uniform(0.5, 2.0, n)
    frozen_seen = np.zeros(n)
    for k in range(400):
        applied = np.clip(sig.tau_c, -lim, lim)
        sig.tau[:] = applied
        sig.xi_err[:] = rng.normal(scale=0.05, size=n) + (0.05 if k < 200 else -0.05)
        sig.v[:] = rng.normal(scale=0.02, size=n)
        sig.zeta_d[:] = rng.normal(scale=0.02, size=n)
        pid.control(sig, 1e-2)
        tau_c = ref.control(sig.xi_err, sig.v, sig.zeta_d, applied, 1e-2)
        np.testing.assert_allclose(sig.tau_c, tau_c, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(pid.state.integral, ref.I, rtol=1e-13, atol=1e-16)
        frozen_seen += pid.state.frozen
    assert np.all(np.abs(K_i * ref.I) <= limit * (1 + 1e-12))
    assert np.all(frozen_seen[K_i > 0] > 0) and np.all(frozen_seen < 400)  # both branches ran


def test_pid_integrator_is_frozen_while_saturated_in_the_direction_of_the_error():
    """Conditional integration: I integrates while the actuator delivers the command; it is held
    while the actuator saturates and integrating would push further into the limit; it runs
    again as soon as integrating would pull the command back (error reversed), still saturated."""
    K_p, K_i, K_d, lim, dt = 2.0, 1.0, 1.0, 1.0, 0.01
    pid = Pid(np.array([K_p]), np.array([K_i]), np.array([K_d]), np.array([np.inf]))
    sig = signals(1)

    def step(e: float, saturate: bool) -> None:
        sig.tau[0] = np.clip(sig.tau_c[0], -lim, lim) if saturate else sig.tau_c[0]
        sig.xi_err[0] = e
        pid.control(sig, dt)

    for _ in range(50):  # small error, no saturation: I = sum of e dt
        step(0.1, saturate=False)
    I0 = pid.state.integral[0]
    assert I0 == pytest.approx(50 * 0.1 * dt, rel=1e-12) and pid.state.frozen[0] == 0.0
    step(1.0, saturate=False)  # a large error: tau_c = -2.05, beyond the limit of 1
    I1 = pid.state.integral[0]
    for _ in range(100):  # the actuator saturates at -1 in the direction the error asks for
        step(1.0, saturate=True)
        assert pid.state.frozen[0] == 1.0 and pid.state.integral[0] == I1
        assert sig.tau_c[0] == pytest.approx(-K_p * 1.0 - K_i * I1, rel=1e-12)
    step(-0.2, saturate=True)  # the error reverses while still saturated (tau_c was -2.05): unwinding
    assert pid.state.frozen[0] == 0.0 and pid.state.integral[0] == pytest.approx(I1 - 0.2 * dt, rel=1e-12)
    # without K_i nothing is frozen (nothing can wind up)
    p0 = Pid(np.array([K_p]), np.zeros(1), np.array([K_d]), np.array([np.inf]))
    s0 = signals(1)
    s0.xi_err[0] = 5.0
    for _ in range(3):
        s0.tau[0] = np.clip(s0.tau_c[0], -lim, lim)
        p0.control(s0, dt)
        assert p0.state.frozen[0] == 0.0 and s0.tau_c[0] == -K_p * 5.0


def _saturated_double_integrator(report_applied: bool, x0: float = 5.0, T: float = 40.0):
    """x_ddot = u, u = clip(tau_c, -1, 1), PID (K_p 1, K_i 0.5, K_d 1.5) towards x = 0 from x0, zeta_d = 0;
    ``report_applied``: the controller learns the applied u (else it believes tau = tau_c)."""
    pid = Pid(np.array([1.0]), np.array([0.5]), np.array([1.5]), np.array([np.inf]))
    sig = signals(1)
    dt = 0.01
    x, xd = x0, 0.0
    xs = np.empty(int(T / dt))
    for k in range(xs.size):
        sig.xi_err[0], sig.v[0] = x, xd
        pid.control(sig, dt)
        u = min(max(sig.tau_c[0], -1.0), 1.0)
        sig.tau[0] = u if report_applied else sig.tau_c[0]
        xd += dt * u
        x += dt * xd
        xs[k] = x
    return xs


def test_pid_anti_windup_limits_the_overshoot_after_saturation():
    """A 5-m step with the actuator saturated for seconds: with the applied force fed back the
    integrator does not wind up; the overshoot is 1.4 m (measured) and the position settles to
    within 1 cm in 40 s. Fed the command instead (no anti-windup), the wound-up integrator
    overshoots by 32 m (measured) and the loop is still 40 m away after 40 s."""
    aw = _saturated_double_integrator(True)
    wound = _saturated_double_integrator(False)
    assert -aw.min() < 0.3 * 5.0
    assert abs(aw[-1]) < 0.01
    assert -wound.min() > 10 * -aw.min()
    assert abs(wound[-1]) > 1.0


def test_pid_integral_removes_a_constant_offset():
    """x_ddot = u + 2 (a constant push, e.g. net buoyancy): PD alone settles at the offset
    x = 2 / K_p; the integral action brings x back to 0."""
    def final(K_i: float) -> float:
        pid = Pid(np.array([4.0]), np.array([K_i]), np.array([4.0]), np.array([np.inf]))
        sig = signals(1)
        dt, x, xd = 0.01, 0.0, 0.0
        for _ in range(3000):
            sig.xi_err[0], sig.v[0] = x, xd
            pid.control(sig, dt)
            sig.tau[0] = sig.tau_c[0]
            xd += dt * (sig.tau_c[0] + 2.0)
            x += dt * xd
        return x

    assert final(0.0) == pytest.approx(0.5, rel=1e-6)
    assert abs(final(2.0)) < 1e-4


@pytest.mark.parametrize("name", ["phoenix", "eelume"])
@pytest.mark.parametrize("kind", ["position", "attitude", "joint"])
def test_pid_pushes_a_displaced_robot_back(mission, name, kind):
    """zeta = zeta_d = 0 and xi displaced from xi_d: tau_c = -K_p xi_tilde - K_i dt xi_tilde points back."""
    rb, q, d, sig = _displaced_signals(mission.robots[name], kind)
    pid = Pid(np.full(rb.nv, 100.0), np.full(rb.nv, 10.0), np.full(rb.nv, 50.0), np.full(rb.nv, np.inf))
    pid.control(sig, 1e-3)
    _assert_pushed_back(rb, q, sig.tau_c, kind, d)


def test_pid_brings_a_displaced_phoenix_back(mission):
    """Closed loop on Phoenix's dynamics (eq. 2, explicit Euler at 100 Hz, B = I, its actuator
    limits): displaced 0.1 m north, 3 deg in yaw and 0.05 rad at the elbow from a held
    configuration, the PID (gains proportional to the diagonal of M) brings it back: the base
    first moves south, and after 20 s every error is below a tenth of its start (measured: yaw 3 %,
    position 0.3 %, elbow 0.1 %; the integral term makes the approach oscillate slowly)."""
    setup = mission.robots["phoenix"]
    rb = setup.robot
    q_d = setup.q0.copy()
    q = q_d.copy()
    q[0] += 0.1
    q[3:7] = pin.Quaternion(rb.base_rotation(q_d) @ pin.exp3(np.radians([0.0, 0.0, 3.0]))).coeffs()
    q[8] += 0.05
    v = np.zeros(rb.nv)
    Md = np.diag(rb.mass_matrix(q_d))
    pid = Pid(1.0 * Md, 0.2 * Md, 2.0 * Md, np.full(rb.nv, np.inf))
    sig = ControlSignals.build(q, v, np.zeros(rb.nv), np.zeros(rb.nv))
    sig.q_d[:] = q_d
    e0 = np.abs(sig.update_errors()).copy()
    dt = 0.01
    north = []
    for _ in range(2000):
        sig.update_errors()
        pid.control(sig, dt)
        _, _, tau = allocate(rb.thrust_matrix(q), sig.tau_c, rb.actuator_limits)
        sig.tau[:] = tau
        a = rb.forward_dynamics(q, v, tau)
        q[:] = pin.integrate(rb.model, q, v * dt)
        v[:] = v + a * dt
        north.append(q[0] - q_d[0])
    e = np.abs(sig.update_errors())
    assert north[50] < 0.1 and np.all(np.diff(north[:50]) <= 0)
    moved = e0 > 1e-6
    assert np.all(e[moved] < 0.1 * e0[moved]), (e, e0)
    assert np.all(e[~moved] < 0.1 * e0[moved].min())


# == sampled-stability checks (docs/control.md) ====================================================
def _agsta_on_an_inertia(k1: float, alpha_m: float, m: float, dt: float = 1e-3, T: float = 20.0):
    """v_dot = (u + 0.2 sin t) / m, sigma = v, Eelume's joint gains with k1 and alpha_m given:
    (max |sigma| over the last half, k1 at the middle, k1 at the end)."""
    ag = Agsta(_scalar_gains(k1_initial=k1, alpha_m=alpha_m, lam=10.0, gamma2=4e-10))
    sig = signals(1)
    v = np.array([0.01])
    n = int(T / dt)
    s = np.empty(n)
    k1_mid = 0.0
    for k in range(n):
        u = agsta_u(ag, sig, v, dt)
        v = v + dt * (u + 0.2 * np.sin(k * dt)) / m
        s[k] = abs(v[0]) if np.isfinite(v[0]) and abs(v[0]) < 1e3 else np.inf
        if not np.isfinite(s[k]):
            return np.inf, k1_mid, np.inf
        if k == n // 2:
            k1_mid = ag.state.k1[0]
    return s[n // 2:].max(), k1_mid, ag.state.k1[0]


def _plant(M_inv, dt=1e-3, integrator="euler") -> SampledPlant:
    M_inv = np.atleast_2d(np.asarray(M_inv, dtype=float))
    return SampledPlant(M_inv, dt, integrator, [f"d{i}" for i in range(M_inv.shape[0])])


def test_the_sampled_agsta_chatters_on_its_period_2_orbit():
    """Without z (lambda, gamma2 ~ 0) and without adaptation (alpha_m far away), the sampled law
    on v_dot = u / m settles on the orbit sigma -> -sigma of amplitude (c / (2 - c beta))^2,
    c = k1 dt / m, the amplitude k1_limit keeps below alpha_m."""
    m, dt, beta = 2.0, 1e-3, 80.0
    for k1 in (5.0, 20.0, 40.0):
        ag = Agsta(_scalar_gains(k1_initial=k1, alpha_m=1e3, lam=1e-12, gamma2=1e-30, beta=beta))
        sig, v = signals(1), np.array([0.01])
        for _ in range(4000):
            v = v + dt * agsta_u(ag, sig, v, dt) / m
        c = k1 * dt / m
        assert abs(v[0]) == pytest.approx((c / (2.0 - c * beta)) ** 2, rel=1e-4)
        assert ag.state.k1[0] == k1


@pytest.mark.parametrize("alpha_m", [5e-3, 5e-6])
def test_k1_limit_is_where_sigma_stops_settling(alpha_m):
    """k1_limit = 2 sqrt(alpha_m) / ((1 + beta sqrt(alpha_m)) dt / m); on a 2-kg m^2 inertia with
    Table 1's beta and Eelume's joint lambda, z and a disturbance included: at 0.9 of it sigma
    settles inside alpha_m and k1 stops adapting; at 1.25 of it sigma leaves alpha_m and k1 keeps
    growing (or the loop diverges). Measured by sweeping: the threshold lies at 0.95-1.2 of the
    limit. check() flags only the second, and with a run, the k1 reached."""
    m, dt = 2.0, 1e-3
    lim = k1_limit(np.array([80.0]), np.array([alpha_m]), np.array([1.0 / m]), dt)[0]
    s_in, mid_in, end_in = _agsta_on_an_inertia(0.9 * lim, alpha_m, m)
    assert s_in < alpha_m and end_in == mid_in
    s_out, mid_out, end_out = _agsta_on_an_inertia(1.25 * lim, alpha_m, m)
    assert s_out > alpha_m and end_out > mid_out
    for ratio, flagged in ((0.9, False), (1.25, True)):
        ag = Agsta(_scalar_gains(k1_initial=ratio * lim, alpha_m=alpha_m))
        assert bool(ag.check(_plant(1.0 / m))) is flagged
        for reached in (0.9, 1.1):  # with a run: the largest k1 reached, not k1_initial
            run = {"k1": np.array([[0.5 * lim], [reached * lim], [0.7 * lim]])}
            assert bool(ag.check(_plant(1.0 / m), run)) is (reached > 1.0)


def test_the_agsta_check_sees_the_coupling_of_m_inv():
    """Two degrees of freedom whose M^-1 couples them strongly: each at 0.8 of its own k1 limit,
    the linear part of the coupled sampled loop is unstable (the per-DOF check alone would pass);
    run, sigma leaves alpha_m by orders of magnitude."""
    M_inv = np.array([[1.0, 0.9], [0.9, 1.0]]) / 2.0
    beta, alpha = 80.0, 5e-3
    lim = k1_limit(np.full(2, beta), np.full(2, alpha), np.diag(M_inv), 1e-3)
    g = _scalar_gains(k1_initial=0.8 * lim, alpha_m=[alpha, alpha], beta=[beta, beta], lam=[0.1, 0.1],
                      gamma1=[1.0, 1.0], omega1=[2.0, 2.0], gamma2=[4e-7, 4e-7], omega2=[2.0, 2.0])
    ag = Agsta(g)
    warnings = ag.check(_plant(M_inv))
    assert len(warnings) == 1 and warnings[0].startswith("the coupled degrees of freedom"), warnings
    sig, v = signals(2), np.array([1e-3, -1e-3])
    peak = 0.0
    for _ in range(400):
        v = v + 1e-3 * M_inv @ agsta_u(ag, sig, v, 1e-3)
        peak = max(peak, float(np.abs(v).max()))
        if peak > 1.0:
            break
    assert peak > 100 * alpha
    decoupled = Agsta(g).check(_plant(np.diag(np.diag(M_inv))))
    assert decoupled == []


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_pd_transition_is_one_held_step(integrator, rng):
    """pd_transition's matrix against one step written out: Euler as the loop's euler_step (q
    with the old velocity, then v), RK4 on [x; v]' = [v; M^-1 tau] with tau held."""
    n, h = 3, 0.01
    A = rng.normal(size=(n, n))
    M_inv = np.linalg.inv(A @ A.T + n * np.eye(n))
    K_p, K_d = rng.uniform(1.0, 50.0, n), rng.uniform(1.0, 20.0, n)
    x, v = rng.normal(size=n), rng.normal(size=n)
    tau = -K_p * x - K_d * v
    if integrator == "euler":
        x1, v1 = x + h * v, v + h * M_inv @ tau
    else:
        def f(y):
            return np.r_[y[n:], M_inv @ tau]
        y = np.r_[x, v]
        k1 = f(y)
        k2 = f(y + h / 2 * k1)
        k3 = f(y + h / 2 * k2)
        k4 = f(y + h * k3)
        x1, v1 = np.split(y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), 2)
    np.testing.assert_allclose(pd_transition(M_inv, K_p, K_d, h, integrator) @ np.r_[x, v], np.r_[x1, v1],
                               rtol=1e-12, atol=1e-14)


def test_the_pid_check_follows_the_integrator():
    """K_p h^2 / m = 1, K_d h / m = 2.3: stable sampled by Euler (the loop's ODE1), unstable with
    rk4's held step; check() says so for each."""
    h, m = 1e-3, 4.0
    pid = Pid(np.array([m / h**2]), np.array([0.0]), np.array([2.3 * m / h]), np.array([np.inf]))
    assert pid.check(_plant(1.0 / m, h, "euler")) == []
    assert len(pid.check(_plant(1.0 / m, h, "rk4"))) == 1


def test_the_pid_check_agrees_with_the_simulation(tmp_path):
    """config/missions/box_rov_alone.yaml for 1 s, the wrist-roll joint's K_d set to 1.9 and to 2.1
    times its effective inertia / dt (Euler's limit is 2): the check passes the first and flags the
    second; the simulation completes the first and diverges on the second (numerical noise
    growing by 1.1 per step)."""
    import yaml

    from uvms.app.info import gain_check
    from uvms.sim.simulation import Simulation

    path = ROOT / "config" / "missions" / "box_rov_alone.yaml"
    data = yaml.safe_load(path.read_text().replace("../../", f"{ROOT}/"))
    setup = load_mission(path).robots["rov"]
    i = setup.robot.dof_names.index("wrist_roll")
    m_inv = float(np.linalg.inv(setup.robot.mass_matrix(setup.q0))[i, i])
    for ratio, unstable in ((1.9, False), (2.1, True)):
        data["simulation"]["duration"] = 1.0
        data["robots"]["rov"]["controller"]["K_d"][i] = float(ratio / (1e-3 * m_inv))
        p = tmp_path / f"m{ratio}.yaml"
        p.write_text(yaml.safe_dump(data))
        mission = load_mission(p)
        warned = gain_check(mission.robots["rov"], mission)
        assert bool(warned) is unstable and (not warned or "dof 'wrist_roll'" in warned[0]), warned
        assert (Simulation(mission).run().status == "diverged") is unstable


def test_info_warns_about_the_bare_arm(tmp_path, capsys):
    """`uvms info --mission`: with the paper's armature the gains pass; with Phoenix's joint drives
    removed (the bare 10.6-kg arm), the elbow and wrist are flagged (docs/control.md)."""
    import re
    import shutil

    from uvms.app.cli import main

    assert main(["info", "--mission", str(PAPER)]) == 0
    text = capsys.readouterr().out
    assert "warning:" not in text and text.count("no warning from the sampled-stability checks") == 2
    assert "largest k1" in text and "wrist_pitch" in text
    shutil.copytree(ROOT / "robots" / "phoenix", tmp_path / "phoenix")
    desc = tmp_path / "phoenix" / "robot.yaml"
    desc.write_text(re.sub(r"\njoints:\n(  .*\n)+", "\n", desc.read_text()))
    bare = tmp_path / "paper.yaml"
    bare.write_text(PAPER.read_text().replace("../../robots/phoenix", str(tmp_path / "phoenix"))
                    .replace("../../", f"{ROOT}/"))
    assert main(["info", "--mission", str(bare)]) == 0
    warned = re.findall(r"warning: dof '(\w+)'", capsys.readouterr().out)
    assert warned == ["elbow", "wrist_pitch"]
