"""Reference models (section 6.2; Fossen 2011, sec. 12.1.1) and set-point schedules.

The compiled steps of :class:`VectorReference` and :class:`QuaternionReference` are checked
against the closed-form step response of omega^3 / (s + omega)^3, against the oracle models of
``tests/oracles.py`` (the same explicit-Euler law in numpy, and on SO(3) with Pinocchio's
log3/exp3), and for the properties a user relies on: no overshoot, continuous velocity and
acceleration, unit quaternions, the short way round. Set-points change through the references'
schedules as in the loop: ``schedule.update(t)``, the control reads the reference, ``step(dt)``.
"""

from __future__ import annotations

import numpy as np
import oracles
import pinocchio as pin
import pytest

from uvms.control.references import QuaternionReference, ReferenceModelParams, Schedule, VectorReference

_AXIS = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis / np.linalg.norm(axis)))


def rpy_quat(rpy_deg) -> np.ndarray:
    return oracles.R_to_quat(pin.rpy.rpyToMatrix(np.radians(rpy_deg)))


def quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle [rad] between two attitudes (double cover handled)."""
    return 2.0 * np.arccos(min(1.0, abs(float(a @ b))))


def _triple_pole_step(T: np.ndarray) -> np.ndarray:
    """Unit step response of omega^3 / (s + omega)^3 at T = omega t."""
    return 1.0 - np.exp(-T) * (1.0 + T + T**2 / 2)


def run(ref, n: int, dt: float, fields=("out", "xd", "xdd"), t0: float = 0.0) -> dict[str, np.ndarray]:
    """n steps of the loop's order from t0: set-points at t, record, step; recorded arrays."""
    rec: dict[str, list] = {f: [] for f in fields}
    for k in range(n + 1):
        ref.schedule.update(t0 + k * dt)
        for f in fields:
            rec[f].append(getattr(ref, f).copy())
        ref.step(dt)
    return {f: np.array(v) for f, v in rec.items()}


def test_vector_reference_step():
    """With damping 1 the model is omega^3/(s + omega)^3: its unit-step error at omega t = 12 is
    e^-12 (1 + 12 + 72) = 5.2e-4 < 1e-3 (at 10 it would be 2.8e-3); no overshoot; jerk bounded by
    omega^3 |step| (its value at t = 0+); velocity and acceleration start from 0 (continuous).
    The set-point steps at t = 1 s; the model rests at the first set-point until then."""
    w, dt, t1 = 0.5, 1e-3, 1.0
    x0, r = np.array([0.0, 1.0, -2.0, 0.5, 0.0, 3.0]), np.array([5.0, 2.0, 1.0, 0.5, -1.0, 1.0])
    step = r - x0
    ref = VectorReference.build([0.0, t1], [x0, r], ReferenceModelParams(w, 1.0))
    k1 = int(round(t1 / dt))
    n = k1 + int(round(12.0 / w / dt))
    rec = run(ref, n, dt)
    xs, xds, xdds = rec["out"], rec["xd"], rec["xdd"]
    assert np.array_equal(xs[:k1 + 1], np.broadcast_to(x0, (k1 + 1, 6)))  # at rest until t1
    assert np.array_equal(xds[:k1 + 1], np.zeros((k1 + 1, 6)))
    xs, xds, xdds = xs[k1:], xds[k1:], xdds[k1:]
    t = np.arange(xs.shape[0]) * dt
    assert np.abs(xs[-1] - r).max() <= 1e-3 * np.abs(step).max()
    # the closed-form response, within the O(dt) error of explicit Euler
    exact = x0 + np.outer(_triple_pole_step(w * t), step)
    assert np.abs(xs - exact).max() < 5 * w * dt * np.abs(step).max()
    # no overshoot: monotone towards the set-point, never past it
    moving = step != 0
    prog = (xs[:, moving] - x0[moving]) / step[moving]
    assert np.all(np.diff(prog, axis=0) >= -1e-15) and np.all(prog <= 1.0 + 1e-12)
    assert np.array_equal(xs[:, ~moving], np.broadcast_to(x0[~moving], (xs.shape[0], int((~moving).sum()))))
    # smoothness
    jerk = np.diff(xdds, axis=0) / dt
    assert np.all(np.abs(jerk) <= w**3 * np.abs(step) * (1 + 1e-9) + 1e-12)
    assert np.abs(np.diff(xds, axis=0)).max() <= dt * w**2 * np.abs(step).max()


def test_vector_reference_equals_the_oracle_model(rng):
    """A schedule of random set-points, damping != 1 too: x_d, x_d_dot, x_d_ddot equal the oracle's
    explicit-Euler model (measured: bit-identical, the same operations in the same order; tolerance
    1e-13, room for a compiler's reassociation)."""
    for zeta in (1.0, 0.7, 1.5):
        times = [0.0, 0.5, 3.0, 3.01, 7.0]
        values = [rng.normal(size=4) for _ in times]
        ref = VectorReference.build(times, values, ReferenceModelParams(0.8, zeta))
        model = oracles.VectorModel(values[0], 0.8, zeta)
        sched = oracles._Schedule(ref)
        dt = 1e-2
        for k in range(1200):
            t = k * dt
            ref.schedule.update(t)
            model.r = sched.at(t)
            np.testing.assert_array_equal(ref.setpoint, model.r)
            for a, b in ((ref.out, model.out), (ref.xd, model.xd), (ref.xdd, model.xdd)):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
            ref.step(dt)
            model.step(dt)


def test_vector_reference_second_step_is_smooth():
    """A new set-point while moving (as at t = 15 s of the mission) gives a jerk jump only."""
    w, dt = 0.2, 1e-2
    ref = VectorReference.build([0.0, dt, 15.0], [np.zeros(3), np.array([1.0, 0.0, 0.0]),
                                                  np.array([5.0, 2.0, 1.0])], ReferenceModelParams(w, 1.0))
    rec = run(ref, 9000, dt, ("xd", "xdd"))  # the second step at 15 s, then omega (90 - 15) s = 15
    dv, da = np.abs(np.diff(rec["xd"], axis=0)), np.abs(np.diff(rec["xdd"], axis=0))
    assert dv.max() <= dt * w**2 * 5.0 and da.max() <= dt * w**3 * 5.0
    assert np.allclose(ref.out, [5.0, 2.0, 1.0], atol=1e-3 * 5.0)


def test_unfiltered_reference_is_the_set_point():
    """Without a model x_d is the current set-point (a step) and x_d_dot stays 0; step() is a no-op."""
    ref = VectorReference.build([0.0, 2.0, 4.5], [np.array([1.0]), np.array([3.0]), np.array([-1.0])], None)
    assert not ref.filtered
    for t, expected in ((0.0, 1.0), (1.999, 1.0), (2.0, 3.0), (4.0, 3.0), (4.5, -1.0), (100.0, -1.0)):
        ref.schedule.update(t)
        ref.step(0.1)
        assert ref.out[0] == expected and ref.xd[0] == 0.0
    const = VectorReference.constant(np.array([2.0, -1.0]))
    const.schedule.update(50.0)
    const.step(0.1)
    assert np.array_equal(const.out, [2.0, -1.0]) and np.array_equal(const.xd, [0.0, 0.0])


def test_schedule_takes_the_last_entry_at_or_before_t():
    out = np.zeros(1)
    s = Schedule([0.0, 1.0, 2.5], [np.array([1.0]), np.array([2.0]), np.array([3.0])], out)
    assert s.events == [1.0, 2.5]
    seen = []
    for t in np.arange(0.0, 4.0, 0.25):
        s.update(t)
        seen.append(out[0])
    assert seen == [1.0] * 4 + [2.0] * 6 + [3.0] * 6
    # a late call (a step skipped over an event) still lands on the right entry
    s2 = Schedule([0.0, 1.0, 2.5], [np.array([1.0]), np.array([2.0]), np.array([3.0])], out)
    s2.update(3.0)
    assert out[0] == 3.0


def _quat_cases():
    small = axis_angle_quat([0.3, 0.2, 1.0], 0.7)
    yield pytest.param(small, _AXIS, 60.0, False, id="60deg")
    for angle, flip in ((170.0, False), (170.0, True), (190.0, False)):
        case_id = f"{angle:.0f}deg" + ("-flipped" if flip else "")
        yield pytest.param(np.array([1.0, 0, 0, 0]), _AXIS, angle, flip, id=case_id)
    # the paper's Phoenix end-effector step at t = 60 s: yaw 90 deg -> rpy (5, -20, 100) deg
    q0, q1 = rpy_quat([0.0, 0.0, 90.0]), rpy_quat([5.0, -20.0, 100.0])
    rel = oracles.qmul(oracles.qconj(q0), q1)
    angle = np.degrees(2 * np.arccos(rel[0]))
    yield pytest.param(q0, rel[1:] / np.linalg.norm(rel[1:]), angle, False, id="paper-phoenix")


@pytest.mark.parametrize("q0, axis, angle_deg, flip", list(_quat_cases()))
def test_quaternion_reference_model(q0, axis, angle_deg, flip):
    """A step of angle about a fixed axis: q_d stays unit (1e-12), turns about that axis only, the
    short way round (190 deg about n is 170 deg about -n; -q_set is the same attitude), its angle
    follows the scalar model (the same Euler discretisation, to 1e-8 rad), it equals the oracle's
    SO(3) model (to 1e-12), and it ends within 0.1 deg of the set-point (20 / omega s: e^-20 (1 + 20 + 200)
    = 4.5e-7 of the step)."""
    w, dt = 1.0, 1e-2
    q_set = oracles.qmul(q0, axis_angle_quat(axis, np.radians(angle_deg)))
    if flip:
        q_set = -q_set
    short = np.radians(min(angle_deg, 360.0 - angle_deg))
    direction = axis if angle_deg <= 180.0 else -axis
    m = QuaternionReference.build([0.0, dt], [q0, q_set], ReferenceModelParams(w, 1.0))
    scalar = VectorReference.build([0.0, dt], [np.zeros(1), np.array([short])], ReferenceModelParams(w, 1.0))
    oracle = oracles.QuaternionModel(q0, w, 1.0)
    oracle_sched = oracles._Schedule(m)
    n = int(round(20.0 / w / dt)) + 1
    for k in range(n + 1):
        t = k * dt
        m.schedule.update(t)
        scalar.schedule.update(t)
        oracle.r = oracle_sched.at(t)
        assert abs(np.linalg.norm(m.out) - 1.0) < 1e-12
        rel = oracles.qmul(oracles.qconj(q0), m.out)  # from the start, in the start's axes
        ang = 2.0 * np.arctan2(np.linalg.norm(rel[1:]), abs(rel[0]))
        assert ang == pytest.approx(scalar.out[0], abs=1e-8)
        if ang > 1e-3:
            assert np.sign(rel[0]) * rel[1:] / np.linalg.norm(rel[1:]) @ direction > 1 - 1e-9
        # the oracle works with rotation matrices (log3/exp3): measured 3.3e-14 (q), 2.7e-14 (omega)
        np.testing.assert_allclose(m.out, oracle.out, rtol=0, atol=1e-12)
        np.testing.assert_allclose(m.omega, oracle.w, rtol=0, atol=1e-12)
        m.step(dt)
        scalar.step(dt)
        oracle.step(dt)
    assert np.degrees(quat_angle(m.out, q_set)) < 0.1


def test_quaternion_reference_rate_is_the_body_rate_of_q_d():
    """omega_d is the angular velocity of q_d in the desired frame: q_d(t + dt) = q_d (x) exp(omega_d dt)."""
    dt = 1e-2
    m = QuaternionReference.build([0.0, dt], [np.array([1.0, 0, 0, 0]), axis_angle_quat(_AXIS, 1.0)],
                                  ReferenceModelParams(0.7, 1.0))
    for k in range(400):
        m.schedule.update(k * dt)
        q, w = m.out.copy(), m.omega.copy()
        m.step(dt)
        expected = oracles.R_to_quat(oracles.quat_to_R(q) @ pin.exp3(w * dt))
        assert 2.0 * np.linalg.norm(oracles.qmul(oracles.qconj(expected), m.out)[1:]) < 1e-12  # angle [rad]


def test_quaternion_reference_model_stays_unit_over_a_long_run(rng):
    """200 s at 100 Hz with a new random set-point every 20 s."""
    dt = 1e-2
    times = [20.0 * i for i in range(10)]
    values = [axis_angle_quat([0, 0, 1], 1.0)] + [axis_angle_quat(rng.normal(size=3), rng.uniform(0.5, 3.0))
                                                  for _ in times[1:]]
    m = QuaternionReference.build(times, values, ReferenceModelParams(0.3, 1.0))
    for k in range(20000):
        m.schedule.update(k * dt)
        m.step(dt)
        if k % 50 == 0:
            assert abs(np.linalg.norm(m.out) - 1.0) < 1e-12
    assert abs(np.linalg.norm(m.out) - 1.0) < 1e-12
    R = oracles.quat_to_R(m.out)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)


def test_unfiltered_quaternion_reference_is_the_set_point():
    q1 = axis_angle_quat(_AXIS, 0.4)
    m = QuaternionReference.build([0.0, 1.0], [np.array([2.0, 0.0, 0.0, 0.0]), q1], None)
    np.testing.assert_array_equal(m.out, [1.0, 0.0, 0.0, 0.0])  # the first set-point, normalised
    m.schedule.update(1.0)
    m.step(0.01)
    np.testing.assert_array_equal(m.out, q1)
    assert np.array_equal(m.omega, np.zeros(3))
