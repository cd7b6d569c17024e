"""Task references: set-point schedules and the reference models that smooth them (section 6.2).

Every task reference (the end-effector position and attitude, the base attitude and position,
the joint posture, the cooperation scheme's operation point and virtual line) is a set-point
schedule (piecewise constant in time) filtered by a reference model. Both models are third
order, a first-order low-pass in series with a critically (or otherwise) damped
mass-spring-damper (Fossen 2011, sec. 12.1.1):

    x_ddd = omega^3 (r - x) - (2 zeta + 1) omega x_dd - (2 zeta + 1) omega^2 x_d

The quaternion model applies the same law on SO(3): the "position error" is the rotation vector
e = log(q_d^* (x) q_set) in the desired frame, the states are the desired attitude q_d, its body
rate omega_d and angular acceleration alpha_d; q_d moves by the exponential map, so it stays unit.
Both are advanced with explicit Euler at the control rate (they are discrete-time filters of the
controller, not part of the plant). Without a model the reference is the set-point itself (a
step), with zero rate.

``type: minimum_jerk`` is the other model: at each set-point change the reference follows the
quintic polynomial of least integrated squared jerk (Flash and Hogan 1985) from its present value,
rate and acceleration to rest at the set-point in ``duration`` seconds, and holds it there. It
settles exactly, in a known time, with a peak jerk of 60 A / T^3 for a step A from rest (the
third-order model's is omega^3 A at the step, and it never settles exactly). For attitudes the
polynomial runs on the rotation vector e of q_d relative to the attitude q_0 at the change,
q_d = q_0 (x) exp(e), with omega_d = J_r(e) e_dot (J_r the right Jacobian of SO(3)); a change
from rest rotates about one fixed axis. The polynomial is evaluated in closed form at each step.

``type: trapezoidal`` (vector references) bounds the peak speed instead: a step A moves at the
cruise speed A / (T - T_r) between a speed-up and a slow-down of ``ramp`` T_r seconds each, whose
speed follows the quintic smoothstep 10 s^3 - 15 s^4 + 6 s^5 (so acceleration and jerk are
continuous), and is at rest on the set-point ``duration`` T after the change. Its peak speed is
1/(1 - T_r/T) A/T against 1.875 A/T for the minimum-jerk quintic; where the loads grow with the
square of the speed (Munk moments, drag) that is what matters. With ``jerk_time`` T_j each ramp is
instead the jerk-limited S-curve of machine motion: the acceleration rises at constant jerk for
T_j, holds, and falls for T_j (T_j <= T_r / 2). Its peak acceleration is V / (T_r - T_j), V the
cruise speed, against the smoothstep's 1.875 V / T_r: where the force a controller must find grows
with the acceleration (a heavy vehicle's inertia), that is what matters; its jerk is V / (T_j
(T_r - T_j)) in steps. Every change adds the profile of its
difference to the running ones (the model is linear), so a change during a transfer stays smooth;
at most STEPS_AT_ONCE = 4 transfers may overlap.

YAML (in a task entry, or its ``position`` / ``orientation`` section)::

    target: [..]                        # a constant set-point, or:
    reference_model: {natural_frequency: 0.2, damping: 1.0}   # or {type: minimum_jerk, duration: 40}
    schedule:
      - {t: 0.0, initial: true}         # the value at t = 0
      - {t: 60.0, target: [..]}         # (orientation: rpy / rpy_deg / quaternion)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import njit, python_field, struct
from ..config import Section
from ..exceptions import StateError
from ..model.conventions import normalize_quat, qmul, rpy_to_quat
from ..schema import Computed, Key, Schema

# the time of a schedule entry, in every schedule
SET_POINT_TIME = Key("t", "number", "When the set-point takes effect; the first at 0, then strictly "
                     "increasing.", "s")

MODEL_TYPES = ("third_order", "minimum_jerk", "trapezoidal")
STEPS_AT_ONCE = 4  # trapezoidal: set-point changes whose profiles may overlap
REFERENCE_MODEL = Schema("Reference model", (
    Key("type", "string", "`third_order`: the linear filter of section 6.2 (Fossen 2011, sec. 12.1.1); "
        "`minimum_jerk`: a quintic from the present state to rest at each set-point in `duration`; "
        "`trapezoidal` (vectors): speed up over `ramp`, cruise, slow down over `ramp`, at rest after "
        "`duration`; at most 4 such transfers at once.", "", "third_order", choices=MODEL_TYPES),
    Key("natural_frequency", "number", "omega of the third-order reference model (section 6.2; Fossen "
        "2011, sec. 12.1.1), > 0.", "rad/s", Computed("required with type third_order")),
    Key("damping", "number", "zeta of its mass-spring-damper part, > 0 (third_order).", "", 1.0),
    Key("duration", "number", "Time from a set-point change to rest at the set-point, > 0 "
        "(minimum_jerk, trapezoidal).", "s", Computed("required with type minimum_jerk or trapezoidal")),
    Key("ramp", "number", "Time to reach the cruise speed, and to stop from it, in (0, duration / 2] "
        "(trapezoidal).", "s", Computed("required with type trapezoidal")),
    Key("jerk_time", "number", "Trapezoidal: each ramp a jerk-limited S-curve whose acceleration rises "
        "and falls at constant jerk for this time and holds between, in (0, ramp / 2]; without it the "
        "ramp's speed is the quintic smoothstep.", "s", Computed("optional, type trapezoidal")),
), "A `reference_model` mapping: smooths the set-point steps of a `schedule`.")

ATTITUDE_SET_POINT = Schema("Attitude set-point", (
    SET_POINT_TIME,
    Key("rpy", "numbers", "Roll, pitch, yaw (ZYX) of the desired attitude in NED.", "rad",
        Computed("exactly one of rpy / quaternion / initial"), size="3"),
    Key("quaternion", "numbers", "[eta, eps1, eps2, eps3], scalar first (normalised).", "",
        Computed("exactly one of rpy / quaternion / initial"), size="4"),
    Key("initial", "boolean", "`true`: the attitude at t = 0.", "",
        Computed("exactly one of rpy / quaternion / initial")),
), "An entry of an attitude reference's `schedule`.")


def vector_reference_keys(what: str, meaning: str, unit: str, size: str, default: str) -> tuple[Key, ...]:
    """The keys of a vector reference (``target`` or ``initial``, or ``reference_model`` +
    ``schedule``), read by :func:`read_vector_reference`, for the reference of ``what`` (it
    titles the schedule entries' table); ``default`` says what holds when none is given."""
    entry = Schema(f"Set-point of {what}", (
        SET_POINT_TIME,
        Key("target", "numbers", f"{meaning}.", unit, Computed("one of target / initial"), size=size),
        Key("initial", "boolean", "`true`: the value at t = 0 (hold the start).", "",
            Computed("one of target / initial")),
    ), "An entry of its `schedule`.")
    return (
        Key("target", "numbers", f"{meaning}: a constant set-point.", unit, Computed(default), size=size),
        Key("initial", "boolean", f"{meaning}: `true` holds the value at t = 0 (not with `target`).", "",
            Computed(default)),
        Key("schedule", "list", f"{meaning}: set-points over time (not with `target`).", "",
            Computed(default), schema=entry),
        Key("reference_model", "mapping", "Filters the `schedule`'s steps; none: the reference steps.",
            "", Computed("none"), schema=REFERENCE_MODEL),
    )


def attitude_reference_keys(meaning: str, default: str) -> tuple[Key, ...]:
    """The keys of an attitude reference (one of ``rpy`` / ``quaternion`` / ``initial``, or
    ``reference_model`` + ``schedule``), read by :func:`read_quaternion_reference`."""
    either = Computed(default)
    return (
        Key("rpy", "numbers", f"{meaning}: a constant attitude, roll, pitch, yaw (ZYX) in NED.", "rad",
            either, size="3"),
        Key("quaternion", "numbers", f"{meaning}: a constant attitude [eta, eps1, eps2, eps3], scalar "
            "first (normalised).", "", either, size="4"),
        Key("initial", "boolean", f"{meaning}: `true` holds the attitude at t = 0.", "", either),
        Key("schedule", "list", f"{meaning}: set-points over time (not with a constant one).", "",
            either, schema=ATTITUDE_SET_POINT),
        Key("reference_model", "mapping", "Filters the `schedule`'s steps; none: the reference steps.",
            "", Computed("none"), schema=REFERENCE_MODEL),
    )


# compiled codes of the models (VectorReference.mode, QuaternionReference.mode)
NO_MODEL, THIRD_ORDER, MINIMUM_JERK, TRAPEZOIDAL = 0, 1, 2, 3
MODES = {"third_order": THIRD_ORDER, "minimum_jerk": MINIMUM_JERK, "trapezoidal": TRAPEZOIDAL}


@dataclass(frozen=True)
class ReferenceModelParams:
    natural_frequency: float = 0.0  # omega [rad/s] (third order)
    damping: float = 1.0  # zeta [-] (third order)
    kind: str = "third_order"  # or "minimum_jerk", "trapezoidal"
    duration: float = 0.0  # T [s] (minimum jerk, trapezoidal)
    ramp: float = 0.0  # T_r [s] (trapezoidal)
    jerk_time: float = 0.0  # T_j [s] (trapezoidal; 0: the smoothstep ramp)

    @property
    def mode(self) -> int:
        return MODES[self.kind]


class Schedule:
    """Piecewise-constant set-points: ``update(t)`` copies the entry valid at t into ``out``."""

    def __init__(self, times: list[float], values: list[np.ndarray], out: np.ndarray) -> None:
        self.times, self.values, self.out = list(times), [np.asarray(v, float) for v in values], out
        self.i = -1
        self.next_t = self.times[0]

    def update(self, t: float) -> None:
        # the last entry with time <= t (entries are sorted)
        if t + 1e-12 < self.next_t:
            return
        while self.i + 1 < len(self.times) and self.times[self.i + 1] <= t + 1e-12:
            self.i += 1
        self.out[:] = self.values[self.i]
        self.next_t = self.times[self.i + 1] if self.i + 1 < len(self.times) else np.inf

    @property
    def events(self) -> list[float]:
        """Times of the set-point changes after t = 0."""
        return [t for t in self.times if t > 0]


@struct
@dataclass(frozen=True)
class VectorReference:
    """Reference model state of a vector: x_d = ``out``, x_d_dot = ``xd``.

    ``out`` is ``x`` when filtered, else ``setpoint`` itself (then ``xd`` stays zero).
    Minimum jerk: ``goal`` is the set-point the running polynomial ends at, ``coef`` its
    coefficients per component (in the time since the change, ``elapsed``).
    """

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    setpoint: np.ndarray
    out: np.ndarray
    omega: float
    zeta: float
    filtered: bool
    mode: int
    duration: float
    elapsed: np.ndarray  # (1,) [s]
    goal: np.ndarray
    coef: np.ndarray  # (n, 6)
    ramp: float
    jerk_time: float  # trapezoidal: T_j of the S-curve ramps (0: smoothstep ramps)
    origin: np.ndarray  # (n,) trapezoidal: the value the running transfers start from
    amps: np.ndarray  # (STEPS_AT_ONCE, n): their steps
    since: np.ndarray  # (STEPS_AT_ONCE,): time since each began [s] (inf: free)
    schedule: Schedule | None = python_field(default=None)

    @classmethod
    def build(cls, times: list[float], values: list[np.ndarray],
              params: ReferenceModelParams | None) -> VectorReference:
        """Starting at rest at the first set-point."""
        x0 = np.array(values[0], dtype=float)
        setpoint = x0.copy()
        x = x0.copy()
        p = params or ReferenceModelParams()
        coef = np.zeros((x0.size, 6))
        coef[:, 0] = x0
        return cls(x, np.zeros_like(x), np.zeros_like(x), setpoint, x if params else setpoint,
                   float(p.natural_frequency), float(p.damping), params is not None,
                   p.mode if params else NO_MODEL, float(p.duration), np.full(1, np.inf), x0.copy(), coef,
                   float(p.ramp), float(p.jerk_time), x0.copy(), np.zeros((STEPS_AT_ONCE, x0.size)),
                   np.full(STEPS_AT_ONCE, np.inf), Schedule(times, values, setpoint))

    @classmethod
    def constant(cls, value: np.ndarray) -> VectorReference:
        return cls.build([0.0], [value], None)

    def step(self, dt: float) -> None:
        """One step of the model (the loop's compiled step)."""
        vector_reference_step(self.ref, float(dt))


@struct
@dataclass(frozen=True)
class QuaternionReference:
    """Attitude reference model state: q_d = ``out`` (scalar first), omega_d = ``omega`` in the
    desired frame [rad/s]; ``out`` is ``q`` when filtered, else ``setpoint``. Minimum jerk:
    the polynomial's rotation vector e (``coef``, per axis) is relative to ``q0``, the attitude
    at the change; ``goal`` is the set-point it ends at."""

    q: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    setpoint: np.ndarray
    out: np.ndarray
    w: float
    zeta: float
    filtered: bool
    mode: int
    duration: float
    elapsed: np.ndarray  # (1,) [s]
    goal: np.ndarray  # (4,)
    q0: np.ndarray  # (4,)
    coef: np.ndarray  # (3, 6)
    schedule: Schedule | None = python_field(default=None)

    @classmethod
    def build(cls, times: list[float], values: list[np.ndarray],
              params: ReferenceModelParams | None) -> QuaternionReference:
        values = [np.array(normalize_quat(v), dtype=float) for v in values]
        q0 = values[0]
        setpoint = q0.copy()
        q = q0.copy()
        p = params or ReferenceModelParams()
        return cls(q, np.zeros(3), np.zeros(3), setpoint, q if params else setpoint,
                   float(p.natural_frequency), float(p.damping), params is not None,
                   p.mode if params else NO_MODEL, float(p.duration), np.full(1, np.inf), q0.copy(),
                   q0.copy(), np.zeros((3, 6)), Schedule(times, values, setpoint))

    def step(self, dt: float) -> None:
        """One step of the model (the loop's compiled step)."""
        quaternion_reference_step(self.ref, float(dt))


@njit(cache=True, fastmath=False)
def quintic_coefficients(x0, v0, a0, x1, T, c):  # pragma: no cover - compiled
    """c[0..5] of x(s) = sum c_k s^k from (x0, v0, a0) at s = 0 to (x1, 0, 0) at s = T."""
    d = x1 - x0
    c[0], c[1], c[2] = x0, v0, 0.5 * a0
    c[3] = (20.0 * d - 12.0 * v0 * T - 3.0 * a0 * T * T) / (2.0 * T**3)
    c[4] = (-30.0 * d + 16.0 * v0 * T + 3.0 * a0 * T * T) / (2.0 * T**4)
    c[5] = (12.0 * d - 6.0 * v0 * T - a0 * T * T) / (2.0 * T**5)


@njit(cache=True, fastmath=False)
def quintic(c, s):  # pragma: no cover - compiled
    """(x, x_dot, x_ddot) of the polynomial c at s."""
    x = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    xd = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])))
    xdd = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]))
    return x, xd, xdd


@njit(cache=True, fastmath=False)
def _minimum_jerk_vector(r, dt):  # pragma: no cover - compiled
    x, xd, xdd, sp, goal, c, T = r.x, r.xd, r.xdd, r.setpoint, r.goal, r.coef, r.duration
    n = x.shape[0]
    changed = False
    for i in range(n):
        changed = changed or sp[i] != goal[i]
    if changed:  # a new set-point: a polynomial from the present state to rest there
        for i in range(n):
            goal[i] = sp[i]
            quintic_coefficients(x[i], xd[i], xdd[i], sp[i], T, c[i])
        r.elapsed[0] = 0.0
    if r.elapsed[0] >= T:  # at rest on the set-point since the last step
        return
    s = r.elapsed[0] + dt
    r.elapsed[0] = s
    if s >= T - 0.5 * dt:  # (a sum of steps: within half a step of T it has arrived)
        r.elapsed[0] = T
        for i in range(n):
            x[i], xd[i], xdd[i] = goal[i], 0.0, 0.0
        return
    for i in range(n):
        x[i], xd[i], xdd[i] = quintic(c[i], s)


@njit(cache=True, fastmath=False)
def trapezoid(t, T, Tr, Tj):  # pragma: no cover - compiled
    """(x, x_dot, x_ddot) of the unit step profile at t since its start (type trapezoidal);
    ``Tj`` > 0: S-curve ramps with jerk phases of Tj, else smoothstep ramps.
    Oracle: ``oracles.trapezoidal_step`` (tests/test_reference_models.py)."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    V = 1.0 / (T - Tr)
    sign, u = 1.0, t
    if t > T - Tr:  # the slow-down mirrors the speed-up: x(t) = 1 - x(T - t)
        sign, u = -1.0, T - t
    if u < Tr and Tj > 0.0:
        x, v, a = _s_curve_ramp(u, V, Tr, Tj)
    elif u < Tr:
        z = u / Tr
        # speed V S(z), S = 10 z^3 - 15 z^4 + 6 z^5; distance V Tr (2.5 z^4 - 3 z^5 + z^6)
        x = V * Tr * z**4 * (2.5 - 3.0 * z + z * z)
        v = V * z**3 * (10.0 - 15.0 * z + 6.0 * z * z)
        a = V / Tr * 30.0 * z * z * (1.0 - z) ** 2
    else:
        x, v, a = V * (0.5 * Tr + (u - Tr)), V, 0.0
    if sign < 0.0:
        return 1.0 - x, v, -a
    return x, v, a


@njit(cache=True, fastmath=False)
def _s_curve_ramp(u, V, Tr, Tj):  # pragma: no cover - compiled
    """(x, x_dot, x_ddot) at u in [0, Tr) of a speed-up from rest to V in Tr whose acceleration
    rises at constant jerk for Tj, holds at a_p = V / (Tr - Tj), and falls for Tj. The ramp is
    symmetric, v(u) + v(Tr - u) = V, so its last phase mirrors the first and it covers V Tr / 2."""
    ap = V / (Tr - Tj)
    if u < Tj:
        return ap * u**3 / (6.0 * Tj), ap * u * u / (2.0 * Tj), ap * u / Tj
    if u <= Tr - Tj:
        return ap * (0.5 * u * u - 0.5 * Tj * u + Tj * Tj / 6.0), ap * (u - 0.5 * Tj), ap
    w = Tr - u
    return V * (u - 0.5 * Tr) + ap * w**3 / (6.0 * Tj), V - ap * w * w / (2.0 * Tj), ap * w / Tj


@njit(cache=True, fastmath=False)
def _trapezoidal_vector(r, dt):  # pragma: no cover - compiled
    x, xd, xdd, sp, goal, T, Tr, Tj = r.x, r.xd, r.xdd, r.setpoint, r.goal, r.duration, r.ramp, r.jerk_time
    origin, amps, since = r.origin, r.amps, r.since
    n, K = x.shape[0], since.shape[0]
    changed = False
    for i in range(n):
        changed = changed or sp[i] != goal[i]
    if changed:  # the difference starts a transfer of its own, added to the running ones
        k = -1
        for j in range(K):
            if since[j] == np.inf:
                k = j
                break
        if k < 0:  # read_reference_model refuses schedules that would get here
            raise ValueError("trapezoidal reference: more transfers at once than STEPS_AT_ONCE")
        for i in range(n):
            amps[k, i] = sp[i] - goal[i]
            goal[i] = sp[i]
        since[k] = 0.0
    for i in range(n):
        x[i], xd[i], xdd[i] = origin[i], 0.0, 0.0
    for j in range(K):
        if since[j] == np.inf:
            continue
        since[j] += dt
        # the time is a sum of steps: within half a step of T the transfer has ended; it is then
        # folded into the origin (exactly its step) and its slot is free for the next change
        if since[j] >= T - 0.5 * dt:
            for i in range(n):
                origin[i] += amps[j, i]
                x[i] += amps[j, i]
                amps[j, i] = 0.0
            since[j] = np.inf
            continue
        p, v, a = trapezoid(since[j], T, Tr, Tj)
        for i in range(n):
            x[i] += amps[j, i] * p
            xd[i] += amps[j, i] * v
            xdd[i] += amps[j, i] * a


@njit(cache=True, fastmath=False)
def vector_reference_step(r, dt):  # pragma: no cover - compiled
    """One step of the model towards ``r.setpoint`` (nothing if unfiltered): an Euler step of
    the third-order model, or the minimum-jerk polynomial or the trapezoidal profile at the next
    instant. Oracle: ``oracles.VectorModel`` (tests/test_control_references.py)."""
    if not r.filtered:
        return
    if r.mode == MINIMUM_JERK:
        _minimum_jerk_vector(r, dt)
        return
    if r.mode == TRAPEZOIDAL:
        _trapezoidal_vector(r, dt)
        return
    w, z = r.omega, r.zeta
    x, xd, xdd, sp = r.x, r.xd, r.xdd, r.setpoint
    for i in range(x.shape[0]):
        xddd = w**3 * (sp[i] - x[i]) - (2 * z + 1) * w * xdd[i] - (2 * z + 1) * w * w * xd[i]
        x[i] += dt * xd[i]
        xd[i] += dt * xdd[i]
        xdd[i] += dt * xddd


@njit(cache=True, fastmath=False)
def quaternion_reference_step(r, dt):  # pragma: no cover - compiled
    """One Euler step of the attitude model (scalar-first, in place; nothing if unfiltered).

    e = log(q^* (x) q_set) (the shorter way), jerk = w^3 e - (2z+1) w alpha - (2z+1) w^2 omega,
    q <- q (x) exp(omega dt), omega <- omega + alpha dt, alpha <- alpha + jerk dt.
    Oracle: ``oracles.QuaternionModel`` (tests/test_control_references.py).
    """
    if not r.filtered:
        return
    if r.mode == MINIMUM_JERK:
        _minimum_jerk_quaternion(r, dt)
        return
    q, omega, alpha, q_set, w, z = r.q, r.omega, r.alpha, r.setpoint, r.w, r.zeta
    e1, e2, e3, k = _log_scale(q, q_set)
    c = 2.0 * z + 1.0
    j0 = w**3 * k * e1 - c * w * alpha[0] - c * w * w * omega[0]
    j1 = w**3 * k * e2 - c * w * alpha[1] - c * w * w * omega[1]
    j2 = w**3 * k * e3 - c * w * alpha[2] - c * w * w * omega[2]
    # q <- q (x) exp(omega dt): the rotation by the angle |omega| dt about omega (body axes)
    th = np.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2) * dt
    if th > 1e-12:
        s = np.sin(0.5 * th) / (th / dt)
        d0, d1, d2, d3 = np.cos(0.5 * th), s * omega[0], s * omega[1], s * omega[2]
    else:
        d0, d1, d2, d3 = 1.0, 0.5 * dt * omega[0], 0.5 * dt * omega[1], 0.5 * dt * omega[2]
    n0, n1, n2, n3 = qmul(q[0], q[1], q[2], q[3], d0, d1, d2, d3)
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    sgn = 1.0 if (n0 * q[0] + n1 * q[1] + n2 * q[2] + n3 * q[3]) >= 0.0 else -1.0
    q[0], q[1], q[2], q[3] = sgn * n0 / nn, sgn * n1 / nn, sgn * n2 / nn, sgn * n3 / nn
    for i in range(3):
        omega[i] += dt * alpha[i]
    alpha[0] += dt * j0
    alpha[1] += dt * j1
    alpha[2] += dt * j2


@njit(cache=True, fastmath=False)
def _log_scale(q, q_set):  # pragma: no cover - compiled
    """The vector part (e1, e2, e3) of q^* (x) q_set (the shorter way) and the factor k that
    makes k (e1, e2, e3) its rotation vector log(q^* (x) q_set) [rad]."""
    e0, e1, e2, e3 = qmul(q[0], -q[1], -q[2], -q[3], q_set[0], q_set[1], q_set[2], q_set[3])
    if e0 < 0.0:
        e0, e1, e2, e3 = -e0, -e1, -e2, -e3
    vn = np.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
    if vn > 1e-12:
        k = 2.0 * np.arctan2(vn, e0) / vn
    else:
        k = 2.0 / max(e0, 1e-300)
    return e1, e2, e3, k


@njit(cache=True, fastmath=False)
def _minimum_jerk_quaternion(r, dt):  # pragma: no cover - compiled
    """q_d = q0 (x) exp(e(s)), omega_d = J_r(e) e_dot; alpha is omega_d's change over the step
    (it only starts the next polynomial: at e = 0, d(omega)/dt = e_ddot)."""
    q, omega, alpha, q_set, goal = r.q, r.omega, r.alpha, r.setpoint, r.goal
    q0, c, T = r.q0, r.coef, r.duration
    if q_set[0] != goal[0] or q_set[1] != goal[1] or q_set[2] != goal[2] or q_set[3] != goal[3]:
        e1, e2, e3, k = _log_scale(q, q_set)
        e = (k * e1, k * e2, k * e3)
        for i in range(4):
            goal[i] = q_set[i]
            q0[i] = q[i]
        for i in range(3):
            quintic_coefficients(0.0, omega[i], alpha[i], e[i], T, c[i])
        r.elapsed[0] = 0.0
    if r.elapsed[0] >= T:  # at rest on the set-point since the last step
        return
    s = r.elapsed[0] + dt
    if s >= T - 0.5 * dt:  # (a sum of steps: within half a step of T it has arrived)
        s = T
    r.elapsed[0] = s
    x0, v0, _ = quintic(c[0], s)
    x1, v1, _ = quintic(c[1], s)
    x2, v2, _ = quintic(c[2], s)
    th = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if th > 1e-9:  # J_r(e) v = v - (1 - cos th)/th^2 e x v + (th - sin th)/th^3 e x (e x v)
        a, b = (1.0 - np.cos(th)) / (th * th), (th - np.sin(th)) / th**3
        sh = np.sin(0.5 * th) / th
        d0, d1, d2, d3 = np.cos(0.5 * th), sh * x0, sh * x1, sh * x2
    else:
        a, b = 0.5, 1.0 / 6.0
        d0, d1, d2, d3 = 1.0, 0.5 * x0, 0.5 * x1, 0.5 * x2
    cx0, cx1, cx2 = x1 * v2 - x2 * v1, x2 * v0 - x0 * v2, x0 * v1 - x1 * v0
    cc0, cc1, cc2 = x1 * cx2 - x2 * cx1, x2 * cx0 - x0 * cx2, x0 * cx1 - x1 * cx0
    w0, w1, w2 = v0 - a * cx0 + b * cc0, v1 - a * cx1 + b * cc1, v2 - a * cx2 + b * cc2
    alpha[0], alpha[1], alpha[2] = (w0 - omega[0]) / dt, (w1 - omega[1]) / dt, (w2 - omega[2]) / dt
    omega[0], omega[1], omega[2] = w0, w1, w2
    n0, n1, n2, n3 = qmul(q0[0], q0[1], q0[2], q0[3], d0, d1, d2, d3)
    nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    q[0], q[1], q[2], q[3] = n0 / nn, n1 / nn, n2 / nn, n3 / nn
    if s >= T:  # at rest on the set-point (exactly: the polynomial's end is e = log(q0^* q_set))
        sign = 1.0 if (q[0] * goal[0] + q[1] * goal[1] + q[2] * goal[2] + q[3] * goal[3]) >= 0.0 else -1.0
        for i in range(4):
            q[i] = sign * goal[i]
        for i in range(3):
            omega[i], alpha[i] = 0.0, 0.0


# -- YAML ------------------------------------------------------------------------------------------
def read_reference_model(sec: Section, key: str = "reference_model") -> ReferenceModelParams:
    s = sec.section(key)
    kind = s.string("type", "third_order")
    if kind not in MODEL_TYPES:
        raise s.fail("type", f"expected one of {', '.join(MODEL_TYPES)}, found '{kind}'")
    if kind in ("minimum_jerk", "trapezoidal"):
        for other in ("natural_frequency", "damping"):
            if other in s:
                raise s.fail(other, f"is a parameter of type third_order; {kind} takes 'duration'"
                             + (" and 'ramp'" if kind == "trapezoidal" else ""))
        for other in ("ramp", "jerk_time"):
            if kind == "minimum_jerk" and other in s:
                raise s.fail(other, "is a parameter of type trapezoidal; minimum_jerk takes 'duration'")
        T = s.number("duration", min=0.0, strict_min=True)
        ramp = jerk = 0.0
        if kind == "trapezoidal":
            ramp = s.number("ramp", min=0.0, strict_min=True)
            if ramp > 0.5 * T:
                raise s.fail("ramp", f"expected at most duration / 2 = {0.5 * T:g} s, found {ramp:g}")
            if "jerk_time" in s:
                jerk = s.number("jerk_time", min=0.0, strict_min=True)
                if jerk > 0.5 * ramp:
                    raise s.fail("jerk_time", f"expected at most ramp / 2 = {0.5 * ramp:g} s, found {jerk:g}")
        p = ReferenceModelParams(kind=kind, duration=T, ramp=ramp, jerk_time=jerk)
    else:
        for other in ("duration", "ramp", "jerk_time"):
            if other in s:
                raise s.fail(other, "is a parameter of type minimum_jerk or trapezoidal; third_order "
                             "takes 'natural_frequency' and 'damping'")
        p = ReferenceModelParams(s.number("natural_frequency", min=0.0, strict_min=True),
                                 s.number("damping", 1.0, min=0.0, strict_min=True))
    s.finish()
    return p


def check_overlaps(sec: Section, times: list[float], values: list[np.ndarray],
                   params: ReferenceModelParams | None) -> None:
    """A trapezoidal model runs at most STEPS_AT_ONCE transfers at once: refuse a schedule whose
    set-point changes come closer together than that allows."""
    if params is None or params.kind != "trapezoidal":
        return
    changes = [t for k, t in enumerate(times) if k and not np.array_equal(values[k], values[k - 1])]
    for k, t in enumerate(changes):
        # a transfer that began duration ago has ended (its slot is free by the step before)
        running = [c for c in changes[:k + 1] if c > t - params.duration]
        if len(running) > STEPS_AT_ONCE:
            raise sec.fail("schedule", f"the set-point changes at {', '.join(f'{c:g}' for c in running)} s "
                           f"would run {len(running)} trapezoidal transfers at once (at most "
                           f"{STEPS_AT_ONCE}); space them by more than duration / {STEPS_AT_ONCE} = "
                           f"{params.duration / STEPS_AT_ONCE:g} s")


def schedule_entries(sec: Section, key: str = "schedule") -> list[Section]:
    """The entries of a schedule, with times checked: the first at t = 0, strictly increasing."""
    out, last = [], None
    for i, s in enumerate(sec.items(key)):
        t = s.number("t")
        if t < 0:
            raise s.fail("t", f"schedule times must be >= 0, found {t}")
        if last is not None and t <= last:
            raise s.fail("t", f"schedule times must be strictly increasing, found {t} after {last}")
        if i == 0 and t != 0.0:
            raise s.fail("t", f"the first set-point must be at t = 0, found {t}")
        last = t
        out.append(s)
    if not out:
        raise sec.fail(key, "expected at least one set-point")
    return out


def _initial(s: Section, value_keys: tuple[str, ...] = ("target",)) -> bool:
    if "initial" not in s:
        return False
    if not s.boolean("initial"):
        raise s.fail("initial", "only 'initial: true' is meaningful")
    given = [k for k in value_keys if k in s]
    if given:
        raise s.fail("initial", f"give either 'initial: true' or '{given[0]}', not both")
    return True


def read_vector_reference(sec: Section, dim: int, initial: np.ndarray, angles: bool, what: str,
                          default: np.ndarray | None = None) -> VectorReference:
    """A vector reference from ``target`` or ``initial: true`` (constant: the value
    ``initial``), or ``reference_model`` + ``schedule`` (entries ``target`` or ``initial: true``);
    none of them: ``default`` (None: hold ``initial``). ``angles``: the value is in radians, and
    ``target_deg`` gives it in degrees."""
    def value(s: Section) -> np.ndarray:
        if not angles and "target_deg" in s.data:
            raise s.fail("target_deg", f"{what} is not an angle: give 'target' [SI units]")
        if _initial(s):
            return np.array(initial, dtype=float)
        return s.vector("target", dim)

    if not angles and "target_deg" in sec.data:
        raise sec.fail("target_deg", f"{what} is not an angle: give 'target' [SI units]")
    given = [k for k in ("target", "initial", "schedule") if k in sec]
    if len(given) > 1:
        raise sec.fail(given[0], f"give one of 'target', 'initial' or 'schedule', not both '{given[0]}' "
                       f"and '{given[1]}'")
    if "schedule" in sec:
        params = read_reference_model(sec) if "reference_model" in sec else None
        times, values = [], []
        for s in schedule_entries(sec):
            times.append(s.number("t"))
            values.append(value(s))
            s.finish()
        check_overlaps(sec, times, values, params)
        return VectorReference.build(times, values, params)
    if "reference_model" in sec:
        raise sec.fail("reference_model", "a reference model filters a 'schedule'; none given")
    if given:  # target, or initial: true (hold the value at t = 0)
        return VectorReference.constant(value(sec))
    return VectorReference.constant(np.array(initial if default is None else default, dtype=float))


def read_quaternion(s: Section, what: str, initial: np.ndarray) -> np.ndarray:
    """An attitude from exactly one of ``rpy`` / ``rpy_deg`` / ``quaternion`` / ``initial``."""
    forms = [k for k in ("rpy", "quaternion", "initial") if k in s]
    if len(forms) != 1:
        given = " and ".join(f"'{k if k in s.data else k + '_deg'}'" for k in forms) if forms else "none"
        raise s.fail("", f"give exactly one of 'rpy_deg', 'rpy', 'quaternion' or 'initial' for {what} "
                     f"(given: {given})")
    if forms[0] == "initial":
        _initial(s, ())
        return np.array(initial, dtype=float)
    if forms[0] == "rpy":
        return rpy_to_quat(s.vector("rpy", 3))
    q = s.vector("quaternion", 4)
    try:
        return normalize_quat(q, what)
    except StateError:
        raise s.fail("quaternion", f"a zero quaternion cannot be a set-point ({q.tolist()}); "
                     "give [eta, eps1, eps2, eps3] with non-zero norm") from None


def read_quaternion_reference(sec: Section, initial: np.ndarray, what: str) -> QuaternionReference:
    """An attitude reference: ``rpy_deg`` / ``rpy`` / ``quaternion`` (constant) or
    ``reference_model`` + ``schedule``; nothing: hold ``initial``."""
    constant = [k for k in ("rpy", "quaternion", "initial") if k in sec]
    if "schedule" in sec and constant:
        raise sec.fail(constant[0], f"give either a constant attitude ('{constant[0]}') or 'schedule', "
                       "not both")
    if "schedule" in sec:
        params = read_reference_model(sec) if "reference_model" in sec else None
        if params is not None and params.kind == "trapezoidal":
            raise sec.fail("reference_model.type", "trapezoidal is for vector references; an attitude "
                           "takes third_order or minimum_jerk")
        times, values = [], []
        for s in schedule_entries(sec):
            times.append(s.number("t"))
            values.append(read_quaternion(s, what, initial))
            s.finish()
        return QuaternionReference.build(times, values, params)
    if "reference_model" in sec:
        raise sec.fail("reference_model", "a reference model filters a 'schedule'; none given")
    if any(k in sec for k in ("rpy", "quaternion", "initial")):
        return QuaternionReference.build([0.0], [read_quaternion(sec, what, initial)], None)
    return QuaternionReference.build([0.0], [np.array(initial, dtype=float)], None)


def read_pose_reference(sec: Section, position: np.ndarray, attitude: np.ndarray,
                        what: str) -> tuple[VectorReference, QuaternionReference]:
    """A pose reference from the ``position`` and ``orientation`` sections of ``sec`` (each
    optional: hold ``position`` / ``attitude``, the values at t = 0), for ``what`` (a name for
    the messages: "an end-effector", "the object")."""
    ps = sec.section("position", {})
    p = read_vector_reference(ps, 3, position, False, f"{what} position")
    ps.finish()
    os_ = sec.section("orientation", {})
    q = read_quaternion_reference(os_, attitude, f"{what} attitude")
    os_.finish()
    return p, q


__all__ = ["QuaternionReference", "ReferenceModelParams", "Schedule", "VectorReference", "check_overlaps",
           "quaternion_reference_step", "read_pose_reference", "read_quaternion", "read_quaternion_reference",
           "read_reference_model", "read_vector_reference", "schedule_entries", "vector_reference_step"]
