"""Cooperative transport: the closed-chain dynamics of robots holding an object, and the mission.

Physics checked against independent computations: Pinocchio's frame velocities and classical
accelerations (the constraint Jacobians and drifts), the numpy dynamics of ``tests/oracles.py``
(Newton-Euler balance of every body with the constraint wrenches), conservation of energy
(kinetic with added mass, gravity and buoyancy potential) to the order of the Euler step, and the
drift of the constraints over a minute. Then the transport mission of config/missions/
transport.yaml as a user runs it, and its bad inputs.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import oracles
import pinocchio as pin
import pytest
import yaml
from oracles import dynamics_terms
from test_dynamics import potential_energy

from uvms.app.mission import load_mission
from uvms.model.closed_chain import constrain, grasp_map, point_drift
from uvms.model.dynamics import acceleration
from uvms.model.hydrodynamics import ALL_PARTS, DAMPING
from uvms.model.kinematics import update
from uvms.sim.integrate import euler_step
from uvms.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
TRANSPORT = ROOT / "config" / "missions" / "transport.yaml"
LWA = pin.LOCAL_WORLD_ALIGNED


def run_cli(*args, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uvms.app.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def closed_chain(overrides: dict | None = None) -> Simulation:
    """The transport mission's robots, object and grasps (nothing stepped)."""
    return Simulation(load_mission(TRANSPORT, overrides))


def plants(sim: Simulation) -> list:
    return [r.plant for r in sim.robots.values()] + [sim.object_plant]


def set_consistent_velocity(sim: Simulation, nu_o: np.ndarray) -> None:
    """The object's body velocity nu_o, and each robot's zeta = J^+ X nu_o: a state on the
    constraint's velocity manifold."""
    sim.object_v[:] = nu_o
    for p in plants(sim):
        update(p.kin.ref)
    okin = sim.object_plant.kin
    for i, name in enumerate(sim.grasps.names):
        r = sim.robots[name]
        X = np.zeros((6, 6))
        grasp_map(okin.R_world[0], sim.grasps.p_g[i], X)
        J = r.robot.kinematics(r.q).ee_J.copy()
        r.v[:] = np.linalg.lstsq(J, X @ nu_o, rcond=None)[0]
    for p in plants(sim):
        update(p.kin.ref)


def passive_step(sim: Simulation, dt: float) -> None:
    """One step with every actuator off: the plants' unconstrained accelerations, the
    closed-chain solve, the Euler step of every body."""
    for r in sim.robots.values():
        acceleration(r.plant.ref, np.zeros(r.robot.nv))
    constrain(sim.grasps.ref, dt)
    for p in plants(sim):
        euler_step(p.kin.q, p.kin.v, p.acc, dt)
        update(p.kin.ref)


def energy(sim: Simulation) -> float:
    """Kinetic energy with added mass plus the potential of gravity and buoyancy, every body."""
    bodies = [(r.robot, r.q, r.v) for r in sim.robots.values()]
    bodies.append((sim.mission.object.payload, sim.object_q, sim.object_v))
    return sum(0.5 * v @ dynamics_terms(rb, q, v)["M"] @ v + potential_energy(rb, q) for rb, q, v in bodies)


def no_damping(sim: Simulation) -> None:
    for p in plants(sim):
        p.parts[0] = ALL_PARTS & ~DAMPING


# -- the constraint's kinematics ----------------------------------------------------------------------
def test_grasp_map_and_drifts_match_pinocchio(rng):
    """X nu is the grasp frame's velocity (Pinocchio, LOCAL_WORLD_ALIGNED); point_drift is the
    classical acceleration at zero zeta_dot of the end effector and of the grasp point."""
    sim = closed_chain()
    payload = sim.mission.object.payload
    nu_o = rng.normal(0.0, 0.3, 6)
    set_consistent_velocity(sim, nu_o)
    okin, om = sim.object_plant.kin, payload.model
    od = om.createData()
    pin.forwardKinematics(om, od, sim.object_q, sim.object_v, np.zeros(6))
    pin.updateFramePlacements(om, od)
    for i, name in enumerate(sim.grasps.names):
        fid = om.getFrameId(sim.mission.object.grasps[name], pin.BODY)
        X, d = np.zeros((6, 6)), np.zeros(6)
        grasp_map(okin.R_world[0], sim.grasps.p_g[i], X)
        np.testing.assert_allclose(X @ nu_o, pin.getFrameVelocity(om, od, fid, LWA).vector, atol=1e-12)
        point_drift(okin.R_world[0], okin.v_body[0], np.zeros(6), sim.grasps.p_g[i], d)
        a = pin.getFrameClassicalAcceleration(om, od, fid, LWA).vector
        np.testing.assert_allclose(d, a, atol=1e-12)
        # the robot's end effector, moving with a random zeta (not only the consistent one)
        r = sim.robots[name]
        r.v[:] = rng.normal(0.0, 0.3, r.robot.nv)
        kin = r.plant.kin
        update(kin.ref)
        model, data = r.robot.model, r.robot.model.createData()
        pin.forwardKinematics(model, data, r.q, r.v, np.zeros(r.robot.nv))
        pin.updateFramePlacements(model, data)
        b = kin.ee_body
        point_drift(kin.R_world[b], kin.v_body[b], kin.a_bias[b], kin.ee_p_in_body, d)
        a = pin.getFrameClassicalAcceleration(model, data, r.robot.ee_frame, LWA).vector
        np.testing.assert_allclose(d, a, atol=1e-10 * max(1.0, np.abs(a).max()))


def test_grasp_map_and_point_drift_are_the_oracles_formulas(rng):
    """The unrolled kernels against their readable forms (``oracles.grasp_map``,
    ``oracles.point_drift``) on random rotations, points, velocities and accelerations."""
    for _ in range(20):
        R, p = pin.exp3(rng.normal(size=3)), rng.normal(scale=2.0, size=3)
        nu, a = rng.normal(size=(2, 6))
        X, d = np.full((6, 6), np.nan), np.full(6, np.nan)
        grasp_map(R, p, X)
        np.testing.assert_allclose(X, oracles.grasp_map(R, p), rtol=0, atol=1e-14)
        point_drift(R, nu, a, p, d)
        want = oracles.point_drift(R, nu, a, p)
        np.testing.assert_allclose(d, want, rtol=0, atol=1e-13 * max(1.0, np.abs(want).max()))


def test_constrained_accelerations_balance_every_body(rng):
    """After the solve: every body's M a + C zeta + D zeta + g (the numpy oracle) equals its
    applied and constraint forces (Newton-Euler residual at round-off), and the grasps' relative
    acceleration (Pinocchio's classical accelerations) is the stabilisation's target."""
    sim = closed_chain({"environment.current": [0.2, -0.1, 0.05]})
    set_consistent_velocity(sim, rng.normal(0.0, 0.2, 6))
    g = sim.grasps
    taus = {n: rng.normal(0.0, 20.0, r.robot.nv) for n, r in sim.robots.items()}
    for n, r in sim.robots.items():
        acceleration(r.plant.ref, taus[n])
    constrain(g.ref, sim.dt)
    payload, okin = sim.mission.object.payload, sim.object_plant.kin
    vc = sim.water.vc
    W_total = np.zeros(6)
    for i, name in enumerate(g.names):
        X = np.zeros((6, 6))
        grasp_map(okin.R_world[0], g.p_g[i], X)
        W_total += X.T @ g.wrench[i]
        r = sim.robots[name]
        t = dynamics_terms(r.robot, r.q, r.v, vc)
        model, data = r.robot.model, r.robot.model.createData()
        pin.computeJointJacobians(model, data, r.q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, r.robot.ee_frame, LWA)
        lhs = t["M"] @ r.plant.acc + t["coriolis"] + t["damping"] + t["restoring"]
        rhs = taus[name] - J.T @ g.wrench[i]  # the object pushes back on the robot
        np.testing.assert_allclose(lhs, rhs, atol=1e-8 * np.abs(t["M"] @ r.plant.acc).max() + 1e-9)
    t = dynamics_terms(payload, sim.object_q, sim.object_v, vc)
    lhs = t["M"] @ sim.object_plant.acc + t["coriolis"] + t["damping"] + t["restoring"]
    np.testing.assert_allclose(lhs, W_total, atol=1e-9 * np.abs(W_total).max())
    # relative acceleration of the two frames = r_i = (-e_i / T_c - w_i) / dt, here e = w = 0
    om, od = payload.model, payload.model.createData()
    pin.forwardKinematics(om, od, sim.object_q, sim.object_v, sim.object_plant.acc)
    pin.updateFramePlacements(om, od)
    for name in g.names:
        r = sim.robots[name]
        model, data = r.robot.model, r.robot.model.createData()
        pin.forwardKinematics(model, data, r.q, r.v, r.plant.acc)
        pin.updateFramePlacements(model, data)
        a_e = pin.getFrameClassicalAcceleration(model, data, r.robot.ee_frame, LWA).vector
        fid = om.getFrameId(sim.mission.object.grasps[name], pin.BODY)
        a_g = pin.getFrameClassicalAcceleration(om, od, fid, LWA).vector
        np.testing.assert_allclose(a_e - a_g, 0.0, atol=1e-6 * np.abs(a_e).max())


def test_passive_chain_conserves_energy_to_first_order():
    """Actuators off, no damping, still water: the energy (kinetic with added mass, potential of
    weight and buoyancy) drifts by the explicit Euler step's error, which halves with dt."""
    T = 4.0
    drift = {}
    for dt in (1e-3, 5e-4):
        sim = closed_chain()
        no_damping(sim)
        set_consistent_velocity(sim, np.array([0.05, 0.02, -0.03, 0.02, -0.03, 0.05]))
        E0 = energy(sim)
        for _ in range(int(round(T / dt))):
            passive_step(sim, dt)
        drift[dt] = energy(sim) - E0
        kinetic = 0.5 * sim.object_v @ dynamics_terms(sim.mission.object.payload, sim.object_q,
                                                      sim.object_v)["M"] @ sim.object_v
        assert abs(drift[dt]) < 0.05 * max(kinetic, 1e-3), (dt, drift[dt], kinetic)
    ratio = drift[1e-3] / drift[5e-4]
    assert 1.6 < ratio < 2.5, (drift, ratio)


def test_constraint_violation_stays_below_a_micrometre_for_a_minute():
    """60 s at 1 kHz, actuators off but with damping and the pipe's 6 N net weight: every grasp
    stays within 1e-6 m and 1e-6 rad."""
    sim = closed_chain()
    set_consistent_velocity(sim, np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.05]))
    worst = np.zeros(2)
    for k in range(60000):
        passive_step(sim, 1e-3)
        if k % 100 == 0:
            worst = np.maximum(worst, [sim.grasps.error.max(), sim.grasps.angle.max()])
    assert worst[0] < 1e-6 and worst[1] < 1e-6, worst


# -- the mission --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def transport_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("transport")
    proc = run_cli("run", TRANSPORT, "--out", out, "--force", timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out, json.loads((out / "summary.json").read_text()), dict(np.load(out / "log.npz"))


def test_transport_mission_meets_its_figures(transport_run):
    """After the 10-s transient: object position error <= 10 mm, attitude error <= 0.5 deg,
    constraint violation <= 1e-6 m over the whole run, no actuator saturated."""
    out, summary, log = transport_run
    assert summary["status"] == "completed"
    assert summary["object_position_error"]["max"] <= 0.010
    assert summary["object_attitude_error_deg"]["max"] <= 0.5
    assert summary["constraint_error_max"] <= 1e-6
    for name in ("phoenix", "eelume"):
        assert summary["robots"][name]["saturated_fraction"] == 0.0
    # the figures are recomputed here from the raw log
    t = log["t"]
    after = t >= summary["transient"]
    err = np.linalg.norm(log["object.pos"] - log["object.pos_d"], axis=1)[after]
    assert err.max() == pytest.approx(summary["object_position_error"]["max"], rel=1e-9)
    assert (out / "fig11_transport.png").is_file()


def test_without_the_internal_wrench_term_eelume_saturates(tmp_path):
    """The behaviour docs/transport.md explains: with the internal-wrench term off, the robots'
    integral actions build up an internal twist of the pipe that Eelume's joints cannot hold."""
    out = tmp_path / "off"
    off = ("--set", "cooperation.internal_force.gain=0", "--set", "cooperation.internal_force.moment_gain=0")
    proc = run_cli("run", TRANSPORT, "--out", out, "--no-plots", "--duration", "20", *off)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robots"]["eelume"]["saturated_fraction"] > 0.5
    assert summary["robots"]["phoenix"]["saturated_fraction"] == 0.0


def test_transport_log_keys(transport_run):
    _, _, log = transport_run
    n = log["t"].size
    shapes = {"object.pos": 3, "object.pos_d": 3, "object.quat": 4, "object.quat_d": 4,
              "phoenix.grasp_wrench": 6, "eelume.grasp_wrench": 6, "constraint_error": 2, "internal_force": 1}
    for key, cols in shapes.items():
        assert log[key].shape == (n, cols), key
    np.testing.assert_allclose(np.linalg.norm(log["object.quat"], axis=1), 1.0, atol=1e-12)
    # the set-point: 3 m north, 1 m east, 30 deg of yaw, reached by the end
    np.testing.assert_allclose(log["object.pos"][-1], [3.0, 1.0, 5.0], atol=0.02)
    yaw = np.degrees(2 * np.arctan2(log["object.quat"][-1, 3], log["object.quat"][-1, 0]))
    assert yaw == pytest.approx(30.0, abs=0.5)


def test_transport_export_names_the_object_columns(transport_run, tmp_path):
    """CSV: the object's and the grasps' columns with names and units; MCAP: the object's frame
    on /tf at its logged pose."""
    out, _, log = transport_run
    proc = run_cli("export", out, "--format", "csv", "--out", tmp_path / "csv")
    assert proc.returncode == 0, proc.stderr
    header = (tmp_path / "csv" / "mission.csv").read_text().splitlines()[0]
    for col in ("object.quat.eta [-]", "object.nu.r [rad/s]", "constraint_error.grasp1 [m]",
                "internal_force.pair0 [N]", "object.pos.z [m]"):
        assert f'"{col}"' in header, col
    assert '"eelume.grasp_wrench.M_z [Nm]"' in (tmp_path / "csv" / "eelume.csv").read_text().splitlines()[0]
    mcap = tmp_path / "mission.mcap"
    proc = run_cli("export", out, "--format", "mcap", "--out", mcap)
    assert proc.returncode == 0, proc.stderr
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    reader = make_reader(mcap.open("rb"), decoder_factories=[DecoderFactory()])
    for _, _, message, decoded in reader.iter_decoded_messages(topics=["/tf"]):
        frames = {tf.child_frame_id: tf for tf in decoded.transforms}
        i = int(np.argmin(np.abs(log["t"] - message.log_time * 1e-9)))
        obj = frames["object"]
        np.testing.assert_allclose([obj.translation.x, obj.translation.y, obj.translation.z],
                                   log["object.pos"][i], atol=1e-12)
        w = log["object.quat"][i]
        np.testing.assert_allclose([obj.rotation.w, obj.rotation.x, obj.rotation.y, obj.rotation.z], w,
                                   atol=1e-12)
        assert "object_reference" in frames


# -- bad input ----------------------------------------------------------------------------------------
def write_mission(tmp_path: Path, edit) -> Path:
    """transport.yaml with ``edit(data)`` applied, its paths made absolute."""
    data = yaml.safe_load(TRANSPORT.read_text())
    data["object"]["path"] = str(ROOT / "objects" / "pipe")
    for r in data["robots"].values():
        r["path"] = str(ROOT / "robots" / Path(r["path"]).name)
    edit(data)
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def write_object(tmp_path: Path, mass: float) -> Path:
    src = ROOT / "objects" / "pipe"
    dst = tmp_path / "pipe"
    dst.mkdir()
    (dst / "robot.yaml").write_text((src / "robot.yaml").read_text())
    (dst / "pipe.urdf").write_text((src / "pipe.urdf").read_text().replace('<mass value="65.0"/>',
                                                                          f'<mass value="{mass}"/>'))
    return dst


def _grasp_link(d):
    d["object"]["grasps"]["eelume"] = "grasp_eel"


def _grasp_robot(d):
    d["object"]["grasps"]["rov"] = "pipe"


def _no_ee_task(d):
    d["robots"]["eelume"]["tasks"] = [[{"type": "base_attitude", "axes": ["pitch"], "gain": 0.3}]]


def _rk4(d):
    d["simulation"]["integrator"] = "rk4"


def _held_pose(d):
    d["robots"]["phoenix"]["initial"]["rpy_deg"] = [0.0, 0.0, 90.0]


def _same_point(d):
    d["object"]["grasps"]["eelume"] = "grasp_phoenix"


def _short_stabilisation(d):
    d["object"]["stabilisation_time"] = 0.004  # 4 dt


def _robot_named_object(d):
    d["robots"]["object"] = d["robots"].pop("eelume")


def _orientation(d):
    d["robots"]["eelume"]["tasks"][0][0]["orientation"] = {"rpy_deg": [0.0, 0.0, -90.0]}


@pytest.mark.parametrize("edit, key, words", [
    (_grasp_link, "object.grasps.eelume", "not a link of the object"),
    (_grasp_robot, "object.grasps.rov", "not a robot of the mission"),
    (_no_ee_task, "cooperation.robots", "no end_effector_configuration task"),
    (_rk4, "simulation.integrator", "'euler' step only"),
    (_held_pose, "robots.phoenix.initial.rpy", "follows from its grasp"),
    (_orientation, "cooperation.robots", "attitude reference comes from the grasp"),
    (_robot_named_object, "robots.object", "names the carried object"),
    (_same_point, "object.grasps.eelume", "same point of the object"),
    (_short_stabilisation, "object.stabilisation_time", "not more than 4 dt"),
])
def test_bad_transport_mission_is_one_line(tmp_path, edit, key, words):
    path = write_mission(tmp_path, edit)
    proc = run_cli("run", path, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert str(path) in lines[0] and key in lines[0] and words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_a_step_too_long_for_the_stabilisation_is_one_line(tmp_path):
    """--dt after the file was read: the default T_c follows the step (10 dt), a given one is
    checked against it."""
    path = write_mission(tmp_path, lambda d: d["object"].update(stabilisation_time=0.02))
    proc = run_cli("run", path, "--out", tmp_path / "out", "--dt", "0.005", "--duration", "0.1")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "object.stabilisation_time" in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()
    proc = run_cli("run", TRANSPORT, "--out", tmp_path / "ok", "--dt", "0.005", "--duration", "0.1",
                   "--no-plots")
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("mass", [0.0, -5.0])
def test_object_without_mass_is_one_line(tmp_path, mass):
    obj = write_object(tmp_path, mass)
    path = write_mission(tmp_path, lambda d: d["object"].update(path=str(obj)))
    proc = run_cli("run", path, "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "mass" in lines[0], lines[0]
