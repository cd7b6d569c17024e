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

YAML (in a task entry, or its ``position`` / ``orientation`` section)::

    target: [..]                        # a constant set-point, or:
    reference_model: {natural_frequency: 0.2, damping: 1.0}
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

REFERENCE_MODEL = Schema("Reference model", (
    Key("natural_frequency", "number", "omega of the third-order reference model (section 6.2; Fossen "
        "2011, sec. 12.1.1), > 0.", "rad/s"),
    Key("damping", "number", "zeta of its mass-spring-damper part, > 0.", "", 1.0),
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


@dataclass(frozen=True)
class ReferenceModelParams:
    natural_frequency: float  # omega [rad/s]
    damping: float = 1.0  # zeta [-]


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
    """

    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    setpoint: np.ndarray
    out: np.ndarray
    omega: float
    zeta: float
    filtered: bool
    schedule: Schedule | None = python_field(default=None)

    @classmethod
    def build(cls, times: list[float], values: list[np.ndarray],
              params: ReferenceModelParams | None) -> VectorReference:
        """Starting at rest at the first set-point."""
        x0 = np.array(values[0], dtype=float)
        setpoint = x0.copy()
        x = x0.copy()
        p = params or ReferenceModelParams(0.0, 1.0)
        return cls(x, np.zeros_like(x), np.zeros_like(x), setpoint, x if params else setpoint,
                   float(p.natural_frequency), float(p.damping), params is not None,
                   Schedule(times, values, setpoint))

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
    desired frame [rad/s]; ``out`` is ``q`` when filtered, else ``setpoint``."""

    q: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    setpoint: np.ndarray
    out: np.ndarray
    w: float
    zeta: float
    filtered: bool
    schedule: Schedule | None = python_field(default=None)

    @classmethod
    def build(cls, times: list[float], values: list[np.ndarray],
              params: ReferenceModelParams | None) -> QuaternionReference:
        values = [np.array(normalize_quat(v), dtype=float) for v in values]
        q0 = values[0]
        setpoint = q0.copy()
        q = q0.copy()
        p = params or ReferenceModelParams(0.0, 1.0)
        return cls(q, np.zeros(3), np.zeros(3), setpoint, q if params else setpoint,
                   float(p.natural_frequency), float(p.damping), params is not None,
                   Schedule(times, values, setpoint))

    def step(self, dt: float) -> None:
        """One step of the model (the loop's compiled step)."""
        quaternion_reference_step(self.ref, float(dt))


@njit(cache=True, fastmath=False)
def vector_reference_step(r, dt):  # pragma: no cover - compiled
    """One Euler step of the third-order model towards ``r.setpoint`` (nothing if unfiltered)."""
    if not r.filtered:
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
    """
    if not r.filtered:
        return
    q, omega, alpha, q_set, w, z = r.q, r.omega, r.alpha, r.setpoint, r.w, r.zeta
    e0, e1, e2, e3 = qmul(q[0], -q[1], -q[2], -q[3], q_set[0], q_set[1], q_set[2], q_set[3])
    if e0 < 0.0:
        e0, e1, e2, e3 = -e0, -e1, -e2, -e3
    vn = np.sqrt(e1 * e1 + e2 * e2 + e3 * e3)
    if vn > 1e-12:
        k = 2.0 * np.arctan2(vn, e0) / vn
    else:
        k = 2.0 / max(e0, 1e-300)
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


# -- YAML ------------------------------------------------------------------------------------------
def read_reference_model(sec: Section, key: str = "reference_model") -> ReferenceModelParams:
    s = sec.section(key)
    p = ReferenceModelParams(s.number("natural_frequency", min=0.0, strict_min=True),
                             s.number("damping", 1.0, min=0.0, strict_min=True))
    s.finish()
    return p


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
        raise s.fail("", f"give exactly one of 'rpy_deg', 'rpy', 'quaternion' or 'initial' for {what}")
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


__all__ = ["QuaternionReference", "ReferenceModelParams", "Schedule", "VectorReference",
           "quaternion_reference_step", "read_pose_reference", "read_quaternion", "read_quaternion_reference",
           "read_reference_model", "read_vector_reference", "schedule_entries", "vector_reference_step"]
