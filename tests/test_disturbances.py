"""Disturbances and plant mismatch (mission keys, also what campaigns vary): a Gauss-Markov
current, scale factors on the plant, actuator faults; each against an independent truth."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from oracles import OracleLoop, dynamics_terms
from test_loop import lone_pid_data, run, write

from uvms.app.mission import load_mission
from uvms.exceptions import MissionError
from uvms.model.dynamics import dynamics
from uvms.model.kinematics import update
from uvms.model.robot import Mismatch, load_robot
from uvms.model.water import Water, water_at

ROBOTS = ["robots/phoenix", "robots/eelume"]


def test_gauss_markov_current_has_the_stated_statistics():
    """Mean, stationary standard deviation and lag-one correlation phi = exp(-T_s/T_c) of a long
    draw, within about four standard errors (the draw is seeded: this is not flaky)."""
    mean, std, tc, ts = np.array([0.3, -0.1, 0.02]), np.array([0.1, 0.05, 0.01]), 20.0, 0.5
    w = Water.gauss_markov(mean, std, tc, ts, 2.0e5, np.random.default_rng(7))
    x = w.samples
    phi = np.exp(-ts / tc)
    n_eff = len(x) * (1 - phi) / (1 + phi)  # effective sample size of an AR(1) process
    np.testing.assert_allclose(x.mean(axis=0), mean, atol=4 * (std / np.sqrt(n_eff)).max())
    np.testing.assert_allclose(x.std(axis=0), std, rtol=4 / np.sqrt(n_eff / 2))
    d = x - mean
    lag1 = (d[1:] * d[:-1]).mean(axis=0) / d.var(axis=0)
    np.testing.assert_allclose(lag1, phi, atol=4 * np.sqrt((1 - phi**2) / len(x)))


def test_the_current_is_linear_between_samples_with_the_segment_slope():
    w = Water.gauss_markov([0.2, 0.0, 0.0], [0.1, 0.1, 0.1], 5.0, 0.1, 3.0, np.random.default_rng(1))
    for t in (0.0, 0.05, 0.1, 1.234, 2.95):
        water_at(w.ref, t)
        i = int(np.floor(t / 0.1))
        np.testing.assert_allclose(w.vc, w.velocity(t)[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(w.ac, (w.samples[i + 1] - w.samples[i]) / 0.1, rtol=1e-12)
    water_at(w.ref, 1e3)  # after the last sample: held
    np.testing.assert_array_equal(w.vc, w.samples[-1])
    assert not w.ac.any()


@pytest.mark.parametrize("path", ROBOTS)
def test_a_mismatched_plant_scales_each_term_as_the_oracle(path):
    """M and h of a plant with every factor changed, against the oracle's terms scaled one by
    one (rigid-body terms are linear in the inertial parameters)."""
    rb = load_robot(path)
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(rb.model, rb.model.lowerPositionLimit.clip(-2, 2),
                                rb.model.upperPositionLimit.clip(-2, 2))
    v = rng.normal(0, 0.3, rb.nv)
    scale = Mismatch(added_mass=1.2, damping=0.7, mass=1.1, buoyancy=0.9)
    vc = np.array([0.2, -0.1, 0.05])
    plant = rb.new_plant(q.copy(), v.copy(), mismatch=scale)
    plant.vc[:] = vc
    update(plant.kin.ref)
    dynamics(plant.ref)
    ref = dynamics_terms(rb, q, v, vc, scale=scale)
    nominal = dynamics_terms(rb, q, v, vc)
    scale_M = np.abs(ref["M"]).max()
    np.testing.assert_allclose(plant.M, ref["M"], rtol=0, atol=1e-10 * scale_M)
    h = ref["coriolis"] + ref["damping"] + ref["restoring"]
    np.testing.assert_allclose(plant.h, h, rtol=0, atol=1e-9 * np.abs(h).max())
    assert np.abs(ref["M"] - nominal["M"]).max() > 0.01 * scale_M  # the factors matter
    # the robot's own nominal workspace is untouched
    np.testing.assert_allclose(rb.mass_matrix(q), nominal["M"], rtol=0, atol=1e-10 * scale_M)


def disturbed_data() -> dict:
    d = lone_pid_data()
    d["environment"]["current"] = {"speed": 0.15, "direction_deg": 30.0, "std": [0.05, 0.05, 0.02],
                                   "time_constant": 2.0, "sample_time": 0.05}
    d["simulation"]["seed"] = 11
    ee = d["robots"]["eelume"]
    ee["plant"] = {"added_mass": 1.15, "damping": 0.8, "mass": 1.05, "buoyancy": 0.98}
    ee["faults"] = [{"actuator": "stern", "time": 0.4, "fraction": 0.3},
                    {"actuator": "heave_1", "time": 0.7, "fraction": 0.0}]
    return d


def test_loop_with_disturbances_agrees_with_the_oracle(tmp_path):
    """A varying current, a mismatched plant and two faults through the whole loop, against
    the oracle loop (its own interpolation of the drawn samples, its own scaled dynamics, its
    own fault limits), to the lone-PID tolerances of tests/test_loop.py."""
    path = write(tmp_path, disturbed_data(), "disturbed")
    sim, res = run(path, 1.0)
    assert res.status == "completed"
    ref = OracleLoop(load_mission(path)).run(1.0)
    for key, atol in (("q", 3e-13), ("v", 3e-13), ("u", 6e-11)):
        np.testing.assert_allclose(res.log[f"eelume.{key}"], ref[f"eelume.{key}"], rtol=0, atol=atol,
                                   err_msg=key)
    t, u = res.log["t"], res.log["eelume.u"]
    names = sim.robots["eelume"].robot.actuator_names
    lim = sim.robots["eelume"].robot.actuator_limits
    stern, heave = names.index("stern"), names.index("heave_1")
    assert np.all(np.abs(u[t >= 0.4, stern]) <= 0.3 * lim[stern] + 1e-9)
    assert np.all(u[t >= 0.7, heave] == 0.0)
    assert np.abs(u[t < 0.7, heave]).max() > 0.0
    # the current varies and is logged
    cur = res.log["current"]
    assert np.ptp(cur, axis=0).max() > 0.005
    np.testing.assert_allclose(cur[0, :2], 0.15 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)]),
                               atol=4 * 0.05)
    # the seed decides the draw
    _, again = run(path, 1.0)
    np.testing.assert_array_equal(again.log["current"], cur)
    other = disturbed_data()
    other["simulation"]["seed"] = 12
    _, res2 = run(write(tmp_path, other, "other"), 1.0)
    assert np.abs(res2.log["current"] - cur).max() > 1e-3


@pytest.mark.parametrize("change, key", [
    ({"plant": {"mass": 0.0}}, "robots.eelume.plant.mass"),
    ({"plant": {"stiffness": 1.0}}, "robots.eelume.plant.stiffness"),
    ({"faults": [{"actuator": "surge", "time": 1.0, "fraction": 0.5}]}, "robots.eelume.faults[0].actuator"),
    ({"faults": [{"actuator": "stern", "time": 1.0, "fraction": 1.5}]},
     "robots.eelume.faults[0].fraction"),
])
def test_bad_disturbance_keys_name_the_key(tmp_path, change, key):
    d = lone_pid_data()
    d["robots"]["eelume"].update(change)
    with pytest.raises(MissionError) as exc:
        load_mission(write(tmp_path, d, "bad"))
    assert exc.value.key == key


@pytest.mark.parametrize("current, key", [
    ({"velocity": [0.1, 0, 0], "speed": 0.2}, "environment.current.velocity"),
    ({"std": [0.1, -0.1, 0]}, "environment.current.std"),
    ({"time_constant": 0}, "environment.current.time_constant"),
    ({"sped": 0.1}, "environment.current.sped"),
])
def test_bad_current_names_the_key(tmp_path, current, key):
    d = lone_pid_data()
    d["environment"]["current"] = current
    with pytest.raises(MissionError) as exc:
        load_mission(write(tmp_path, d, "bad"))
    assert exc.value.key == key


NOISE = {"position": 0.01, "attitude_deg": 0.5, "joints_deg": 0.2, "linear_velocity": 0.02,
         "angular_velocity": 0.01, "joint_velocity": 0.005}


def test_loop_with_measurement_noise_agrees_with_the_oracle(tmp_path):
    """The controllers see the noisy state, the plant moves with the true one: the oracle loop,
    fed the logged sensed states of every step, computes its kinematics, tasks, controller and
    B(theta) of the allocation from them, integrates the true state and applies the true B."""
    d = disturbed_data()
    d["simulation"]["log_every"] = 1
    d["robots"]["eelume"]["measurement_noise"] = NOISE
    path = write(tmp_path, d, "noisy")
    _, res = run(path, 0.5)
    assert res.status == "completed"
    lg = res.log
    ref = OracleLoop(load_mission(path), {"eelume": (lg["eelume.q_measured"], lg["eelume.v_measured"])}
                     ).run(0.5)
    for key, atol in (("q", 3e-13), ("v", 3e-13), ("u", 6e-11)):
        np.testing.assert_allclose(lg[f"eelume.{key}"], ref[f"eelume.{key}"], rtol=0, atol=atol, err_msg=key)
    _, quiet = run(write(tmp_path, disturbed_data(), "quiet"), 0.5)
    assert np.abs(quiet.log["eelume.u"][-1] - lg["eelume.u"][::10][-1]).max() > 0.1  # the noise matters


def test_measurement_noise_has_the_stated_statistics(tmp_path):
    d = lone_pid_data()
    d["simulation"]["log_every"] = 1
    d["robots"]["eelume"]["measurement_noise"] = NOISE
    _, res = run(write(tmp_path, d, "noisy"), 2.0)
    lg = res.log
    q, qm, v, vm = lg["eelume.q"], lg["eelume.q_measured"], lg["eelume.v"], lg["eelume.v_measured"]
    n = len(q)
    tol = 4 / np.sqrt(2 * n)  # relative standard error of a standard deviation, four times
    dq = qm - q
    np.testing.assert_allclose(dq[:, :3].std(axis=0), 0.01, rtol=tol)
    np.testing.assert_allclose(dq[:, 7:].std(axis=0), np.deg2rad(0.2), rtol=tol)
    np.testing.assert_allclose((vm - v)[:, :3].std(axis=0), 0.02, rtol=tol)
    np.testing.assert_allclose((vm - v)[:, 3:6].std(axis=0), 0.01, rtol=tol)
    np.testing.assert_allclose((vm - v)[:, 6:].std(axis=0), 0.005, rtol=tol)
    assert np.abs(dq.mean(axis=0)[:3]).max() < 4 * 0.01 / np.sqrt(n)
    # attitude: the angle between true and sensed base attitudes is Maxwell-distributed,
    # E[angle^2] = 3 sigma^2
    dots = np.abs(np.sum(q[:, 3:7] * qm[:, 3:7], axis=1))
    angle = 2 * np.arccos(np.clip(dots, -1, 1))
    np.testing.assert_allclose(np.sqrt(np.mean(angle**2)), np.sqrt(3) * np.deg2rad(0.5), rtol=tol)
    np.testing.assert_allclose(np.linalg.norm(qm[:, 3:7], axis=1), 1.0, atol=1e-12)
