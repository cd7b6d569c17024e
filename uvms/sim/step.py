"""The closed-loop step: every stage of every robot, composed in one compiled call.

The loop of :mod:`uvms.sim.simulation` calls :func:`mission_steps`, which makes as many steps
as it can before Python has work to do (a set-point change, a progress report, a Python plugin:
then one step). Each step is for all robots together: the cooperation
schemes' references (eq. 3-9), the log row of the mission, then for each robot
:func:`robot_step`,

    sense: end-effector Jacobian, every task's rows of J and c (eq. 13-24), on the kinematics
           the controllers see (the true ones, or with measurement noise: uvms.sim.sensing)
    plan: weights W and task priority (eq. 25) -> zeta_d; tracking errors xi_tilde (eq. 30)
    control: the robot's dynamic controller (AGSTA eq. 26-34, PID, ...) -> tau_c
    actuate: B(theta), allocation -> u_cmd, u (saturated), tau = B u
    conclude: log row; M, h (eq. 2) -> zeta_dot; explicit Euler on the manifold (eq. 1);
              xi_d <- xi_d (+) zeta_d dt; the tasks' reference models; placements at the new state

and finally the schemes' reference models. The placements at the end feed the next step's
cooperation schemes (which need every end effector before any robot's control).

Every stage is a compiled function of the component structs it needs; a robot with a Python
task or controller runs the same stages one call at a time from Python with its Python parts
in between (:func:`staged_step`), so there is one implementation of each stage. Tasks,
controllers and schemes are reached through their registered compiled functions
(:func:`uvms.compiled.generic`): the step names none of them.

Why one call: at 1 kHz a robot-step has a budget of a few microseconds per stage, and each
Python call of a compiled function costs about a microsecond before it does any work; a turn of
Python's own loop around it costs about as much again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import literal_unroll

from ..compiled import generic, njit, struct
from ..control.allocation import allocate_step
from ..control.controllers.base import advance_reference, control, tracking_errors
from ..control.cooperation.base import advance as scheme_advance
from ..control.cooperation.base import references
from ..control.priority import solve
from ..control.tasks.base import advance, fill
from ..model.actuators import thrust_matrix
from ..model.closed_chain import Grasps, constrain
from ..model.dynamics import acceleration
from ..model.kinematics import ee_jacobian, update
from ..model.water import Water, water_at
from .integrate import euler_step
from .log import record
from .sensing import measure

# robot_step modes
CONTROL_ONLY, CONTROL_AND_ACCELERATION, EULER_STEP = 0, 1, 2
# status codes of a robot's step (0: fine)
NON_FINITE, LINEAR_SPEED, ANGULAR_SPEED = 1, 2, 3
MAX_LINEAR_SPEED = 50.0  # [m/s] beyond this it is not physics but a diverging simulation
MAX_ANGULAR_SPEED = 100.0  # [rad/s] base and joints


@struct
@dataclass(frozen=True)
class Team:
    """The mission-level part of a step: the water every plant feels, the compiled cooperation
    schemes, the mission's log channels (time, current, the schemes' signals) and the carried
    object (:class:`Carried`, or :class:`NoObject`); ``clock[0]`` is the time of the step (and of
    the row being logged)."""

    water: Water
    schemes: tuple
    log: object
    clock: np.ndarray
    carried: object


@struct
@dataclass(frozen=True)
class Carried:
    """An object held by robots (:mod:`uvms.model.closed_chain`), its log channels (pose,
    grasp wrenches, violations, internal forces) and ``diag[0]``, the offending value when its
    state diverges."""

    grasps: Grasps
    log: object
    diag: np.ndarray


@struct
@dataclass(frozen=True)
class NoObject:
    """Stands in for the carried object of a mission without one."""

    unused: int = 0


# couple(carried, dt, row, mode): the closed-chain accelerations, the object's log row and (mode
# EULER_STEP) its step; returns its status
couple = generic("couple", 4)
# held(carried): whether robots hold an object (their Euler step then follows couple)
held = generic("held", 1)


@struct
@dataclass(frozen=True)
class MissionLoop:
    """Everything a step of :func:`mission_steps` advances: the team and every compiled robot."""

    team: Team
    robots: tuple


# -- stages ------------------------------------------------------------------------------------
# The stages that only compose others are inlined into their caller (numba IR, ``inline="always"``):
# every separately compiled function re-optimizes and re-emits the machine code of all it calls,
# so each such layer costs the first run's compile a pass over the whole step (docs/performance.md,
# "The first run"). Stages with ``literal_unroll`` cannot be inlined by numba.
@njit(cache=True, fastmath=False)
def sense(r):  # pragma: no cover - compiled
    """The end-effector Jacobian (from the placements), then every compiled task's rows, on
    the kinematics the controllers see (:mod:`uvms.sim.sensing`)."""
    kin, st = r.sensed, r.stack
    ee_jacobian(kin)
    k = 0
    for t in literal_unroll(r.tasks):
        r0, d = r.rows[k, 0], r.rows[k, 1]
        fill(t, kin, st.J[r0:r0 + d], st.c[r0:r0 + d])
        k += 1


@njit(cache=True, fastmath=False, inline="always")
def plan(stack, sig):  # pragma: no cover - compiled
    """zeta_d of eq. (25) and the tracking errors of eq. (30)."""
    solve(stack, sig.q)
    tracking_errors(sig)


@njit(cache=True, fastmath=False, inline="always")
def actuate(plant, sensed, alloc, sig):  # pragma: no cover - compiled
    """B(theta) at the sensed placements (unless B = I), then u_cmd, u and tau = B u."""
    if not alloc.identity:
        thrust_matrix(plant.act, sensed)
    allocate_step(alloc, plant.act.B, sig.tau_c, plant.act.limits)


@njit(cache=True, fastmath=False, inline="always")
def applied_forces(plant, alloc):  # pragma: no cover - compiled
    """tau = B(theta) u with the true B, after an allocation on a sensed B (noise only)."""
    thrust_matrix(plant.act, plant.kin)
    B, u, tau = plant.act.B, alloc.u, alloc.tau
    for i in range(tau.shape[0]):
        s = 0.0
        for j in range(u.shape[0]):
            s += B[i, j] * u[j]
        tau[i] = s


@njit(cache=True, fastmath=False, inline="always")
def robot_control(r, dt):  # pragma: no cover - compiled
    """Every stage up to the applied generalized forces tau."""
    sense(r)
    plan(r.stack, r.signals)
    control(r.controller, r.signals, dt)
    actuate(r.plant, r.sensed, r.alloc, r.signals)


@njit(cache=True, fastmath=False)
def control_stage(r, dt):  # pragma: no cover - compiled
    """The robot's compiled controller alone (the staged path)."""
    control(r.controller, r.signals, dt)


@njit(cache=True, fastmath=False, inline="always")
def state_status(q, v, diag):  # pragma: no cover - compiled
    """0 if (q, v) is physical, else a status code with the offending value in diag[0]."""
    s = 0.0
    for x in q:
        s += x
    for x in v:
        s += x
    if not np.isfinite(s):
        return NON_FINITE
    lin = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if lin > MAX_LINEAR_SPEED:
        diag[0] = lin
        return LINEAR_SPEED
    ang = 0.0
    for i in range(3, v.shape[0]):
        ang = max(ang, abs(v[i]))
    if ang > MAX_ANGULAR_SPEED:
        diag[0] = ang
        return ANGULAR_SPEED
    return 0


@njit(cache=True, fastmath=False)
def finish_step(r, dt):  # pragma: no cover - compiled
    """After (q, v) moved by dt: xi_d, the tasks' reference models, the status check and the
    placements at the new state; returns the status."""
    advance_reference(r.signals, dt)
    for t in literal_unroll(r.tasks):
        advance(t, dt)
    kin = r.plant.kin
    status = state_status(kin.q, kin.v, r.diag)
    if status == 0:
        update(kin)
        if r.sensor.active:
            measure(r.sensor, kin, r.sensed)
    return status


@njit(cache=True, fastmath=False, inline="always")
def conclude(r, dt, row, mode):  # pragma: no cover - compiled
    """The log row, then (mode) zeta_dot and the Euler step; returns the status code.

    Modes: CONTROL_ONLY (the last instant: log only), CONTROL_AND_ACCELERATION (zeta_dot into
    ``plant.acc`` for an integrator outside), EULER_STEP (the whole step)."""
    plant = r.plant
    if r.sensor.active and not r.alloc.identity:
        applied_forces(plant, r.alloc)
    if row >= 0:
        record(r.log, row)
    if mode == CONTROL_ONLY:
        return 0
    acceleration(plant, r.alloc.tau)
    if mode == CONTROL_AND_ACCELERATION:
        return 0
    euler_step(plant.kin.q, plant.kin.v, plant.acc, dt)
    return finish_step(r, dt)


@njit(cache=True, fastmath=False, inline="always")
def robot_step(r, dt, row, mode):  # pragma: no cover - compiled
    """One closed-loop step of one robot at (q, v); see the module doc.

    Args:
        dt: step [s].
        row: log row to write, or -1.
        mode: CONTROL_ONLY, CONTROL_AND_ACCELERATION or EULER_STEP (see :func:`conclude`).

    Returns:
        0, or the status code of a diverging state.
    """
    robot_control(r, dt)
    return conclude(r, dt, row, mode)


@njit(cache=True, fastmath=False)
def team_references(team, row):  # pragma: no cover - compiled
    """The current at this step's time, every compiled scheme's references, then the mission's
    log row (if ``row`` >= 0)."""
    water_at(team.water, team.clock[0])
    for s in literal_unroll(team.schemes):
        references(s)
    if row >= 0:
        record(team.log, row)


@njit(cache=True, fastmath=False)
def team_advance(team, dt):  # pragma: no cover - compiled
    for s in literal_unroll(team.schemes):
        scheme_advance(s, dt)


@njit(cache=True, fastmath=False)
def mission_steps(ms, dt, k_end, log_every, mode, at):  # pragma: no cover - compiled
    """Steps k = at[0], ..., k_end - 1 of the team and every compiled robot, step j at t = j dt
    (the team's clock), each logging row n = at[1], n + 1, ... if j is a multiple of
    ``log_every``; it stops after a step in which a state diverged.

    In a step every robot steps even after one diverged, so that all of them log this instant.
    With a carried object, every robot first computes its unconstrained zeta_dot, the
    closed-chain solve corrects them (:func:`uvms.model.closed_chain.constrain`), and then each
    one steps. The step is written out here rather than called: a separately compiled step
    function would cost the first run's compile one more pass over everything (see the stages'
    note above).

    ``at`` (int64, 2): the next step and the next log row, updated after every step, so that
    Python knows how far the call got even when a signal interrupts it before the return value
    is read.

    Returns:
        -1, or, for the last step, 16 * j + status for the first robot j whose new state
        diverged (j = the number of robots: the object).
    """
    team = ms.team
    clock = team.clock
    k, n = at[0], at[1]
    while k < k_end:
        clock[0] = k * dt
        row = n if k % log_every == 0 else -1
        team_references(team, row)
        coupled = held(team.carried)
        inner = CONTROL_AND_ACCELERATION if coupled else mode
        failed = -1
        j = 0
        for r in literal_unroll(ms.robots):
            code = robot_step(r, dt, row, inner)
            if code != 0 and failed < 0:
                failed = 16 * j + code
            j += 1
        if coupled:
            code = couple(team.carried, dt, row, mode)
            if code != 0 and failed < 0:
                failed = 16 * j + code
            if mode == EULER_STEP:
                j = 0
                for r in literal_unroll(ms.robots):
                    kin = r.plant.kin
                    euler_step(kin.q, kin.v, r.plant.acc, dt)
                    code = finish_step(r, dt)
                    if code != 0 and failed < 0:
                        failed = 16 * j + code
                    j += 1
        if mode != CONTROL_ONLY:
            team_advance(team, dt)
        k += 1
        if row >= 0:
            n += 1
        at[0], at[1] = k, n
        if failed >= 0:
            return failed
    return -1


def staged_step(sr, dt: float, row: int, mode: int) -> int:
    """:func:`robot_step` of a :class:`~uvms.sim.robot.SimRobot` with Python parts: the same
    compiled stages, one call each, with the Python tasks and controller in between."""
    r, signals = sr.loop.ref, sr.signals.ref
    sense(r)
    sr.stack.fill(sr.sensed, python_only=True)
    plan(sr.stack.ref, signals)
    if sr.controller.compiled:
        control_stage(r, dt)
    else:
        sr.controller.control(sr.signals, dt)
    actuate(sr.plant.ref, sr.sensed.ref, sr.alloc.ref, signals)
    status = conclude(r, dt, row, mode)
    if mode == EULER_STEP and status == 0:
        for t in sr.tasks:
            if not t.compiled:
                t.step(dt)
    return status


@struct
@dataclass(frozen=True)
class NoScheme:
    """Stands in for the compiled schemes of a mission without any (a tuple cannot be empty)."""

    unused: int = 0


@njit(cache=True, fastmath=False)
def _no_references(s):  # pragma: no cover - compiled
    pass


@njit(cache=True, fastmath=False)
def _no_advance(s, dt):  # pragma: no cover - compiled
    pass


references.register(NoScheme, _no_references)
scheme_advance.register(NoScheme, _no_advance)


@njit(cache=True, fastmath=False)
def _carry(c, dt, row, mode):  # pragma: no cover - compiled
    constrain(c.grasps, dt)
    if row >= 0:
        record(c.log, row)
    if mode == CONTROL_ONLY:
        return 0
    obj = c.grasps.obj
    kin = obj.kin
    euler_step(kin.q, kin.v, obj.acc, dt)
    status = state_status(kin.q, kin.v, c.diag)
    if status == 0:
        update(kin)
    return status


@njit(cache=True, fastmath=False)
def _no_carry(c, dt, row, mode):  # pragma: no cover - compiled
    return 0


@njit(cache=True, fastmath=False)
def _held(c):  # pragma: no cover - compiled
    return True


@njit(cache=True, fastmath=False)
def _not_held(c):  # pragma: no cover - compiled
    return False


couple.register(Carried, _carry)
couple.register(NoObject, _no_carry)
held.register(Carried, _held)
held.register(NoObject, _not_held)
