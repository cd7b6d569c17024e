"""The closed loop at the control rate: cooperative layer -> task priority -> AGSTA ->
allocation -> dynamics -> integration, for every robot of a mission.

Per step and robot, Pinocchio's kinematics run once; the tasks, the sliding surface, B(theta) and
the dynamics all read that one pass (with ``rk4`` the three later stages evaluate the dynamics
again, as they must). A robot whose tasks all have a compiled form (the built-in ones) runs as
:class:`CompiledRobot`: per step one Pinocchio pass (``crba`` with the WORLD convention, which
also fills the joint Jacobians, and ``nonLinearEffects``), and one compiled call for all such
robots together (:func:`uvms.step.mission_step`).
Any other robot runs the per-stage loop in Python, :class:`ReferenceRobot`, which gives the same
results (a test runs the paper mission both ways) at about a tenth of the speed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
import pinocchio as pin

from . import kernels, step
from .agsta import Agsta
from .allocation import AllocationRule, allocate
from .exceptions import SimulationDiverged
from .integrate import step as integrate_step
from .kinematics import Kinematics
from .mission import Mission, RobotSetup
from .reference import PositionReferenceModel, QuaternionReferenceModel
from .step import MAX_ANGULAR_SPEED, MAX_LINEAR_SPEED
from .tasks import JointLimitWeight, TaskReference


class Schedule:
    """Piecewise-constant set-points: ``update(t)`` copies the entry valid at t into ``out``."""

    def __init__(self, times: list[float], values: list[np.ndarray], out: np.ndarray) -> None:
        self.times, self.values, self.out = times, values, out
        self.i = -1
        self.next_t = times[0]

    def update(self, t: float) -> None:
        # the last entry with time <= t (entries are sorted)
        if t + 1e-12 < self.next_t:
            return
        while self.i + 1 < len(self.times) and self.times[self.i + 1] <= t + 1e-12:
            self.i += 1
        self.out[:] = self.values[self.i]
        self.next_t = self.times[self.i + 1] if self.i + 1 < len(self.times) else np.inf


def _divergence(status: int, value: float) -> str:
    if status == step.NON_FINITE:
        return "non-finite configuration or velocity (NaN/Inf)"
    if status == step.LINEAR_SPEED:
        return f"base linear speed {value:.3g} m/s > {MAX_LINEAR_SPEED} m/s"
    return f"angular or joint speed {value:.3g} rad/s > {MAX_ANGULAR_SPEED} rad/s"


class ReferenceRobot:
    """One robot's loop stage by stage in Python, for any task type.

    Args:
        coop: (position, velocity) arrays the cooperative layer writes this robot's
            end-effector references into, or None.
    """

    compiled = False

    def __init__(self, setup: RobotSetup, coop: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.setup = setup
        self.name = setup.name
        self.robot = setup.robot
        self.kin = Kinematics(setup.robot)
        self.q = setup.q0.copy()
        self.v = setup.v0.copy()
        self.q_d = setup.q0.copy()  # xi_d, integrated from zeta_d through eq. (1)
        self.agsta = Agsta(setup.gains)
        self.kin.update(self.q, self.v)
        self.refs = {t.name: t.default_reference(self.kin) for t in setup.solver.tasks}
        self.ee_pos = self.kin.ee_pos.copy()
        self.o_sched = orientation_schedule(setup, self.kin.ee_quat)
        self.o_model = QuaternionReferenceModel(setup.orientation_model, self.o_sched.values[0])
        self.o_set = np.zeros(4)
        self.o_sched.out = self.o_set
        if coop is not None:
            ref = self.refs[setup.ee_task]
            ref.position, ref.velocity = coop
            ref.position_feedback_included = True
        if setup.solver.weight is not None:
            setup.solver.weight.reset()
        self.zeta_d = np.zeros(self.robot.nv)
        self.sigma = np.zeros(self.robot.nv)
        self.u_cmd = np.zeros(self.robot.n_actuators)
        self.u = np.zeros(self.robot.n_actuators)
        self.tau = np.zeros(self.robot.nv)
        self._diag = np.zeros(1)  # step.state_status's offending value

    def begin(self) -> None:
        """Kinematics at (q, v), before the cooperative layer reads the end effector."""
        self.kin.update(self.q, self.v)
        self.ee_pos[:] = self.kin.ee_pos

    def control(self, dt: float) -> None:
        """Task priority, AGSTA and allocation at this instant."""
        s = self.setup
        if s.ee_task is not None:
            ref: TaskReference = self.refs[s.ee_task]
            ref.quaternion = self.o_model.q
            ref.omega = self.o_model.omega
        self.zeta_d = s.solver.solve(self.kin, self.refs)
        self.sigma = self.agsta.sliding_surface(self.q, self.v, self.q_d, self.zeta_d)
        tau_c = self.agsta.control(self.sigma, dt)
        B = self.robot.thrust_matrix_from_data()
        self.u_cmd, self.u, self.tau = allocate(B, tau_c, self.robot.actuator_limits)

    def record(self, lg: dict[str, np.ndarray], i: int) -> None:
        name, k = self.name, self.kin
        lg[f"{name}.q"][i] = self.q
        lg[f"{name}.v"][i] = self.v
        lg[f"{name}.ee_pos"][i] = k.ee_pos
        if self.setup.ee_task is not None:
            lg[f"{name}.ee_pos_d"][i] = self.refs[self.setup.ee_task].position
        q_e = k.ee_quat if k.ee_quat[0] >= 0 else -k.ee_quat
        q_ed = self.o_model.q if self.o_model.q @ q_e >= 0 else -self.o_model.q
        lg[f"{name}.ee_quat"][i] = q_e
        lg[f"{name}.ee_quat_d"][i] = q_ed
        lg[f"{name}.rpy"][i] = k.rpy
        lg[f"{name}.tau"][i] = self.tau
        lg[f"{name}.u"][i] = self.u
        lg[f"{name}.u_cmd"][i] = self.u_cmd
        lg[f"{name}.sigma"][i] = self.sigma
        lg[f"{name}.k1"][i] = self.agsta.k1
        lg[f"{name}.zeta_d"][i] = self.zeta_d

    def advance(self, t: float, dt: float, vc: np.ndarray, ac: np.ndarray, method: str) -> None:
        """Integrate the plant, xi_d and the attitude reference model over [t, t + dt]."""
        rb, tau = self.robot, self.tau
        M, h = rb.dynamics_from_data(self.q, vc, ac)
        a0 = kernels.solve_spd(M, tau - h)
        self.q, self.v = integrate_step(rb.model, self.q, self.v,
                                        lambda q, v: rb.acceleration(q, v, tau, vc, ac), dt, method, a0=a0)
        self.q_d = pin.integrate(rb.model, self.q_d, self.zeta_d * dt)
        self.o_model.step(self.o_set, dt)
        status = step.state_status(self.q, self.v, self._diag)
        if status:
            raise SimulationDiverged(t + dt, self.name, _divergence(status, float(self._diag[0])))


def orientation_schedule(setup: RobotSetup, q_init: np.ndarray) -> Schedule:
    """End-effector attitude set-points; ``None`` entries hold the initial attitude."""
    times = [s.t for s in setup.orientation_schedule]
    values = [np.array(s.quaternion if s.quaternion is not None else q_init, dtype=float)
              for s in setup.orientation_schedule]
    return Schedule(times, values, np.zeros(4))


def _weight_kind(w: JointLimitWeight | None) -> int:
    if w is None:
        return step.WEIGHT_NONE
    return step.WEIGHT_SARKAR if w.rule == "sarkar" else step.WEIGHT_SMOOTH


def compiled_tasks(setup: RobotSetup, refs: dict[str, TaskReference]):
    """The compiled forms of every task in stack order, or None if one has none."""
    forms = [t.compiled_form(refs[t.name]) for t in setup.solver.tasks]
    weight = setup.solver.weight
    if any(f is None for f in forms) or (weight is not None and type(weight) is not JointLimitWeight):
        return None
    return forms


class CompiledRobot:
    """One robot in :mod:`uvms.step`'s compiled state; ``q``, ``v`` and the log are shared arrays."""

    compiled = True

    def __init__(self, setup: RobotSetup, log: dict[str, np.ndarray], current: np.ndarray,
                 coop: tuple[np.ndarray, np.ndarray] | None = None,
                 probe: tuple[Kinematics, dict[str, TaskReference], list] | None = None) -> None:
        """``probe``: (kinematics at the initial state, default references, compiled task forms)
        as :func:`probe_compiled` returns them, if the caller has them already."""
        self.setup = setup
        self.name = name = setup.name
        rb = self.robot = setup.robot
        kin, refs, forms = probe if probe is not None else probe_compiled(setup)
        if forms is None:
            raise TypeError(f"{name}: a task or the weight has no compiled form")
        self.finish_step = step.finish_step  # Simulation.prepare puts the compiled entry point here
        model, data = rb.model, rb.data
        nv, nb, na = rb.nv, model.njoints - 1, rb.n_actuators
        tasks = setup.solver.tasks
        dims = [t.dim for t in tasks]
        rows = np.cumsum([0] + dims)
        n_rows, n_links = int(rows[-1]), rb._h_body.size
        i64 = np.int64
        self.o_sched = orientation_schedule(setup, kin.ee_quat)
        g = setup.gains
        ag = Agsta(g)  # its states z, k1 and gains, which the compiled step advances
        om = QuaternionReferenceModel(setup.orientation_model, self.o_sched.values[0])
        w = setup.solver.weight
        ee_index = next((i for i, t in enumerate(tasks) if t.name == setup.ee_task), -1)
        t_pos, t_vel = np.zeros((len(tasks), 3)), np.zeros((len(tasks), 3))
        t_quat, t_omega = np.zeros((len(tasks), 4)), np.zeros((len(tasks), 3))
        for i, t in enumerate(tasks):
            ref = refs[t.name]
            if ref.position is not None:
                t_pos[i], t_vel[i] = ref.position, ref.velocity
                t_quat[i], t_omega[i] = ref.quaternion, ref.omega
        frame = model.frames[rb.ee_frame]
        rule, arule = setup.solver.rule, AllocationRule()
        a = {
            "fk_parent": rb._fk_parent, "fk_kind": rb._fk_kind, "fk_S": rb._fk_S, "fk_R0": rb._fk_R0,
            "fk_p0": rb._fk_p0, "fk_iq": rb._fk_iq, "fk_iv": rb._fk_iv, "support": rb._support,
            "M_rb": data.M, "nle": data.nle, "Jw": data.J,
            "Rw": np.zeros((nb, 3, 3)), "pw": np.zeros((nb, 3)), "Rl": np.zeros((nb, 3, 3)),
            "pl": np.zeros((nb, 3)), "A0": np.zeros((nb, 6)), "Vb": np.zeros((nb, 6)),
            "ee_body": np.array([frame.parentJoint - 1], dtype=i64),
            "ee_R0": frame.placement.rotation.copy(), "ee_p0": frame.placement.translation.copy(),
            "ee_pos": np.zeros(3), "ee_R": np.zeros((3, 3)), "ee_quat": kin.ee_quat.copy(),
            "ee_J": np.zeros((6, nv)), "rpy": np.zeros(3),
            "MA": rb._MA, "has_MA": rb._has_MA_body, "h_body": rb._h_body.astype(i64), "h_X": rb._h_X,
            "h_DL": rb._h_DL, "h_dq": rb._h_dq, "up": rb._up, "h_cb": rb._h_cb,
            "s_link": rb._strips.link.astype(i64), "s_x": rb._strips.x.astype(float),
            "s_cy": rb._strips.c_y.astype(float), "s_cz": rb._strips.c_z.astype(float),
            "vc": np.array(current, dtype=float), "ac": np.zeros(3),
            "th_body": rb._th_body_idx, "th_wrench": rb._th_wrench, "B": rb._B.copy(),
            "col0": np.array([6 if rb._base_act else 0], dtype=i64), "limits": rb.actuator_limits,
            "alloc_rule": np.array([arule.epsilon, arule.lambda_max]),
            # B = I and s_min(B L) = min(limits) >= epsilon: u_cmd = tau_c exactly
            "B_identity": np.array([rb.n_thrusters == 0 and rb._base_act
                                    and bool(np.all(rb.actuator_limits >= arule.epsilon))], dtype=i64),
            "t_kind": np.array([f.kind for f in forms], dtype=i64),
            "t_row0": rows[:-1].astype(i64), "t_dim": np.array(dims, dtype=i64),
            "r_gain": np.concatenate([f.gain for f in forms]).astype(float),
            "r_index": np.concatenate([f.index for f in forms]).astype(i64),
            "r_value": np.concatenate([f.value for f in forms]).astype(float),
            "r_rate": np.concatenate([f.rate for f in forms]).astype(float),
            "t_pos": t_pos, "t_vel": t_vel, "t_fb": np.zeros(len(tasks), dtype=i64),
            "t_quat": t_quat, "t_omega": t_omega, "ee_task": np.array([ee_index], dtype=i64),
            "coop": np.array([coop is not None], dtype=i64),
            "coop_pos": coop[0] if coop is not None else np.zeros(3),
            "coop_vel": coop[1] if coop is not None else np.zeros(3),
            "J": np.zeros((rows[-1], nv)), "c": np.zeros(rows[-1]),
            "bounds": np.cumsum([0] + [sum(t.dim for t in lv) for lv in setup.solver.levels]).astype(i64),
            "w": np.ones(nv), "tp_rule": np.array([rule.epsilon, rule.lambda_max, rule.rank_tol]),
            "w_kind": np.array([_weight_kind(w)], dtype=i64),
            "w_lower": rb.joint_lower if w is None else w.lower.astype(float),
            "w_upper": rb.joint_upper if w is None else w.upper.astype(float),
            "w_margin": np.array([1e-3 if w is None else w.margin]),
            "w_base": np.ones(6) if w is None else w.base_weight.astype(float),
            "w_prev": np.full(rb.n_joints, -1.0),
            "beta": g.beta.astype(float), "lam": g.lam.astype(float), "eps": g.epsilon.astype(float),
            "k1_rate": ag.k1_rate.astype(float), "alpha_m": g.alpha_m.astype(float),
            "z": ag.z.astype(float), "k1": ag.k1, "Lambda": ag.Lambda.astype(float),
            "o_q": om.q, "o_omega": om.omega, "o_alpha": om.alpha, "o_set": self.o_sched.out,
            "o_params": np.array([setup.orientation_model.natural_frequency,
                                  setup.orientation_model.damping]),
            "q": setup.q0.copy(), "v": setup.v0.copy(), "q_d": setup.q0.copy(),
            "zeta_d": np.zeros(nv), "sigma": np.zeros(nv), "tau_c": np.zeros(nv), "u_cmd": np.zeros(na),
            "u": np.zeros(na), "tau": np.zeros(nv), "acc": np.zeros(nv), "xi_err": np.zeros(nv),
            "M": np.zeros((nv, nv)), "h": np.zeros(nv), "diag": np.zeros(1),
            "hy_Vr": np.zeros((nb, 6)), "hy_F": np.zeros((nb, 6)), "hy_Ic": np.zeros((nb, 6, 6)),
            "hy_Vh": np.zeros((n_links, 6)), "hy_fh": np.zeros((n_links, 6)),
            "hy_v12": np.zeros(12),
            "M_L": np.zeros((nv, nv)), "rhs": np.zeros(nv), "q4": np.zeros(4),
            "tp_vec": np.zeros(3 * nv + n_rows), "tp_Qp": np.zeros((n_rows, nv)),
            "tp_Js": np.zeros((n_rows, nv)), "tp_Q": np.zeros((n_rows, nv)),
            "tp_L": np.zeros((n_rows, n_rows)), "tp_A": np.zeros((n_rows, n_rows)),
            "al_Bs": np.zeros((nv, na)), "al_L": np.zeros((nv, nv)), "al_A": np.zeros((nv, nv)),
            "al_vec": np.zeros(2 * nv),
            "tp_ref": np.zeros((2 * len(setup.solver.levels), n_rows, nv)),
            "tp_sbound": np.full(2 * len(setup.solver.levels), -1.0),
            "al_ref": np.zeros((1, nv, na)), "al_sbound": np.full(1, -1.0),
            "al_square": np.array([_square_block(rb)], dtype=i64),
        }
        for key in ("q", "v", "ee_pos", "ee_pos_d", "ee_quat", "ee_quat_d", "rpy", "tau", "u", "u_cmd",
                    "sigma", "k1", "zeta_d"):
            a[f"lg_{key}"] = log[f"{name}.{key}"]
        for key, arr in a.items():
            if isinstance(arr, np.ndarray) and arr.ndim > 1 and key not in ("M_rb", "Jw"):
                a[key] = np.ascontiguousarray(arr)
        # shared with Pinocchio's data, the cooperative layer and the schedules: not moved
        _pack(a, exclude={"M_rb", "nle", "Jw", "coop_pos", "coop_vel", "o_set"})
        self.arrays = a
        self.q, self.v, self.tau, self.acc = a["q"], a["v"], a["tau"], a["acc"]
        self.ee_pos = a["ee_pos"]
        self.st = step.make_robot_state(a)
        step.placements(self.st)

    def diverged(self, status: int, t: float) -> SimulationDiverged:
        return SimulationDiverged(t, self.name, _divergence(status, float(self.arrays["diag"][0])))

    def advance_rk4(self, t: float, dt: float, vc: np.ndarray, ac: np.ndarray) -> None:
        """The rk4 step after robot_step(..., CONTROL_AND_ACCELERATION) left zeta_dot in ``acc``."""
        rb, tau = self.robot, self.tau
        q, v = integrate_step(rb.model, self.q, self.v, lambda q, v: rb.acceleration(q, v, tau, vc, ac),
                              dt, "rk4", a0=self.acc.copy())
        self.q[:] = q
        self.v[:] = v
        status = self.finish_step(self.st, dt)
        if status:
            raise self.diverged(status, t + dt)


@dataclass
class Log:
    """Preallocated log arrays; ``n`` samples are valid."""

    data: dict[str, np.ndarray] = field(default_factory=dict)
    n: int = 0

    def allocate(self, key: str, shape: tuple[int, ...], size: int) -> None:
        self.data[key] = np.full((size, *shape), np.nan)

    def trimmed(self) -> dict[str, np.ndarray]:
        return {k: v[: self.n] for k, v in self.data.items()}


@dataclass
class SimulationResult:
    log: dict[str, np.ndarray]
    status: str  # "completed", "diverged" or "interrupted"
    message: str
    wall_time: float
    simulated_time: float


class Simulation:
    """Runs a :class:`~uvms.mission.Mission`.

    Args:
        compiled: run robots whose tasks allow it as :class:`CompiledRobot` (default); False
            runs every robot through the per-stage :class:`ReferenceRobot`.
    """

    def __init__(self, mission: Mission, compiled: bool = True) -> None:
        self.mission = mission
        self.dt = mission.dt
        self.coop = mission.cooperation
        self.n_steps = int(round(mission.duration / mission.dt))
        self.n_log = self.n_steps // mission.log_every + 1
        self._mission_state = None  # built by prepare()
        self._mission_step = None  # the compiled entry point of step.mission_step, from prepare()
        self.log = Log()
        self._allocate_log()
        lg = self.log.data
        coop_out = None
        pair = {}
        if self.coop is not None:
            _, P0, L0 = self.coop.schedule[0]
            self.rho_model = PositionReferenceModel(self.coop.model,
                                                    np.concatenate((P0, L0 * self.coop.direction)))
            coop_out = (np.zeros((2, 3)), np.zeros((2, 3)))
            lay = self.coop.layer
            pair = {lay.robot_a: 0, lay.robot_b: 1}
        self.loops: dict[str, ReferenceRobot | CompiledRobot] = {}
        for name, s in mission.robots.items():
            c = (coop_out[0][pair[name]], coop_out[1][pair[name]]) if name in pair else None
            probe = probe_compiled(s) if compiled else None
            self.loops[name] = (CompiledRobot(s, lg, mission.current, c, probe)
                                if probe is not None and probe[2] is not None else ReferenceRobot(s, c))
        if self.coop is not None:
            lay, rm = self.coop.layer, self.rho_model
            sched = self.coop.schedule
            self.coop_sched = Schedule([e[0] for e in sched],
                                       [np.concatenate((e[1], e[2] * self.coop.direction)) for e in sched],
                                       np.zeros(6))
            # views: the schedule writes the set-points the compiled layer reads
            self.P_set, self.L_set = self.coop_sched.out[:3], self.coop_sched.out[3:]
            self.cs = step.make_coop_state({
                "active": np.ones(1, dtype=np.int64),
                "p_a": self.loops[lay.robot_a].ee_pos, "p_b": self.loops[lay.robot_b].ee_pos,
                "x": rm.x, "xd": rm.xd, "xdd": rm.xdd,
                "K": np.concatenate((lay.gain_P, lay.gain_L)).astype(float),
                "params": np.array([self.coop.model.natural_frequency, self.coop.model.damping]),
                "P_set": self.P_set, "L_set": self.L_set, "out_pos": coop_out[0], "out_vel": coop_out[1],
                "lg_P": lg["P"], "lg_L": lg["L"], "lg_P_d": lg["P_d"], "lg_L_d": lg["L_d"],
                "lg_P_set": lg["P_set"], "lg_L_set": lg["L_set"]})
        else:
            z3, z6, zl = np.zeros(3), np.zeros(6), np.zeros((1, 3))
            self.cs = step.make_coop_state({
                "active": np.zeros(1, dtype=np.int64), "p_a": z3, "p_b": z3, "x": z6, "xd": z6, "xdd": z6,
                "K": z6, "params": np.zeros(2), "P_set": z3, "L_set": z3, "out_pos": np.zeros((2, 3)),
                "out_vel": np.zeros((2, 3)), "lg_P": zl, "lg_L": zl, "lg_P_d": zl, "lg_L_d": zl,
                "lg_P_set": zl, "lg_L_set": zl})

    def _allocate_log(self) -> None:
        n, lg = self.n_log, self.log
        lg.allocate("t", (), n)
        if self.coop is not None:
            for k in ("P", "L", "P_d", "L_d", "P_set", "L_set"):
                lg.allocate(k, (3,), n)
        for name, s in self.mission.robots.items():
            rb = s.robot
            for key, shape in (("q", (rb.nq,)), ("v", (rb.nv,)), ("ee_pos", (3,)), ("ee_pos_d", (3,)),
                               ("ee_quat", (4,)), ("ee_quat_d", (4,)), ("rpy", (3,)), ("tau", (rb.nv,)),
                               ("u", (rb.n_actuators,)), ("u_cmd", (rb.n_actuators,)),
                               ("sigma", (rb.nv,)), ("k1", (rb.nv,)), ("zeta_d", (rb.nv,))):
                lg.allocate(f"{name}.{key}", shape, n)

    def _record(self, t: float) -> None:
        """Complete log row ``log.n`` (the compiled parts wrote theirs) and advance it."""
        lg, i = self.log.data, self.log.n
        lg["t"][i] = t
        for r in self._reference:
            r.record(lg, i)
        self.log.n += 1

    def prepare(self) -> float:
        """Compile, or load from numba's cache, the compiled loop's kernels for this mission's
        robots, without stepping anything; returns the seconds it took (a minute or two on the
        first run after installation, a fraction of a second afterwards). :meth:`run` calls it
        before its clock starts, so wall time and real-time factor measure the simulation."""
        if self._mission_state is not None:
            return 0.0
        t0 = time.perf_counter()
        compiled = [r for r in self.loops.values() if r.compiled]
        if compiled:
            ms = step.make_mission_state(self.cs, [r.st for r in compiled])
            i64, f64 = numba.types.int64, numba.types.float64
            # compile() returns the compiled overload's own entry point: calling it skips the
            # dispatcher's type resolution, which for a StructRef argument is Python code costing
            # about 1.2 us per call (measured), a few percent of a whole mission step
            self._mission_step = step.mission_step.compile((numba.typeof(ms), f64, i64, i64))
            if self.mission.integrator != "euler":
                finish = step.finish_step.compile((numba.typeof(compiled[0].st), f64))
                for r in compiled:
                    r.finish_step = finish
            self._mission_state = ms
        else:
            self._mission_state = False
        return time.perf_counter() - t0

    def run(self, progress: Callable[[float, float], None] | None = None,
            on_sample: Callable[[float, Simulation], None] | None = None) -> SimulationResult:
        """Run to the end, or until divergence or Ctrl-C; the log up to then is kept.

        ``on_sample(t, sim)`` runs after each logged instant t; it should read that instant from
        the log's last row (``sim.log.data[key][sim.log.n - 1]``): a compiled robot's live arrays
        (``sim.loops[name].q``) have by then already advanced to t + dt.
        """
        m = self.mission
        dt, log_every, n_steps = self.dt, m.log_every, self.n_steps
        vc, ac = np.asarray(m.current, dtype=float), np.zeros(3)
        euler = m.integrator == "euler"
        loops = list(self.loops.values())
        compiled = [r for r in loops if r.compiled]
        self._reference = [r for r in loops if not r.compiled]
        pin_pass = [(r.robot.model, r.robot.data, r.q, r.v) for r in compiled]
        self.prepare()
        ms = self._mission_state
        coop_sched = [self.coop_sched] if self.coop is not None else []
        schedules = [r.o_sched for r in loops] + coop_sched
        crba, nle, world, mission_step, cs = pin.crba, pin.nonLinearEffects, pin.Convention.WORLD, \
            self._mission_step, self.cs
        mode = step.EULER_STEP if euler else step.CONTROL_AND_ACCELERATION
        reference = self._reference
        slow = bool(reference) or not euler or not compiled  # anything beyond the two calls per step
        next_event = min(sc.next_t for sc in schedules)
        status, message = "completed", ""
        start = time.perf_counter()
        t = 0.0
        try:
            for k in range(n_steps + 1):
                t = k * dt
                last = k == n_steps
                row = self.log.n if k % log_every == 0 else -1
                if t + 1e-12 >= next_event:
                    for sc in schedules:
                        if t + 1e-12 >= sc.next_t:
                            sc.update(t)
                    next_event = min(sc.next_t for sc in schedules)
                for r in reference:
                    r.begin()
                for model, data, q, v in pin_pass:
                    # M_RB, and the WORLD joint Jacobians data.J on the way; nle = C_RB zeta + g
                    crba(model, data, q, world)
                    nle(model, data, q, v)
                failed = None
                if compiled:
                    code = mission_step(ms, dt, row, step.CONTROL_ONLY if last else mode)
                    if code >= 0:
                        failed = compiled[code // 16].diverged(code % 16, t + dt)
                elif self.coop is not None:
                    step.cooperation_step(cs, dt, row)
                if slow:
                    for r in reference:
                        r.control(dt)
                if row >= 0:
                    self._record(t)
                    if on_sample is not None:
                        on_sample(t, self)
                if failed is not None:
                    raise failed
                if last:
                    break
                if slow:
                    if not euler:
                        for r in compiled:
                            r.advance_rk4(t, dt, vc, ac)
                    for r in reference:
                        r.advance(t, dt, vc, ac, m.integrator)
                if progress is not None and k % 1000 == 0:
                    progress(t, time.perf_counter() - start)
        except SimulationDiverged as exc:
            status, message = "diverged", str(exc)
        except KeyboardInterrupt:
            status, message = "interrupted", f"interrupted by the user at t = {t:.3f} s"
        wall = time.perf_counter() - start
        if progress is not None:
            progress(t, wall)
        return SimulationResult(self.log.trimmed(), status, message, wall, t)


def _pack(arrays: dict[str, np.ndarray], exclude: set[str]) -> None:
    """Replace the arrays (but ``exclude`` and the logs) by copies laid out one after another in
    one buffer per dtype, each starting on a 64-byte cache line: a step touches most of a
    robot's 130 small arrays, and packed they share cache lines and pages (measured: 3-4 % off
    the paper mission, within this machine's noise of about 5 %)."""
    by_type: dict[np.dtype, list[str]] = {}
    for key, arr in arrays.items():
        if key in exclude or key.startswith("lg_"):
            continue
        by_type.setdefault(arr.dtype, []).append(key)
    for dtype, keys in by_type.items():
        per_line = max(1, 64 // dtype.itemsize)
        sizes = [-(-max(arrays[k].size, 1) // per_line) * per_line for k in keys]
        arena = np.zeros(sum(sizes) + per_line, dtype=dtype)
        start = (-(arena.ctypes.data // dtype.itemsize)) % per_line
        for key, size in zip(keys, sizes, strict=True):
            src = arrays[key]
            view = arena[start:start + src.size].reshape(src.shape)
            view[...] = src
            arrays[key] = view
            start += size


def _square_block(rb) -> int:
    """Number of joint columns if B(theta) is square with six thruster columns first and constant
    unit joint-torque columns last ([[B_1, 0], [B_2, I]]; see kernels.allocate_into), else -1."""
    nj = rb.n_joints
    if rb._base_act or rb.n_thrusters != 6 or rb.n_actuators != rb.nv or nj == 0:
        return -1
    unit = np.zeros((rb.nv, nj))
    unit[6:] = np.eye(nj)
    return nj if np.array_equal(rb._B[:, 6:], unit) else -1


def probe_compiled(setup: RobotSetup) -> tuple[Kinematics, dict[str, TaskReference], list | None]:
    """Kinematics at the initial state, every task's default reference there, and the compiled
    forms of the stack (None if a task or the weight has none: the robot runs the reference
    loop)."""
    kin = Kinematics(setup.robot)
    kin.update(setup.q0, setup.v0)
    refs = {t.name: t.default_reference(kin) for t in setup.solver.tasks}
    return kin, refs, compiled_tasks(setup, refs)


def ee_attitude_error_deg(quat: np.ndarray, quat_d: np.ndarray) -> np.ndarray:
    """Angle between two attitudes [deg], rows of scalar-first quaternions."""
    dots = np.abs(np.sum(quat * quat_d, axis=-1))
    return np.rad2deg(2.0 * np.arccos(np.clip(dots, -1.0, 1.0)))


__all__ = ["Simulation", "SimulationResult", "ee_attitude_error_deg"]
