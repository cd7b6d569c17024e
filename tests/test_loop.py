"""The closed loop (uvms.sim) against the oracle loop of tests/oracles.py, and its paths.

The oracle runs every stage independently in numpy/Pinocchio (SVD task priority and
allocation, per-link hydrodynamics with frame Jacobians, pin.integrate, log3/exp3 reference
models), so the two agree to round-off amplified by the closed loop. Measured over 2.5 s of the
``fast`` mission below (set-point steps of every reference within the run): Phoenix q 4e-8 m,
v 1.8e-6 m/s, base inputs 1.3e-3 N of 3.1 kN and joint torques 0.030 Nm of 57 Nm (at 7bf6fe7: q
3.1e-8, v 2.0e-6, the joints' figure is the larger one, so its inputs are bounded per group);
Eelume q 3e-14, v 1.1e-13, u 2.2e-10 N (at 7bf6fe7: 1.2e-14, 4.1e-14, 4.8e-11); P, L 5e-8, 9e-8 m.
The lone PID Eelume (2 s): q 9e-15, v 1.1e-14, u 2.1e-12 (at 7bf6fe7: 8.9e-15, 1.1e-14,
1.7e-12). The tolerances are 25-40 times those figures (the end-effector positions, with the
configurations' tolerance, 11 times for Phoenix). What they
catch, measured: Eelume's added mass scaled by 1.001 moves its configuration by 1.0e-3 m in the
``fast`` run, Phoenix's by 9.4e-6 m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from oracles import OracleLoop

from uvms.app.mission import load_mission
from uvms.control.controllers import register_controller
from uvms.control.controllers.base import CONTROLLER_TYPES, DynamicController
from uvms.control.tasks import TASK_TYPES, register_task
from uvms.control.tasks.base import Task
from uvms.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config/missions/paper.yaml"
# per case and robot (q [m, rad], v [m/s, rad/s], u [N, Nm]): about 30 times the measured figures;
# u either one bound or (vehicle inputs: base wrench or thrusters, joint torques), for u and tau
TOL = {"fast": {"phoenix": (1e-6, 5e-5, (0.05, 1.0)), "eelume": (1e-12, 3e-12, 6e-9)},
       "lone_pid": {"eelume": (3e-13, 3e-13, 6e-11)}}
EELUME_PID = {"type": "pid",
              # M_ii(theta_0) omega^2, 2 M_ii omega, 0.1 omega K_p with omega = 1 rad/s (base), 2 (joints)
              "K_p": [67.0, 125.0, 125.0, 4.8, 242.0, 241.0, 660.0, 280.0, 56.0, 7.1],
              "K_d": [134.0, 250.0, 250.0, 9.6, 484.0, 482.0, 660.0, 280.0, 56.0, 7.1],
              "K_i": [6.7, 12.5, 12.5, 0.48, 24.2, 24.1, 132.0, 56.0, 11.2, 1.4]}


def paper_data() -> dict:
    return yaml.safe_load(PAPER.read_text().replace("../../", f"{ROOT}/"))


def fast_data() -> dict:
    """The paper mission with every reference stepping within 2 s: the operation point and line,
    both end-effector attitudes, Phoenix's base attitude and a third level for Eelume's joints."""
    d = paper_data()
    # third order here, as the oracle loop's models are (the trapezoidal transfer of paper.yaml is
    # checked against its closed form in tests/test_control_cooperation.py)
    d["cooperation"]["reference_model"] = {"natural_frequency": 1.0}
    d["cooperation"]["schedule"] = [{"t": 0.0, "P": [0.0, 0.0, 0.0], "L_length": 2.0},
                                    {"t": 0.4, "P": [0.2, 0.1, 0.05], "L_length": 2.2},
                                    {"t": 1.2, "L_length": 1.9}]
    ph, ee = d["robots"]["phoenix"], d["robots"]["eelume"]
    ph["tasks"][0][0]["orientation"]["schedule"][1] = {"t": 0.6, "rpy_deg": [1.0, -2.0, 92.0]}
    ph["tasks"][0][0]["orientation"]["reference_model"]["natural_frequency"] = 1.0
    ph["tasks"][1][0].update({"reference_model": {"natural_frequency": 2.0},
                              "schedule": [{"t": 0.0, "target": [0.0, 0.0]},
                                           {"t": 0.8, "target_deg": [0.5, -0.5]}]})
    ee["tasks"][0][0]["orientation"]["schedule"] = [{"t": 0.0, "initial": True},
                                                    {"t": 0.7, "rpy_deg": [0.0, 3.0, 2.0]}]
    ee["tasks"][0][0]["orientation"]["reference_model"]["natural_frequency"] = 1.0
    ee["tasks"].append([{"type": "joint_posture", "gain": 0.2, "reference_model": {"natural_frequency": 2.0},
                         "schedule": [{"t": 0.0, "initial": True},
                                      {"t": 0.5, "target_deg": [12.0, 8.0, -10.0, -8.0]}]}])
    return d


def lone_pid_data() -> dict:
    """Eelume alone with PID in a current: end-effector pose and base position set-points."""
    d = paper_data()
    del d["cooperation"], d["robots"]["phoenix"]
    d["environment"]["current"] = [0.1, 0.05, 0.0]
    ee = d["robots"]["eelume"]
    ee["controller"] = dict(EELUME_PID)
    ee["tasks"] = [
        [{"type": "end_effector_configuration", "gain": [0.5, 0.5, 0.5, 0.2, 0.2, 0.2],
          "position": {"reference_model": {"natural_frequency": 2.0},
                       "schedule": [{"t": 0.0, "initial": True},
                                    {"t": 0.3, "target": [-0.7, -0.05, -0.75]}]},
          "orientation": {"reference_model": {"natural_frequency": 1.0},
                          "schedule": [{"t": 0.0, "initial": True},
                                       {"t": 0.6, "rpy_deg": [0.0, 4.0, 3.0]}]}}],
        [{"type": "base_position", "gain": 0.3, "axes": ["north", "down"]}],
        [{"type": "joint_posture", "gain": 0.1}],
    ]
    return d


def write(tmp_path: Path, data: dict, name: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run(path: Path, duration: float, **changes):
    m = load_mission(path)
    m.duration = duration
    for k, v in changes.items():
        setattr(m, k, v)
    sim = Simulation(m)
    return sim, sim.run()


def compare_inputs(a: dict, b: dict, name: str, key: str, tu) -> None:
    """u or tau of a robot: its last n columns are the joint torques (n from q), the others the
    vehicle's inputs; ``tu`` one bound for all, or (vehicle, joints)."""
    n = a[f"{name}.q"].shape[1] - 7
    vehicle, joints = (tu, tu) if np.isscalar(tu) else tu
    for cols, atol in ((slice(0, -n), vehicle), (slice(-n, None), joints)):
        np.testing.assert_allclose(a[f"{name}.{key}"][:, cols], b[f"{name}.{key}"][:, cols], rtol=0,
                                   atol=atol, err_msg=f"{name}.{key}")


def compare(a: dict, b: dict, tol: dict) -> None:
    for name, (tq, tv, tu) in tol.items():
        np.testing.assert_allclose(a[f"{name}.q"], b[f"{name}.q"], rtol=0, atol=tq, err_msg=name)
        np.testing.assert_allclose(a[f"{name}.v"], b[f"{name}.v"], rtol=0, atol=tv, err_msg=name)
        compare_inputs(a, b, name, "u", tu)


@pytest.mark.parametrize("case", ["fast", "lone_pid"])
def test_the_loop_agrees_with_the_oracle_loop(tmp_path, case):
    """Every stage in a closed loop: kinematics, four task types with moving references, task
    priority on three levels, the cooperation scheme, AGSTA and PID, allocation (square and
    base-actuated), hydrodynamics with a current, Euler integration."""
    data, duration = (fast_data(), 2.5) if case == "fast" else (lone_pid_data(), 2.0)
    path = write(tmp_path, data, case)
    _, res = run(path, duration)
    assert res.status == "completed"
    ref = OracleLoop(load_mission(path)).run(duration)
    tol = TOL[case]
    compare(res.log, ref, tol)
    for name, (tq, tv, tu) in tol.items():
        for key, atol in (("ee_pos", tq), ("ee_pos_d", tq), ("zeta_d", tv)):
            np.testing.assert_allclose(res.log[f"{name}.{key}"], ref[f"{name}.{key}"], rtol=0, atol=atol,
                                       err_msg=f"{name}.{key}")
        compare_inputs(res.log, ref, name, "tau", tu)
    if case == "fast":
        np.testing.assert_allclose(res.log["P"], ref["P"], rtol=0, atol=5e-7)
        np.testing.assert_allclose(res.log["L"], ref["L"], rtol=0, atol=1e-6)
    # not vacuous: the references moved and the robots followed
    for name in tol:
        assert np.ptp(res.log[f"{name}.ee_pos_d"], axis=0).max() > 0.05, name
        assert np.ptp(res.log[f"{name}.q"][:, 7:], axis=0).max() > 0.01, name


class PythonJointPosture(Task):
    """The built-in joint posture in numpy: a Python task (plugin) with a constant target."""

    def __init__(self, name, gain, target) -> None:
        super().__init__(name, target.size, gain)
        self.target = target

    def jacobian(self, kin):
        J = np.zeros((self.dim, kin.v.size))
        J[:, 6:] = np.eye(self.dim)
        return J

    def error(self, kin):
        return self.target - kin.q[7:]

    def command(self, kin):
        return np.zeros(self.dim) + self.gain * (self.target - kin.q[7:])

    @classmethod
    def from_yaml(cls, sec, robot, kin):
        return cls("py_posture", np.full(robot.n_joints, sec.number("gain")),
                   sec.vector("target", robot.n_joints, [0.0] * robot.n_joints))


class PythonPid(DynamicController):
    """The built-in PID without anti-windup, in numpy: a Python controller (plugin)."""

    def __init__(self, K_p, K_i, K_d) -> None:
        self.K_p, self.K_i, self.K_d = K_p, K_i, K_d
        self.integral = np.zeros(K_p.size)

    def control(self, sig, dt):
        self.integral += dt * sig.xi_err
        sig.tau_c[:] = -self.K_p * sig.xi_err - self.K_d * (sig.v - sig.zeta_d) - self.K_i * self.integral

    def signals(self):
        return {"integral": self.integral}

    @classmethod
    def from_yaml(cls, sec, robot):
        return cls(*(sec.vector(k, robot.nv) for k in ("K_p", "K_i", "K_d")))


@pytest.fixture
def python_plugins():
    register_task("py_joint_posture_test")(PythonJointPosture)
    register_controller("py_pid_test")(PythonPid)
    yield
    TASK_TYPES.pop("py_joint_posture_test")
    CONTROLLER_TYPES.pop("py_pid_test")


def test_python_task_and_controller_run_the_same_stages(tmp_path, python_plugins):
    """A robot with a Python task and a Python controller runs the compiled stages one call at a
    time with its Python parts in between; numpy twins of the built-in joint posture and PID
    (with limits far away, so anti-windup never acts) give the built-ins' log bit for bit (the
    same arithmetic in the same order), and the run names the slow robot and why."""
    base = lone_pid_data()
    base["robots"]["eelume"]["controller"]["integral_limit"] = 1e9
    for tasks in (base["robots"]["eelume"]["tasks"],):
        tasks[2] = [{"type": "joint_posture", "gain": 0.1}]
    plug = yaml.safe_load(yaml.safe_dump(base))
    plug["robots"]["eelume"]["tasks"][2] = [{"type": "py_joint_posture_test", "gain": 0.1}]
    plug["robots"]["eelume"]["controller"] = {"type": "py_pid_test", **{
        k: v for k, v in EELUME_PID.items() if k != "type"}}
    sim_a, a = run(write(tmp_path, base, "builtin"), 1.0)
    sim_b, b = run(write(tmp_path, plug, "plugin"), 1.0)
    assert not sim_a.slow_path
    assert len(sim_b.slow_path) == 1 and "eelume" in sim_b.slow_path[0]
    assert "py_posture" in sim_b.slow_path[0] and "py_pid_test" in sim_b.slow_path[0]
    assert a.status == b.status == "completed"
    for key in ("q", "v", "u", "zeta_d", "integral"):
        np.testing.assert_array_equal(a.log[f"eelume.{key}"], b.log[f"eelume.{key}"], err_msg=key)
    assert np.abs(b.log["eelume.integral"][-1]).max() > 1e-4  # the plugin's signal is logged


def test_rk4_loop_agrees_with_the_oracle_rk4(tmp_path):
    """integrator: rk4, the lone PID Eelume: every robot's later stages evaluated from Python on
    the compiled dynamics, against the oracle's RKMK on pin.integrate and pin.dIntegrate with
    its own dynamics. Measured over 0.5 s: q 1.1e-14, v 3.3e-15, u 1.3e-12 (tolerances about 30
    times that); and the step is not Euler's (5.7e-5 m/s apart in v after 0.5 s)."""
    path = write(tmp_path, lone_pid_data(), "lone")
    _, res = run(path, 0.5, integrator="rk4")
    assert res.status == "completed"
    m = load_mission(path)
    m.integrator = "rk4"
    ref = OracleLoop(m).run(0.5)
    compare(res.log, ref, {"eelume": (3e-13, 1e-13, 4e-11)})
    _, euler = run(path, 0.5)
    assert np.abs(euler.log["eelume.v"] - res.log["eelume.v"]).max() > 1e-7


def test_divergence_names_time_robot_and_quantity(tmp_path):
    m = load_mission(PAPER)
    m.duration = 2.0
    m.robots["eelume"].v0[3] = 150.0  # a roll rate beyond MAX_ANGULAR_SPEED after the first step
    res = Simulation(m).run()
    assert res.status == "diverged"
    assert "eelume" in res.message and "rad/s" in res.message and "t = 0.001" in res.message
    assert res.log["t"].size == 1  # the instant before the divergence was logged


def test_a_mission_runs_once():
    m = load_mission(PAPER)
    Simulation(m)
    with pytest.raises(RuntimeError, match="runs once"):
        Simulation(m)


def test_three_robots_with_a_thruster_rov_and_a_wide_allocation(tmp_path):
    """A third robot of another kind (8 thrusters and a 6-joint arm: B is 12 x 14, a minimum-norm
    allocation) joins the paper mission; the loop composes three robot types in one call.

    The ROV starts exactly on its references, where AGSTA's |sigma|^1/2 has an infinite slope:
    the oracle's end-effector position (Pinocchio's frame placement) differs from the package's
    by round-off (1e-16 m), which the square root turns into 1e-8 at once, and each input by
    about its channel's gain k1 times that root. The thrusters serve the base channels (k1 = 10),
    the joint torques the arm's (k1 = 0.002), so the two groups differ by orders of magnitude
    and each has its own bound. Measured over 0.5 s: q 2.6e-6, thrusters 5.7e-4 N (of 0.72 N),
    joint torques 1.9e-6 Nm (of 0.018 Nm); the input tolerances are about 40 times that, the
    configuration's 19 times. (One 0.2-N bound for all columns passed any joint torque.)"""
    data = paper_data()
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
    path = write(tmp_path, data, "three")
    sim, res = run(path, 0.5)
    assert res.status == "completed" and set(sim.robots) == {"phoenix", "eelume", "rov"}
    ref = OracleLoop(load_mission(path)).run(0.5)
    np.testing.assert_allclose(res.log["rov.q"], ref["rov.q"], rtol=0, atol=5e-5)
    thrusters = slice(0, 8)  # u = [8 thrusters (N), 6 joint torques (Nm)]
    joints = slice(8, 14)
    rov = sim.robots["rov"].robot
    assert rov.actuator_names[joints] == [f"joint {n}" for n in rov.joint_names]
    np.testing.assert_allclose(res.log["rov.u"][:, thrusters], ref["rov.u"][:, thrusters], rtol=0, atol=0.025)
    np.testing.assert_allclose(res.log["rov.u"][:, joints], ref["rov.u"][:, joints], rtol=0, atol=8e-5)
    # the bounds are small against what they bound: the inputs are working
    assert np.abs(res.log["rov.u"][-1, thrusters]).max() > 0.1
    assert np.abs(res.log["rov.u"][:, joints]).max() > 100 * 8e-5


def test_prepare_compiles_without_stepping():
    """Simulation.prepare loads the compiled step before run's clock starts and moves nothing."""
    m = load_mission(PAPER)
    m.duration = 0.05
    sim = Simulation(m)
    before = {n: (r.q.copy(), r.v.copy()) for n, r in sim.robots.items()}
    sim.prepare()
    for n, r in sim.robots.items():
        np.testing.assert_array_equal(r.q, before[n][0])
        np.testing.assert_array_equal(r.v, before[n][1])
    assert sim.log.n == 0 and sim.prepare() == 0.0
    assert sim.run().status == "completed" and sim.log.n == 6


def _run_both_ways(path: Path, **changes) -> tuple[dict, dict]:
    """The mission run with one step per compiled call (an ``on_sample`` callback forces it)
    and with many; per way: the result, the progress reports, the samples."""
    out = {}
    for how in ("stepped", "chunked"):
        m = load_mission(path)
        for k, v in changes.items():
            setattr(m, k, v)
        reports, samples = [], []
        on_sample = (lambda t, sim, out=samples: out.append(t)) if how == "stepped" else None
        res = Simulation(m).run(progress=lambda t, wall, out=reports: out.append(t), on_sample=on_sample)
        out[how] = (res, reports, samples)
    return out["stepped"], out["chunked"]


def test_many_steps_per_call_log_what_one_step_per_call_logs(tmp_path):
    """Without Python work at every step the loop makes up to 1000 steps per compiled call, up
    to each set-point change; with ``on_sample`` it makes one. The logs are bitwise the same
    (set-points change at 0.4-1.2 s, one of them at 1.0 s where a call ends anyway, and rows
    every 7th step), and the progress reports come at every 1000th step either way, and at the
    end."""
    data = fast_data()
    data["cooperation"]["schedule"].insert(2, {"t": 1.0, "P": [0.25, 0.1, 0.05]})
    (stepped, rep_s, samples), (chunked, rep_c, _) = _run_both_ways(write(tmp_path, data, "fast"),
                                                                   duration=2.5, log_every=7)
    assert chunked.status == stepped.status == "completed"
    assert set(chunked.log) == set(stepped.log)
    for key, a in chunked.log.items():
        np.testing.assert_array_equal(a, stepped.log[key], err_msg=key)
    np.testing.assert_array_equal(samples, stepped.log["t"])
    assert rep_c == rep_s == pytest.approx([0.0, 1.0, 2.0, 2.5], abs=1e-12)


def test_a_divergence_inside_a_call_is_reported_as_with_one_step_per_call(tmp_path):
    """dt = 0.3 s with the Table 1 gains blows up within a few steps (tests/test_mission.py):
    the same time, robot and quantity, the same log, whether the steps run in one call or one
    call each."""
    (stepped, _, _), (chunked, _, _) = _run_both_ways(PAPER, duration=3.0, dt=0.3, log_every=1)
    assert chunked.status == stepped.status == "diverged"
    assert chunked.message == stepped.message and chunked.simulated_time == stepped.simulated_time
    assert stepped.log["t"].size > 2  # it diverged after some steps of the first call
    for key, a in chunked.log.items():
        np.testing.assert_array_equal(a, stepped.log[key], err_msg=key)


def test_ctrl_c_inside_a_call_keeps_every_step_it_made(tmp_path):
    """SIGINT while a compiled call makes its steps: the log keeps every row the call wrote, the
    reported time is the last step made, and the robot's live state is the one an uninterrupted
    run to that time ends in (the log and the state agree on how far the run got)."""
    import os
    import signal
    import subprocess

    m = load_mission(ROOT / "config/missions/eelume_alone.yaml")
    m.duration, m.log_every = 300.0, 10  # a second or more of loop: the signal lands inside it
    sim = Simulation(m)
    sim.prepare()
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    # from another process, as a terminal sends it: a thread of this one could not run (nor
    # signal) before the compiled call, which holds the GIL, returns
    killer = subprocess.Popen(["sh", "-c", f"sleep 0.3; kill -INT {os.getpid()}"])
    try:
        res = sim.run()
    finally:
        killer.wait()
        signal.signal(signal.SIGINT, previous)
    assert res.status == "interrupted", res.status
    made = round(res.simulated_time / m.dt) + 1  # steps 0, ..., the last one made
    assert 0.0 < res.simulated_time < 300.0 and f"t = {res.simulated_time:.3f} s" in res.message
    assert res.log["t"].size == (made - 1) // 10 + 1  # every row the call wrote
    assert res.log["t"][-1] == pytest.approx(10 * ((made - 1) // 10) * m.dt, abs=1e-9)
    again = load_mission(ROOT / "config/missions/eelume_alone.yaml")
    again.duration = made * m.dt
    twin = Simulation(again)
    twin.run()
    for name, r in sim.robots.items():
        np.testing.assert_array_equal(r.q, twin.robots[name].q, err_msg=name)
        np.testing.assert_array_equal(r.v, twin.robots[name].v, err_msg=name)


def test_the_first_step_of_a_set_point_is_the_one_the_loop_tests():
    """The step where a set-point applies: the first k with k dt + 1e-12 >= t, for times on and
    off the grid and beyond the end."""
    from uvms.sim.simulation import _first_step_at

    rng = np.random.default_rng(5)
    for dt in (1e-3, 0.3, 1.0 / 3.0, 0.01):
        n = 1000
        on_grid = np.arange(0, 40) * dt
        near = np.concatenate([on_grid + 0.5e-12, on_grid + 1.5e-12, on_grid - 0.5e-12])  # the tolerance
        times = np.concatenate([rng.uniform(0.0, n * dt, 50), on_grid, near, [0.0, n * dt, 2 * n * dt]])
        for te in times:
            want = next((k for k in range(n + 1) if k * dt + 1e-12 >= te), n + 1)
            assert _first_step_at(float(te), dt, n) == want, (dt, te)
    assert _first_step_at(np.inf, 1e-3, 10) == 11
