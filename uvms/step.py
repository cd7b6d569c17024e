"""The closed-loop step of one robot as one compiled call, and the cooperative layer's.

Per step the loop of :mod:`uvms.simulation` makes, for each robot, one Pinocchio pass
(``crba`` in the WORLD convention and ``nonLinearEffects``: M_RB, the joint Jacobians and
nle = C_RB zeta + g, written into ``data`` buffers that the state below holds views of), and for
all robots together one call of :func:`mission_step`, which runs the cooperative layer and then,
for each robot, every stage of :func:`robot_step` on that one kinematics pass:

    end-effector Jacobian -> tasks (eq. 14-24) -> weights and task priority (eq. 25) -> sliding surface
    (eq. 29-31) -> AGSTA (eq. 26-28, 34) -> B(theta), allocation -> log row -> M, h (eq. 2)
    -> zeta_dot -> explicit Euler on the manifold (eq. 1) -> xi_d from zeta_d (eq. 1)
    -> attitude reference model -> placements at the new state.

The placements at the end feed the cooperative layer of the next step (:func:`cooperation_step`,
eq. 3-9, which needs both robots' end effectors before either robot's control). Each stage is the
algebra of the per-stage reference loop (:class:`uvms.simulation.ReferenceRobot`) built from the
same compiled kernels of :mod:`uvms.kernels`; a test runs the paper mission both ways.

Why one call: at 1 kHz a robot-step has a budget of a few tens of microseconds, and each Python
call of a compiled function costs about a microsecond before it does any work. All state lives in
a numba StructRef (:class:`RobotState`) whose arrays are shared with Python, so one argument
carries everything.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.experimental import structref

from . import kernels

# task kinds of the compiled stack (see uvms.tasks: Task.compiled_form)
TASK_END_EFFECTOR, TASK_BASE_ATTITUDE, TASK_JOINT_POSTURE = 1, 2, 3
# joint-limit weight rules
WEIGHT_NONE, WEIGHT_SARKAR, WEIGHT_SMOOTH = 0, 1, 2
# robot_step modes
CONTROL_ONLY, CONTROL_AND_ACCELERATION, EULER_STEP = 0, 1, 2
# status codes of robot_step / finish_step (0: fine)
NON_FINITE, LINEAR_SPEED, ANGULAR_SPEED = 1, 2, 3
MAX_LINEAR_SPEED = 50.0  # [m/s] beyond this it is not physics but a diverging simulation
MAX_ANGULAR_SPEED = 100.0  # [rad/s] base and joints

ROBOT_FIELDS = (
    # kinematic tree (kernels.body_kinematics) and the joints supporting each body
    "fk_parent", "fk_kind", "fk_S", "fk_R0", "fk_p0", "fk_iq", "fk_iv", "support",
    # Pinocchio's data.M, data.nle, data.J (views, refreshed by the Pinocchio pass of each step)
    "M_rb", "nle", "Jw",
    # per-body placements (in the world, in the parent), Jdot zeta and velocities
    "Rw", "pw", "Rl", "pl", "A0", "Vb",
    # end effector: body, placement in it; pose, attitude (sign continuous), Jacobian; base rpy
    "ee_body", "ee_R0", "ee_p0", "ee_pos", "ee_R", "ee_quat", "ee_J", "rpy",
    # hydrodynamics (kernels.hydro_terms) and the current (NED velocity, acceleration)
    "MA", "has_MA", "h_body", "h_X", "h_DL", "h_dq", "up", "h_cb", "s_link", "s_x", "s_cy", "s_cz",
    "vc", "ac",
    # actuators: thrusters, B(theta), limits; allocation damping (eps, lambda_max); B = I flag
    "th_body", "th_wrench", "B", "col0", "limits", "alloc_rule", "B_identity",
    # task stack: per task kind, first row, dimension; per row gain, index, value, rate;
    # end-effector references per task (position, velocity, feedback flag, attitude, rate)
    "t_kind", "t_row0", "t_dim", "r_gain", "r_index", "r_value", "r_rate",
    "t_pos", "t_vel", "t_fb", "t_quat", "t_omega", "ee_task", "coop", "coop_pos", "coop_vel",
    # task-priority solver: stacked J and c, level bounds, W, damping rule (eps, lambda_max, rank_tol)
    "J", "c", "bounds", "w", "tp_rule",
    "w_kind", "w_lower", "w_upper", "w_margin", "w_base", "w_prev",
    # AGSTA (eq. 26-34): gains, states, Lambda of eq. (31)
    "beta", "lam", "eps", "k1_rate", "alpha_m", "z", "k1", "Lambda",
    # attitude reference model: q_d, omega_d, alpha_d, set-point, (omega, zeta)
    "o_q", "o_omega", "o_alpha", "o_set", "o_params",
    # state and signals
    "q", "v", "q_d", "zeta_d", "sigma", "tau_c", "u_cmd", "u", "tau", "acc", "xi_err", "M", "h",
    "diag",
    # scratch of the compiled kernels, so that a step allocates nothing: hydro_terms, the M solve,
    # a 4-vector, task priority, allocation
    "hy_Vr", "hy_F", "hy_Ic", "hy_Vh", "hy_fh", "hy_v12", "M_L", "rhs", "q4",
    "tp_vec", "tp_Qp", "tp_Js", "tp_Q", "tp_L", "tp_A", "al_Bs", "al_L", "al_A", "al_vec",
    # Weyl-tracked s_min bounds (kernels._smin_sq_lower_bound): reference matrices and bounds of
    # the task-priority levels and of the allocation; B's square block form (joint columns, or -1)
    "tp_ref", "tp_sbound", "al_ref", "al_sbound", "al_square",
    # log arrays (one row per logged sample)
    "lg_q", "lg_v", "lg_ee_pos", "lg_ee_pos_d", "lg_ee_quat", "lg_ee_quat_d", "lg_rpy", "lg_tau",
    "lg_u", "lg_u_cmd", "lg_sigma", "lg_k1", "lg_zeta_d",
)

COOP_FIELDS = (
    # on/off, both end effectors (shared with the robots), rho_d model state, K = diag(K_P, K_L),
    # model (omega, zeta), set-points, end-effector references out (rows: robot a, robot b), log
    "active", "p_a", "p_b", "x", "xd", "xdd", "K", "params", "P_set", "L_set", "out_pos", "out_vel",
    "lg_P", "lg_L", "lg_P_d", "lg_L_d", "lg_P_set", "lg_L_set",
)


@structref.register
class RobotStateType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


@structref.register
class CoopStateType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class RobotState(structref.StructRefProxy):
    """The compiled state of one robot; every field is a numpy array shared with Python."""


class CoopState(structref.StructRefProxy):
    """The compiled state of the cooperative layer (rho_d reference model and its outputs)."""


@structref.register
class MissionStateType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class MissionState(structref.StructRefProxy):
    """The cooperative layer and every compiled robot: the one argument of :func:`mission_step`."""


structref.define_proxy(RobotState, RobotStateType, list(ROBOT_FIELDS))
structref.define_proxy(CoopState, CoopStateType, list(COOP_FIELDS))
structref.define_proxy(MissionState, MissionStateType, ["coop", "robots"])


# Cached constructors: StructRefProxy's own constructor is compiled anew in every process
# (seconds for a state of this size); these load from numba's cache.
@njit(cache=True)
def _new_robot_state(fields):  # pragma: no cover - compiled
    return RobotState(*fields)


@njit(cache=True)
def _new_coop_state(fields):  # pragma: no cover - compiled
    return CoopState(*fields)


@njit(cache=True)
def _new_mission_state(coop, robots):  # pragma: no cover - compiled
    return MissionState(coop, robots)


def make_robot_state(arrays: dict[str, np.ndarray]) -> RobotState:
    """A :class:`RobotState` from arrays named as in ``ROBOT_FIELDS`` (kept, not copied)."""
    missing = [f for f in ROBOT_FIELDS if f not in arrays]
    if missing:
        raise KeyError(f"robot state lacks {missing}")
    return _new_robot_state(tuple(arrays[f] for f in ROBOT_FIELDS))


def make_coop_state(arrays: dict[str, np.ndarray]) -> CoopState:
    return _new_coop_state(tuple(arrays[f] for f in COOP_FIELDS))


def make_mission_state(coop: CoopState, robots: list[RobotState]) -> MissionState:
    """All robots must have states of one type (arrays of the same kinds), as built by uvms."""
    return _new_mission_state(coop, tuple(robots))


# -- stages --------------------------------------------------------------------------------------
@njit(cache=True)
def placements(st):  # pragma: no cover - compiled
    """Body placements and Jdot zeta at (q, v); end-effector pose and attitude; base rpy."""
    kernels.body_kinematics(st.q, st.v, st.fk_parent, st.fk_kind, st.fk_S, st.fk_R0, st.fk_p0,
                            st.fk_iq, st.fk_iv, st.Rw, st.pw, st.Rl, st.pl, st.A0, st.Vb)
    b = st.ee_body[0]
    R, p = st.Rw[b], st.pw[b]
    for i in range(3):
        s = p[i]
        for k in range(3):
            s += R[i, k] * st.ee_p0[k]
            t = 0.0
            for m in range(3):
                t += R[i, m] * st.ee_R0[m, k]
            st.ee_R[i, k] = t
        st.ee_pos[i] = s
    qn = st.q4
    kernels.rotation_to_quat(st.ee_R, qn)
    # q and -q are the same attitude: keep the sign continuous so eps_e is a smooth task value
    qe = st.ee_quat
    if qn[0] * qe[0] + qn[1] * qe[1] + qn[2] * qe[2] + qn[3] * qe[3] < 0.0:
        for i in range(4):
            qn[i] = -qn[i]
    for i in range(4):
        qe[i] = qn[i]
    kernels.rotation_to_rpy(st.Rw[0], st.rpy)


@njit(cache=True)
def jacobians(st):  # pragma: no cover - compiled
    """The end-effector Jacobian (LOCAL_WORLD_ALIGNED) from data.J."""
    b = st.ee_body[0]
    px, py, pz = st.ee_pos[0], st.ee_pos[1], st.ee_pos[2]
    Jw, J = st.Jw, st.ee_J
    for k in range(J.shape[1]):
        if not st.support[b, k]:
            for a in range(6):
                J[a, k] = 0.0
            continue
        wx, wy, wz = Jw[3, k], Jw[4, k], Jw[5, k]
        # velocity of the end-effector point: v_o + omega x p
        J[0, k] = Jw[0, k] + wy * pz - wz * py
        J[1, k] = Jw[1, k] + wz * px - wx * pz
        J[2, k] = Jw[2, k] + wx * py - wy * px
        J[3, k], J[4, k], J[5, k] = wx, wy, wz


@njit(cache=True)
def tasks(st):  # pragma: no cover - compiled
    """Rows of J and c of every task (eq. 13-24), the weights W (eq. 25) and zeta_d."""
    nv = st.v.shape[0]
    for i in range(st.t_kind.shape[0]):
        r0, d, kind = st.t_row0[i], st.t_dim[i], st.t_kind[i]
        if kind == TASK_END_EFFECTOR:
            if i == st.ee_task[0]:
                for a in range(4):
                    st.t_quat[i, a] = st.o_q[a]
                for a in range(3):
                    st.t_omega[i, a] = st.o_omega[a]
                if st.coop[0] != 0:
                    for a in range(3):
                        st.t_pos[i, a] = st.coop_pos[a]
                        st.t_vel[i, a] = st.coop_vel[a]
                    st.t_fb[i] = 1
            qd, qa, qe = st.t_quat[i], st.ee_quat, st.q4
            sg = -1.0 if qa[0] * qd[0] + qa[1] * qd[1] + qa[2] * qd[2] + qa[3] * qd[3] < 0.0 else 1.0
            for a in range(4):
                qe[a] = sg * qa[a]
            kernels.ee_task(st.ee_pos, qe, st.ee_J, st.ee_R, st.t_pos[i], st.t_vel[i], st.t_fb[i] != 0,
                            qd, st.t_omega[i], st.r_gain[r0:r0 + 6], st.J[r0:r0 + 6], st.c[r0:r0 + 6])
        elif kind == TASK_BASE_ATTITUDE:
            phi, theta = st.rpy[0], st.rpy[1]
            sphi, cphi = np.sin(phi), np.cos(phi)
            cth, tth = np.cos(theta), np.tan(theta)
            for r in range(r0, r0 + d):
                for k in range(nv):
                    st.J[r, k] = 0.0
                axis = st.r_index[r]
                if axis == 0:
                    st.J[r, 3], st.J[r, 4], st.J[r, 5] = 1.0, sphi * tth, cphi * tth
                elif axis == 1:
                    st.J[r, 3], st.J[r, 4], st.J[r, 5] = 0.0, cphi, -sphi
                else:
                    st.J[r, 3], st.J[r, 4], st.J[r, 5] = 0.0, sphi / cth, cphi / cth
                e = (st.r_value[r] - st.rpy[axis] + np.pi) % (2.0 * np.pi) - np.pi
                st.c[r] = st.r_rate[r] + st.r_gain[r] * e
        else:  # TASK_JOINT_POSTURE
            for r in range(r0, r0 + d):
                for k in range(nv):
                    st.J[r, k] = 0.0
                j = st.r_index[r]
                st.J[r, 6 + j] = 1.0
                st.c[r] = st.r_rate[r] + st.r_gain[r] * (st.r_value[r] - st.q[7 + j])
    if st.w_kind[0] == WEIGHT_NONE:
        for k in range(nv):
            st.w[k] = 1.0
    else:
        kernels.joint_limit_weights(st.q[7:], st.w_lower, st.w_upper, st.w_margin[0], st.w_base,
                                    st.w_prev, st.w_kind[0] == WEIGHT_SARKAR, st.w)
    rule = st.tp_rule
    kernels.task_priority_into(st.J, st.c, st.bounds, st.w, rule[0], rule[1], rule[2], st.tp_vec, st.tp_Qp,
                               st.tp_Js, st.tp_Q, st.tp_L, st.tp_A, st.tp_ref, st.tp_sbound, st.zeta_d)


@njit(cache=True)
def dynamic_control(st, dt):  # pragma: no cover - compiled
    """sigma = zeta - zeta_r (eq. 29-31) and the AGSTA output (eq. 26-28), advancing z and k1."""
    sgn = kernels.configuration_error(st.q, st.q_d, st.xi_err)
    for i in range(st.v.shape[0]):
        lam_e = st.Lambda[i] * st.xi_err[i]
        if 3 <= i < 6:
            lam_e *= sgn
        st.sigma[i] = st.v[i] - (st.zeta_d[i] - lam_e)
    kernels.agsta_step_into(st.sigma, st.k1, st.z, st.beta, st.lam, st.eps, st.k1_rate, st.alpha_m, dt,
                            st.tau_c)


@njit(cache=True)
def allocation(st):  # pragma: no cover - compiled
    """B(theta) from the body Jacobians, then u_cmd, u (saturated) and tau = B u.

    Without thrusters (``base_actuation`` and joint torques) B = I, and with every limit at or
    above the damping threshold the allocation is exactly u_cmd = tau_c: no factorisation.
    """
    if st.B_identity[0] != 0:
        for i in range(st.tau_c.shape[0]):
            lim = st.limits[i]
            st.u_cmd[i] = st.tau_c[i]
            st.u[i] = min(max(st.tau_c[i], -lim), lim)
            st.tau[i] = st.u[i]
        return
    kernels.thrust_columns(st.fk_parent, st.fk_iv, st.fk_S, st.Rl, st.pl, st.th_body, st.th_wrench, st.B,
                           st.col0[0], st.hy_v12)
    kernels.allocate_into(st.B, st.tau_c, st.limits, st.alloc_rule[0], st.alloc_rule[1], st.al_square[0],
                          st.al_Bs, st.al_L, st.al_A, st.al_vec, st.al_ref, st.al_sbound, st.u_cmd, st.u,
                          st.tau)


@njit(cache=True)
def log_row(st, row):  # pragma: no cover - compiled
    """Write the logged signals at this instant into row ``row`` of the log arrays."""
    st.lg_q[row] = st.q
    st.lg_v[row] = st.v
    st.lg_ee_pos[row] = st.ee_pos
    qe = st.ee_quat
    sg = 1.0 if qe[0] >= 0.0 else -1.0
    qd = st.o_q
    sd = 1.0 if sg * (qd[0] * qe[0] + qd[1] * qe[1] + qd[2] * qe[2] + qd[3] * qe[3]) >= 0.0 else -1.0
    for a in range(4):
        st.lg_ee_quat[row, a] = sg * qe[a]
        st.lg_ee_quat_d[row, a] = sd * qd[a]
    te = st.ee_task[0]
    if te >= 0:
        st.lg_ee_pos_d[row] = st.t_pos[te]
    st.lg_rpy[row] = st.rpy
    st.lg_tau[row] = st.tau
    st.lg_u[row] = st.u
    st.lg_u_cmd[row] = st.u_cmd
    st.lg_sigma[row] = st.sigma
    st.lg_k1[row] = st.k1
    st.lg_zeta_d[row] = st.zeta_d


@njit(cache=True)
def acceleration(st):  # pragma: no cover - compiled
    """zeta_dot = M^-1 (tau - C zeta - D zeta - g) of eq. (2) at the kinematics of this step."""
    nv = st.v.shape[0]
    for i in range(nv):
        st.h[i] = st.nle[i]
        for k in range(nv):
            st.M[i, k] = st.M_rb[i, k]
    kernels.hydro_terms_into(st.fk_parent, st.fk_iv, st.fk_S, st.Rl, st.pl, st.Rw, st.A0, st.Vb, st.vc,
                             st.ac, st.MA, st.has_MA, st.h_body, st.h_X, st.h_DL, st.h_dq, st.up, st.h_cb,
                             st.s_link, st.s_x, st.s_cy, st.s_cz, st.M, st.h, st.hy_Vr, st.hy_F, st.hy_Ic,
                             st.hy_Vh, st.hy_fh, st.hy_v12)
    for i in range(nv):
        st.rhs[i] = st.tau[i] - st.h[i]
    kernels.solve_spd_into(st.M, st.rhs, st.M_L, st.acc)


@njit(cache=True)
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


@njit(cache=True)
def check(st):  # pragma: no cover - compiled
    """:func:`state_status` of a robot's state."""
    return state_status(st.q, st.v, st.diag)


@njit(cache=True)
def finish_step(st, dt):  # pragma: no cover - compiled
    """After (q, v) moved by dt: xi_d <- xi_d (+) zeta_d dt, the attitude reference model's step
    and the placements at the new state; returns :func:`check`'s status."""
    kernels.integrate_configuration(st.q_d, st.zeta_d, dt, st.q_d)
    p = st.o_params
    kernels.quaternion_reference_step(st.o_q, st.o_omega, st.o_alpha, st.o_set, p[0], p[1], dt)
    status = check(st)
    if status == 0:
        placements(st)
    return status


@njit(cache=True)
def robot_step(st, dt, row, mode):  # pragma: no cover - compiled
    """One closed-loop step of one robot after the Pinocchio pass at (q, v); see the module doc.

    Args:
        dt: step [s].
        row: log row to write, or -1.
        mode: CONTROL_ONLY (the last instant), CONTROL_AND_ACCELERATION (zeta_dot into ``acc``
            for an integrator outside) or EULER_STEP (the whole step, ending with finish_step).

    Returns:
        0, or the status code of a diverging state.
    """
    jacobians(st)
    tasks(st)
    dynamic_control(st, dt)
    allocation(st)
    if row >= 0:
        log_row(st, row)
    if mode == CONTROL_ONLY:
        return 0
    acceleration(st)
    if mode == CONTROL_AND_ACCELERATION:
        return 0
    kernels.integrate_configuration(st.q, st.v, dt, st.q)
    for i in range(st.v.shape[0]):
        st.v[i] += st.acc[i] * dt
    return finish_step(st, dt)


@njit(cache=True)
def cooperation_step(cs, dt, row):  # pragma: no cover - compiled
    """Eq. (3)-(9): the end-effector references of both robots from rho_d and the actual P, L,
    logged in row ``row`` (if >= 0); then one Euler step of the third-order model of rho_d."""
    x, xd, xdd = cs.x, cs.xd, cs.xdd
    for i in range(3):
        P = 0.5 * (cs.p_a[i] + cs.p_b[i])
        L = cs.p_a[i] - cs.p_b[i]
        wp = xd[i] + cs.K[i] * (x[i] - P)
        wl = xd[3 + i] + cs.K[3 + i] * (x[3 + i] - L)
        if row >= 0:
            cs.lg_P[row, i], cs.lg_L[row, i] = P, L
        # J_PL^-1 = [[I, I/2], [I, -I/2]]
        cs.out_vel[0, i] = wp + 0.5 * wl
        cs.out_vel[1, i] = wp - 0.5 * wl
    for i in range(3):
        cs.out_pos[0, i] = x[i] + 0.5 * x[3 + i]
        cs.out_pos[1, i] = x[i] - 0.5 * x[3 + i]
    if row >= 0:
        for i in range(3):
            cs.lg_P_d[row, i], cs.lg_L_d[row, i] = x[i], x[3 + i]
            cs.lg_P_set[row, i], cs.lg_L_set[row, i] = cs.P_set[i], cs.L_set[i]
    w, z = cs.params[0], cs.params[1]
    for i in range(6):
        r = cs.P_set[i] if i < 3 else cs.L_set[i - 3]
        xddd = w**3 * (r - x[i]) - (2 * z + 1) * w * xdd[i] - (2 * z + 1) * w * w * xd[i]
        x[i] += dt * xd[i]
        xd[i] += dt * xdd[i]
        xdd[i] += dt * xddd


@njit(cache=True)
def mission_step(ms, dt, row, mode):  # pragma: no cover - compiled
    """One step of every compiled robot after their Pinocchio pass: the cooperative layer
    (if ``coop.active[0]``), then :func:`robot_step` of each robot in turn (all of them, even
    after one diverged, so every robot logs this instant).

    Returns:
        -1, or 16 * j + status for the first robot j whose new state diverged.
    """
    cs, states = ms.coop, ms.robots
    if cs.active[0] != 0:
        cooperation_step(cs, dt, row)
    failed = -1
    for j in range(len(states)):
        code = robot_step(states[j], dt, row, mode)
        if code != 0 and failed < 0:
            failed = 16 * j + code
    return failed
