"""Acceptance: the paper's claims (section 6.4), measured on the full 180-s paper mission.

The mission runs once per session (about 2-3 minutes on this machine class) through the same
entry point as ``uvms run``; every assertion reads the written results folder or its log.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from uvms.app.plots import FIGURES
from uvms.app.runner import run_mission

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config/missions/paper.yaml"


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "results"
    out, summary = run_mission(PAPER, out, quiet=True)
    with np.load(out / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    return out, summary, log


def test_mission_completes_and_writes_everything(paper_run):
    out, summary, log = paper_run
    assert summary["status"] == "completed"
    assert log["t"][-1] == pytest.approx(180.0)
    for name in FIGURES:
        if name == "fig11_transport.png":  # a carried object's figure: the paper has none
            assert not (out / name).exists()
            continue
        assert (out / name).stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["robots"].keys() == {"phoenix", "eelume"}


@pytest.mark.parametrize("robot", ["phoenix", "eelume"])
def test_end_effector_error_within_6_mm_after_transient(paper_run, robot):
    _, summary, _ = paper_run
    assert summary["robots"][robot]["ee_position_error"]["max"] <= 6e-3


def test_operation_point_and_virtual_line_track_their_references(paper_run):
    _, summary, _ = paper_run
    assert summary["P_error"]["max"] <= 6e-3
    assert summary["L_error"]["max"] <= 6e-3


def test_eelume_uses_at_most_a_quarter_of_thrust_and_half_of_torque_after_transient(paper_run):
    _, summary, log = paper_run
    after = log["t"] > 10.0
    names = summary["robots"]["eelume"]["actuator_names"]
    u = np.abs(log["eelume.u"][after])
    thr = np.array([not n.startswith("joint ") for n in names])
    assert u[:, thr].max() <= 15.0
    assert u[:, ~thr].max() <= 8.5
    assert summary["robots"]["eelume"]["peak_thrust_after_transient"] == pytest.approx(u[:, thr].max())


def test_joint_angles_stay_within_limits(paper_run):
    _, summary, _ = paper_run
    for name in ("phoenix", "eelume"):
        assert summary["robots"][name]["min_joint_limit_distance_deg"] > 0.0


def test_phoenix_pitch_returns_to_zero_while_roll_need_not(paper_run):
    """Section 6.4: base pitch converges to zero, roll does not (the end-effector roll set-point of
    the 60-s step can only be reached by rolling the base: the arm has y-joints only)."""
    _, summary, log = paper_run
    t = log["t"]
    rpy = np.rad2deg(log["phoenix.rpy"])
    for t_at in (14.9, 119.9):  # the references have settled before the 15-s and 120-s steps
        i = np.searchsorted(t, t_at) - 1
        assert abs(rpy[i, 1]) < 0.1, f"pitch {rpy[i, 1]:.2f} deg at t = {t[i]:.1f} s"
    # ... after having left zero during the steps (the check is not vacuous)
    assert np.abs(rpy[(t > 15) & (t < 120), 1]).max() > 0.5
    assert abs(rpy[-1, 1]) < 0.1  # the 1-m virtual line has closed by 164.5 s
    i = np.searchsorted(t, 119.9) - 1
    assert abs(rpy[i, 0]) > 2.0, f"roll {rpy[i, 0]:.2f} deg"


def test_the_references_settle_before_the_next_event(paper_run):
    """The steps of Figures 1-2 complete: P_d within 1 cm of (5, 2, 1) m before 60 s, |L_d| within
    1 cm of 5 m and of 1 m before 120 and 180 s, each attitude reference within 0.1 deg of its
    set-point before the next attitude step (measured: 0.0 cm, 5.000 and 1.000 m; 0.000 deg for
    Phoenix, 0.008 and 0.013 deg for Eelume)."""
    import pinocchio as pin

    from uvms.model.conventions import quat_to_matrix, rpy_to_quat

    _, _, log = paper_run
    t = log["t"]

    def at(key, when):
        return log[key][np.searchsorted(t, when) - 1]

    assert np.linalg.norm(at("P_d", 59.99) - [5.0, 2.0, 1.0]) < 0.01
    assert abs(np.linalg.norm(at("L_d", 119.99)) - 5.0) < 0.01
    assert abs(np.linalg.norm(at("L_d", 179.99)) - 1.0) < 0.01
    steps = (("phoenix", 179.99, (5.0, -20.0, 100.0)), ("eelume", 119.99, (0.0, 10.0, 10.0)),
             ("eelume", 179.99, (0.0, -10.0, -5.0)))
    for robot, when, rpy_deg in steps:
        R_d = quat_to_matrix(at(f"{robot}.ee_quat_d", when))
        R_set = quat_to_matrix(rpy_to_quat(np.deg2rad(rpy_deg)))
        assert np.rad2deg(np.linalg.norm(pin.log3(R_d.T @ R_set))) < 0.1, (robot, when)


def test_eelumes_thrust_matrix_stays_well_conditioned_and_the_summary_says_its_worst(paper_run):
    """B_E(theta) full rank along the mission: the condition number of its base rows (thrusters
    -> base wrench) at most 50; summary.json's worst equals the oracle's B_E there (measured:
    17.9 at t = 163.2 s)."""
    import oracles

    from uvms import load_robot

    _, summary, log = paper_run
    worst = summary["robots"]["eelume"]["thrust_condition"]
    assert summary["robots"]["phoenix"].get("thrust_condition") is None  # B_P = I
    assert worst["max"] <= 50.0 and worst["samples"] == 2000
    robot = load_robot(ROOT / "robots/eelume")
    q = log["eelume.q"][np.searchsorted(log["t"], worst["at_t"])]
    B = oracles.thrust_matrix(robot, q)
    assert np.linalg.cond(B[:6, :6]) == pytest.approx(worst["max"], rel=1e-9)


def test_every_sliding_surface_inside_alpha_99_percent_of_the_time_after_the_transient(paper_run):
    _, summary, _ = paper_run
    for name in ("phoenix", "eelume"):
        assert min(summary["robots"][name]["sigma_inside_alpha_fraction"]["per_dof"]) >= 0.99, name


def test_eelume_within_a_quarter_of_thrust_and_half_of_torque_from_1_s_on(paper_run):
    """Section 6.4's "at most 1/4 of its thrust and half its joint torque", from 1 s on (measured:
    12.3 N, 2.33 Nm). Before 1 s the paper's 0.3-m initial offset makes Table 1's integral channel
    drive the joints to 17 Nm within 8 ms (docs/paper-reproduction.md gives the closed form); the
    thrusters peak at 27.4 N and never saturate."""
    _, summary, log = paper_run
    names = summary["robots"]["eelume"]["actuator_names"]
    u = np.abs(log["eelume.u"][log["t"] >= 1.0])
    thr = np.array([not n.startswith("joint ") for n in names])
    assert u[:, thr].max() <= 15.0 and u[:, ~thr].max() <= 8.5


def test_sliding_surfaces_inside_alpha_most_of_the_time_and_no_chattering(paper_run):
    _, summary, _ = paper_run
    for name in ("phoenix", "eelume"):
        r = summary["robots"][name]
        assert r["sigma_inside_alpha_fraction"]["joints"] > 0.99
        # total variation per second of each input, relative to its limit: a chattering input
        # (sign flips at the sampling rate) would give O(1000)/s
        assert r["input_total_variation_per_s"]["max_relative_to_limit"] < 1.0
        # and k1 adapted (eq. 34a) without reaching the sampled-stability limit (docs/control.md)
        assert r["gain_warnings"] == []


@pytest.fixture(scope="module")
def earlier_layout_run(tmp_path_factory):
    """The paper mission flown with Eelume's thruster layout from before December 2026
    (tools/eelume_layouts.py's ``base_link_pods``) and that layout's K_p = K_theta = 1, as
    docs/paper-reproduction.md measured it, by this uvms."""
    sys.path.insert(0, str(ROOT / "tools"))
    import eelume_layouts

    d = tmp_path_factory.mktemp("earlier_layout")
    folder = eelume_layouts.write_layout(d / "eelume", eelume_layouts.LAYOUTS["base_link_pods"][1])
    sets = {"robots.eelume.path": str(folder), "robots.eelume.controller.K_p": 1.0,
            "robots.eelume.controller.K_theta": 1.0}
    return run_mission(PAPER, d / "results", quiet=True, plots=False, sets=sets)[1]


def test_the_inputs_chatter_no_more_than_with_the_earlier_eelume_layout(paper_run, earlier_layout_run):
    """The chattering figure (total variation per second of the logged inputs, relative to their
    limits) no worse than with the layout before December 2026, both flown here by the same code
    and compared as computed. docs/paper-reproduction.md states them to two digits: 0.085 and
    0.0020 now, 0.096 and 0.0020 before. Phoenix's joint figures depend on which phases of its
    4-step steady cycle the 100-Hz log samples, which round-off shifts (measured with uvms/ as at
    bf133af: now 0.0854 and 0.00198, before 0.0963 and 0.00228; at 0c2fc2a Phoenix's was 0.00202
    now): the raw figures, not rounded ones, are compared, each with its earlier layout's."""
    _, summary, _ = paper_run
    assert summary["status"] == earlier_layout_run["status"] == "completed"
    for name in ("phoenix", "eelume"):
        now, before = (s["robots"][name]["input_total_variation_per_s"]["max_relative_to_limit"]
                       for s in (summary, earlier_layout_run))
        assert now <= before, (name, now, before)
    assert summary["robots"]["eelume"]["input_total_variation_per_s"]["max_relative_to_limit"] <= 0.096


@pytest.fixture(scope="module")
def pid_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_pid") / "results"
    out, summary = run_mission(ROOT / "config/missions/paper_pid.yaml", out, quiet=True, plots=False)
    return out, summary


def test_the_pid_baseline_completes_and_tracks(pid_run):
    """config/missions/paper_pid.yaml: the paper mission with PID on both robots (gains from
    tools/tune_pid.py, omega = 3 / 6 rad/s for Phoenix, 2 / 4 for Eelume). Measured: end-effector
    errors after the transient 3.40 mm (Phoenix) and 3.79 mm (Eelume), against AGSTA's 5.41 and
    2.00 mm."""
    _, summary = pid_run
    assert summary["status"] == "completed"
    for name in ("phoenix", "eelume"):
        r = summary["robots"][name]
        assert r["controller"] == "pid" and "integrator_frozen_fraction" in r
        assert r["ee_position_error"]["max"] <= 6e-3
        assert r["min_joint_limit_distance_deg"] > 0.0


def test_compare_tabulates_agsta_against_pid(paper_run, pid_run, tmp_path):
    from uvms.app.compare import compare

    text = compare([paper_run[0], pid_run[0]], tmp_path / "cmp")
    assert (tmp_path / "cmp" / "comparison.png").stat().st_size > 10_000
    assert (tmp_path / "cmp" / "comparison.md").read_text().endswith(text)
    row = next(line for line in text.splitlines() if line.startswith("| ee max [mm]"))
    cells = [c.strip() for c in row.split("|")[2:4]]
    want = [paper_run[1]["robots"]["phoenix"]["ee_position_error"]["max"] * 1e3,
            pid_run[1]["robots"]["phoenix"]["ee_position_error"]["max"] * 1e3]
    assert [float(c) for c in cells] == pytest.approx(want, rel=1e-2)
    diff = float(row.split("|")[4].split("(")[0])  # the PID run against the first, AGSTA
    assert diff == pytest.approx(want[1] - want[0], rel=1e-2, abs=1e-3)
    assert "(agsta)" in text and "(pid)" in text


def _e(value: float, n: int) -> list[float]:
    return [value] * n


# Table 1 and section 6.3 as printed, transcribed here from the paper independently of the mission
# file; Eelume's lambda prints [0.01 e_3, 5 e_3, 10 e_(3+n)], three entries too many for 6 + n: we
# read 10 e_n (docs/paper-reproduction.md).
TABLE_1 = {
    "phoenix": {"beta": _e(80.0, 9), "lam": _e(0.1, 6) + _e(10.0, 3), "gamma1": _e(1.0, 9),
                "omega1": _e(2.0, 9), "gamma2": _e(4e-7, 3) + _e(8e-9, 3) + _e(4e-10, 3),
                "omega2": _e(2.0, 9), "alpha_m": _e(5e-3, 6) + _e(5e-6, 3),
                "k1_initial": _e(500.0, 6) + _e(10.0, 3)},
    "eelume": {"beta": _e(80.0, 10), "lam": _e(0.01, 3) + _e(5.0, 3) + _e(10.0, 4), "gamma1": _e(1.0, 10),
               "omega1": _e(2.0, 10), "gamma2": _e(4e-10, 3) + _e(8e-9, 3) + _e(4e-10, 4),
               "omega2": _e(2.0, 10), "alpha_m": _e(5e-3, 6) + _e(5e-6, 4), "k1_initial": _e(1.0, 10)},
}


@pytest.mark.parametrize("robot", ["phoenix", "eelume"])
def test_every_table_1_gain_as_printed(robot):
    from uvms.app.mission import load_mission

    gains = load_mission(PAPER).robots[robot].controller.gains
    for name, want in TABLE_1[robot].items():
        assert np.array_equal(getattr(gains, name), want), name
    assert np.array_equal(gains.K_o, [1.0, 1.0, 1.0])  # eq. (33b): K_o = I


def test_eelumes_thrusters_are_distributed_and_give_each_moment_a_lever(paper_run):
    """Section 6.1: Eelume's thrusters are "distributed along its links", so B_E depends on the
    joints (along the mission its entries move by up to 0.69). Along the mission, a pure yaw or
    pitch moment with every thruster within 60 N reaches more than one joint's 17 Nm (a joint at
    its limit reacts on the base, and the thrusters must balance it), and a pure roll moment more
    than the 2-cm metacentric restoring moment at 90 deg of roll, m g z_g (the thrusters can hold
    any roll). Measured: yaw 52 Nm, pitch 92 Nm, roll 14 Nm; the layout before December 2026
    gave 12 Nm of yaw and 7 Nm of roll."""
    import oracles

    from uvms import load_robot

    _, _, log = paper_run
    robot = load_robot(ROOT / "robots/eelume")
    assert len({t.link for t in robot.description.thrusters}) >= 2
    n = robot.n_thrusters
    least = np.full(6, np.inf)
    Bs = [oracles.thrust_matrix(robot, q)[:6, :n] for q in log["eelume.q"][::50]]
    assert max(np.abs(B - Bs[0]).max() for B in Bs) > 0.1  # B_E(theta) moves with the joints
    for B in Bs:
        least = np.minimum(least, 1.0 / np.abs(np.linalg.inv(B * robot.actuator_limits[:n])).max(axis=0))
    mass = sum(robot.model.inertias[i].mass for i in range(1, robot.model.njoints))
    restoring_90deg = mass * 9.81 * 0.02  # each link's CG 2 cm below its CB (docs/physics.md)
    assert least[5] > 17.0 and least[4] > 17.0, least
    assert least[3] > restoring_90deg, (least, restoring_90deg)
