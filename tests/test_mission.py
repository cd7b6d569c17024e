"""Mission files and the runner, as a user sees them.

Bad mission files give one line naming the file and the key (exit status 2 through ``uvms run``);
an existing results folder is kept without ``--force``; a short run of the paper mission writes
the results folder of the README ("Missions and results") with a log that obeys eq. (3)-(4),
tau = B(theta) u and the actuator limits, and converges; a diverging run stops with the time, the
robot and the quantity and keeps a partial log marked 'diverged'.

Simulated time across this file: 3 s (paper mission) + 1 s (with figures) + 2 x 0.05 s
(--force) + about 1.5 s at dt = 0.3 s (a handful of steps, the divergence).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT

import uvms.app.runner  # noqa: F401  (imported now, at collection: see test_progress_goes_to_the_current_stderr)
from uvms.app.cli import main
from uvms.app.mission import load_mission
from uvms.app.plots import FIGURES
from uvms.control.tasks import TASK_TYPES
from uvms.exceptions import ConfigError, MissionError

PAPER = ROOT / "config" / "missions" / "paper.yaml"
SHORT = 3.0  # [s] the converging run
L_OFFSET = 0.3 * np.sqrt(3.0)  # [m] initial |L - L_d| of paper.yaml (0.3 m in x, y and z)


def paper_data() -> dict:
    """paper.yaml as data (anchors and merges resolved), robot paths made absolute."""
    data = yaml.safe_load(PAPER.read_text())
    for r in data["robots"].values():
        r["path"] = str((PAPER.parent / r["path"]).resolve())
    return data


def write_mission(folder: Path, mutate=None, name: str = "mission.yaml") -> Path:
    data = paper_data()
    if mutate is not None:
        mutate(data)
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("uvms:")]


# -- bad mission files -------------------------------------------------------------------------
def _set(path: list, value):
    def mutate(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return mutate


def _swap_coop_schedule(d):
    s = d["cooperation"]["schedule"]
    s[1], s[2] = s[2], s[1]


def _zero_quaternion(d):
    entry = d["robots"]["phoenix"]["tasks"][0][0]["orientation"]["schedule"][1]
    entry.pop("rpy_deg")
    entry["quaternion"] = [0.0, 0.0, 0.0, 0.0]


def _typo(path: list, wrong: str):
    def mutate(d):
        node = d
        for k in path:
            node = node[k]
        right = {"taget": "target", "integrater": "integrator"}[wrong]
        node[wrong] = node.pop(right, 0.0)
    return mutate


P_TASKS = ["robots", "phoenix", "tasks"]
BAD = [
    ("unknown-task-type", _set(P_TASKS + [1, 0, "type"], "base_atitude"),
     "robots.phoenix.tasks[1][0].type", ["base_atitude", "did you mean 'base_attitude'", *TASK_TYPES]),
    ("unknown-controller", _set(["robots", "eelume", "controller", "type"], "agtsa"),
     "robots.eelume.controller.type", ["'agtsa'", "did you mean 'agsta'", "'pid'"]),
    ("ee-gain-length", _set(P_TASKS + [0, 0, "gain"], [0.5] * 5),
     "robots.phoenix.tasks[0][0].gain", ["6", "5"]),
    ("base-gain-length", _set(P_TASKS + [1, 0, "gain"], [3.0, 3.0, 3.0]),
     "robots.phoenix.tasks[1][0].gain", ["2", "3"]),
    ("controller-gain-length", _set(["robots", "eelume", "controller", "beta"], [80.0] * 9),
     "robots.eelume.controller.beta", ["10", "9"]),
    ("cooperation-robot", _set(["cooperation", "robots"], ["phoenix", "eelum"]),
     "cooperation.robots", ["'eelum'", "eelume"]),
    ("schedule-unsorted", _swap_coop_schedule, "cooperation.schedule[2].t", ["increasing"]),
    ("ee-schedule-unsorted",
     _set(["robots", "eelume", "tasks", 0, 0, "orientation", "schedule", 2, "t"], 30.0),
     "robots.eelume.tasks[0][0].orientation.schedule[2].t", ["increasing", "30"]),
    ("schedule-negative", _set(["cooperation", "schedule", 1, "t"], -5.0), "cooperation.schedule[1].t",
     ["-5"]),
    ("dt-zero", _set(["simulation", "dt"], 0.0), "simulation.dt", ["> 0"]),
    ("dt-negative", _set(["simulation", "dt"], -0.001), "simulation.dt", ["> 0"]),
    ("duration-zero", _set(["simulation", "duration"], 0.0), "simulation.duration", ["> 0"]),
    ("duration-negative", _set(["simulation", "duration"], -3.0), "simulation.duration", ["> 0"]),
    ("zero-quaternion", _zero_quaternion, "robots.phoenix.tasks[0][0].orientation.schedule[1].quaternion",
     ["zero quaternion"]),
    ("old-ee-orientation", _set(["robots", "phoenix", "ee_orientation"], {"schedule": []}),
     "robots.phoenix.ee_orientation", ["'orientation' section", "end_effector_configuration"]),
    ("position-in-degrees", _set(P_TASKS + [0, 0, "position"], {"target_deg": [1.0, 2.0, 3.0]}),
     "robots.phoenix.tasks[0][0].position.target_deg", ["not an angle"]),
    ("cooperating-position", _set(P_TASKS + [0, 0, "position"], {"target": [1.0, 2.0, 3.0]}),
     "cooperation.robots", ["phoenix", "comes from the cooperation scheme"]),
    ("model-without-schedule", _set(P_TASKS + [1, 0, "reference_model"], {"natural_frequency": 1.0}),
     "robots.phoenix.tasks[1][0].reference_model", ["schedule"]),
    ("two-end-effector-tasks", _set(P_TASKS + [1], [{"type": "end_effector_configuration", "gain": 0.5}]),
     "robots.phoenix.tasks[1][0].type", ["one end_effector_configuration task"]),
    ("plugin-missing", _set(["plugins"], ["nowhere.py"]), "plugins[0]", ["nowhere.py", "does not exist"]),
    ("plugin-module", _set(["plugins"], ["no_such_module_xyz"]), "plugins[0]", ["no_such_module_xyz"]),
    ("unknown-key-task", _typo(P_TASKS + [1, 0], "taget"), "robots.phoenix.tasks[1][0].taget",
     ["unknown key", "did you mean 'target'"]),
    ("unknown-key-simulation", _typo(["simulation"], "integrater"), "simulation.integrater",
     ["unknown key", "did you mean 'integrator'"]),
]


@pytest.mark.parametrize("mutate, key, fragments", [pytest.param(*c[1:], id=c[0]) for c in BAD])
def test_bad_mission_is_one_line_naming_file_and_key(tmp_path, mutate, key, fragments):
    path = write_mission(tmp_path, mutate)
    with pytest.raises(MissionError) as info:
        load_mission(path)
    msg = str(info.value)
    assert isinstance(info.value, ConfigError)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {key}: "), msg
    for f in fragments:
        assert f in msg, (f, msg)


@pytest.mark.parametrize("mutate, key, fragments", [pytest.param(*c[1:], id=c[0]) for c in BAD[::3]])
def test_bad_mission_through_the_cli(tmp_path, capsys, mutate, key, fragments):
    path = write_mission(tmp_path, mutate)
    out = tmp_path / "out"
    rc = main(["run", str(path), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uvms: error: "), err
    assert str(path) in lines[0] and key in lines[0]
    assert not out.exists()  # nothing is written for a mission that does not load


def test_cooperation_needs_two_different_robots(tmp_path):
    path = write_mission(tmp_path, _set(["cooperation", "robots"], ["phoenix", "phoenix"]))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}: cooperation.robots: ")


def test_missing_mission_file_through_the_cli(tmp_path, capsys):
    rc = main(["run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("uvms: error: ")
    assert "nope.yaml" in err


@pytest.mark.parametrize("option", [
    pytest.param(["--duration", "nan"], id="duration-nan"),
    pytest.param(["--duration", "inf"], id="duration-inf"),
    pytest.param(["--dt", "nan"], id="dt-nan"),
    pytest.param(["--dt", "1.0", "--duration", "0.3"], id="dt-above-duration"),
    pytest.param(["--duration", "0"], id="duration-zero"),
    pytest.param(["--dt", "-0.001"], id="dt-negative"),
])
def test_bad_cli_overrides_are_one_line_errors(tmp_path, capsys, option):
    rc = main(["run", str(PAPER), "--out", str(tmp_path / "out"), "--no-plots", *option])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert len(error_lines(err)) == 1 and error_lines(err)[0].startswith("uvms: error: ")
    assert option[0] in err


def test_progress_goes_to_the_current_stderr(tmp_path, capsys):
    rc = main(["run", str(PAPER), "--out", str(tmp_path / "out"), "--duration", "0.05", "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 0
    assert "real-time factor" in err and "0.05" in err


def test_plot_of_a_folder_that_is_not_a_results_folder(tmp_path, capsys):
    rc = main(["plot", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("uvms: error: ")


# -- the results folder ------------------------------------------------------------------------
def test_existing_output_folder_needs_force(tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    keep = out / "notes.txt"
    keep.write_text("precious")
    stale = out / "summary.json"
    stale.write_text('{"status": "stale"}')
    rc = main(["run", str(PAPER), "--out", str(out), "--duration", "0.05", "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 1 and lines[0].startswith("uvms: error: ") and "--force" in lines[0]
    assert str(out) in lines[0]
    assert keep.read_text() == "precious" and stale.read_text() == '{"status": "stale"}'
    assert not (out / "log.npz").exists()

    rc = main(["run", str(PAPER), "--out", str(out), "--duration", "0.05", "--no-plots", "--force"])
    capsys.readouterr()
    assert rc == 0
    assert (out / "log.npz").is_file()
    summary = json.loads(stale.read_text())
    assert summary["status"] == "completed" and summary["simulated_time"] == pytest.approx(0.05)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """uvms run paper.yaml --duration 3 --no-plots: (folder, exit status, log, summary)."""
    out = tmp_path_factory.mktemp("paper") / "results"
    rc = main(["run", str(PAPER), "--out", str(out), "--duration", str(SHORT), "--no-plots"])
    with np.load(out / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    return out, rc, log, json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def robots():
    m = load_mission(PAPER)
    return {name: s.robot for name, s in m.robots.items()}


README_KEYS = ("t", "P", "L", "P_d", "L_d", "P_set", "L_set")
ROBOT_KEYS = ("q", "v", "ee_pos", "ee_pos_d", "ee_quat", "ee_quat_d", "rpy", "tau", "u", "u_cmd", "sigma",
              "k1", "zeta_d")


def test_short_run_writes_the_results_folder(short_run, robots):
    out, rc, log, summary = short_run
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["log.npz", "mission.yaml", "summary.json"]
    names = set(robots)
    expected = set(README_KEYS) | {f"{r}.{k}" for r in names for k in ROBOT_KEYS}
    assert expected <= set(log)
    # 100 Hz (dt 1 ms, log_every 10) from 0 to 3 s inclusive
    t = log["t"]
    n = int(round(SHORT / 0.01)) + 1
    assert t.shape == (n,) and t[0] == 0.0 and t[-1] == pytest.approx(SHORT)
    assert np.allclose(np.diff(t), 0.01)
    for k in README_KEYS[1:]:
        assert log[k].shape == (n, 3), k
    for name, rb in robots.items():
        shapes = {"q": rb.nq, "v": rb.nv, "ee_pos": 3, "ee_pos_d": 3, "ee_quat": 4, "ee_quat_d": 4, "rpy": 3,
                  "tau": rb.nv, "u": rb.n_actuators, "u_cmd": rb.n_actuators, "sigma": rb.nv, "k1": rb.nv,
                  "zeta_d": rb.nv}
        for k, size in shapes.items():
            assert log[f"{name}.{k}"].shape == (n, size), (name, k)
            assert np.all(np.isfinite(log[f"{name}.{k}"])), (name, k)
        # standalone quaternions in the log are unit, scalar first with eta >= 0
        for k in ("ee_quat", "ee_quat_d"):
            assert np.allclose(np.linalg.norm(log[f"{name}.{k}"], axis=1), 1.0, atol=1e-9)
            assert np.all(log[f"{name}.{k}"][:, 0] >= 0)

    assert summary["status"] == "completed"
    assert summary["simulated_time"] == pytest.approx(SHORT) and summary["samples"] == n
    assert summary["wall_time"] > 0 and summary["real_time_factor"] > 0
    assert {"P_error", "L_error"} <= set(summary)
    assert set(summary["robots"]) == names
    for name, rb in robots.items():
        s = summary["robots"][name]
        for key in ("ee_position_error", "ee_orientation_error_deg", "peak_thrust", "peak_thrust_fraction",
                    "peak_torque", "peak_torque_fraction", "min_joint_limit_distance_deg",
                    "sigma_inside_alpha_fraction", "input_total_variation_per_s",
                    "base_rpy_deg_before_events"):
            assert key in s, (name, key)
        # the figures are those of the log
        u = np.abs(log[f"{name}.u"]).max(axis=0)
        joint = np.array([a.startswith("joint ") for a in rb.actuator_names])
        assert s["peak_thrust"] == pytest.approx(u[~joint].max())
        assert s["peak_torque"] == pytest.approx(u[joint].max())
        assert s["peak_torque_fraction"] == pytest.approx((u / rb.actuator_limits)[joint].max())
        theta = log[f"{name}.q"][:, 7:]
        margin = np.minimum(theta - rb.joint_lower, rb.joint_upper - theta).min()
        assert s["min_joint_limit_distance_deg"] == pytest.approx(np.degrees(margin))
        assert s["k1_final"] == pytest.approx(log[f"{name}.k1"][-1].tolist())


def test_written_mission_reloads(short_run):
    out, _, _, _ = short_run
    again = load_mission(out / "mission.yaml")
    orig = load_mission(PAPER)
    assert again.duration == SHORT and again.dt == orig.dt
    assert set(again.robots) == set(orig.robots)
    for name, s in orig.robots.items():
        r = again.robots[name]
        assert np.array_equal(r.q0, s.q0)
        assert np.array_equal(r.controller.gains.k1_initial, s.controller.gains.k1_initial)
        assert np.array_equal(r.controller.gains.gamma2, s.controller.gains.gamma2)
        names = lambda setup: [[t.name for t in level] for level in setup.levels]
        assert names(r) == names(s)
    sched = again.schemes[0].rho.schedule
    assert sched.times[1] == 15.0 and np.allclose(sched.values[1][:3], [5.0, 2.0, 1.0])


def test_short_run_obeys_the_cooperative_definitions(short_run, robots):
    _, _, log, _ = short_run
    a, b = "phoenix", "eelume"
    pa, pb = log[f"{a}.ee_pos"], log[f"{b}.ee_pos"]
    assert np.allclose(log["P"], 0.5 * (pa + pb), atol=1e-12)  # eq. (3)
    assert np.allclose(log["L"], pa - pb, atol=1e-12)  # eq. (4)
    # each robot's position reference is P_d +- L_d / 2
    assert np.allclose(log[f"{a}.ee_pos_d"], log["P_d"] + 0.5 * log["L_d"], atol=1e-12)
    assert np.allclose(log[f"{b}.ee_pos_d"], log["P_d"] - 0.5 * log["L_d"], atol=1e-12)
    # before t = 15 s: P_set = 0 and L_set = 2 m along (1, 0, 1)/sqrt(2); the reference model rests there
    L_set = 2.0 * np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    assert np.allclose(log["P_set"], 0.0) and np.allclose(log["L_set"], L_set)
    assert np.allclose(log["P_d"], 0.0, atol=1e-12) and np.allclose(log["L_d"], L_set, atol=1e-12)


def test_short_run_converges(short_run):
    _, _, log, _ = short_run
    t = log["t"]
    e_L = np.linalg.norm(log["L"] - log["L_d"], axis=1)
    e_P = np.linalg.norm(log["P"] - log["P_d"], axis=1)
    assert e_L[0] == pytest.approx(L_OFFSET, abs=1e-5)
    assert e_P[0] == pytest.approx(0.0, abs=1e-5)
    # K_L = 0.5 1/s would give e^-1.5 = 0.22 of the offset at 3 s for a perfect tracker; the
    # dynamics lag a little at first: ask for a factor 2.5 and a steady decrease (every 0.25 s)
    # after 1 s
    assert e_L[-1] < 0.4 * e_L[0]
    assert np.all(np.diff(e_L[t >= 1.0][::25]) < 0)
    assert e_P.max() < 0.2 * L_OFFSET  # the operation point is held while the line closes


def test_short_run_applies_tau_equal_B_u_within_limits(short_run, robots):
    _, _, log, _ = short_run
    n = log["t"].size
    for name, rb in robots.items():
        q, u, u_cmd, tau = (log[f"{name}.{k}"] for k in ("q", "u", "u_cmd", "tau"))
        lim = rb.actuator_limits
        assert np.all(np.abs(u) <= lim * (1 + 1e-12))
        assert np.allclose(u, np.clip(u_cmd, -lim, lim))
        for i in (0, 1, n // 3, n // 2, n - 1):
            B = rb.thrust_matrix(q[i])
            assert np.allclose(B @ u[i], tau[i], rtol=1e-9, atol=1e-9 * np.abs(tau[i]).max()), (name, i)


def test_run_with_figures_and_redraw(tmp_path, capsys):
    out = tmp_path / "with_plots"
    rc = main(["run", str(PAPER), "--out", str(out), "--duration", "1"])
    capsys.readouterr()
    assert rc == 0
    assert not (out / "fig11_transport.png").exists()  # no carried object in the paper's mission
    paper = [n for n in FIGURES if n != "fig11_transport.png"]
    for name in paper:
        p = out / name
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        p.unlink()
    rc = main(["plot", str(out)])
    printed = capsys.readouterr().out.split()
    assert rc == 0
    for name in paper:
        assert (out / name).is_file() and (out / name).stat().st_size > 1000
    assert sorted(Path(p).name for p in printed) == sorted(paper)


# -- divergence --------------------------------------------------------------------------------
def test_divergence_stops_with_time_robot_and_quantity(tmp_path, capsys):
    """dt = 0.3 s with the Table 1 gains: explicit Euler on these dynamics blows up in a few
    steps (speeds of hundreds of m/s or rad/s by t ~ 1.5 s). The gain check warned before the run
    (the joints' k1 limits fall below k1_initial at this dt), then one error line."""
    def mutate(d):
        d["simulation"].update(dt=0.3, duration=3.0, log_every=1)
    path = write_mission(tmp_path, mutate)
    out = tmp_path / "out"
    rc = main(["run", str(path), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert rc != 0 and "Traceback" not in err
    health = [x for x in error_lines(err) if x.startswith(("uvms: health: ", "uvms:   "))]
    lines = [x for x in error_lines(err) if not x.startswith("uvms: warning: ") and x not in health]
    assert len(lines) == 1, err
    assert health[0] == "uvms: health: failed" and "diverged" in health[1]
    assert re.search(r"uvms: warning: robot 'phoenix' dof 'wrist_pitch': k1_initial = 10, above ", err)
    m = re.search(r"diverged at t = ([0-9.]+) s: robot '(\w+)', (.+?);", lines[0])
    assert m, lines[0]
    t_div, robot, quantity = float(m.group(1)), m.group(2), m.group(3)
    assert 0.0 < t_div <= 3.0
    assert robot in ("phoenix", "eelume")
    assert re.search(r"speed|non-finite|NaN", quantity)

    with np.load(out / "log.npz") as f:
        status = str(f["status"])
        t = f["t"]
        q = f[f"{robot}.q"]
    assert status == "diverged"
    assert t.size >= 2 and t[-1] < t_div and np.all(np.isfinite(q))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged"
    assert summary["message"] in lines[0] and f"robot '{robot}'" in summary["message"]
    assert summary["simulated_time"] < t_div


def test_ctrl_c_keeps_the_partial_log_marked_interrupted(tmp_path, monkeypatch):
    """Ctrl-C (KeyboardInterrupt) mid-run: partial log and summary written, status 'interrupted'."""
    import json

    from uvms.app import runner
    from uvms.app.runner import SimulationStopped, run_mission
    from uvms.sim.simulation import Simulation

    run = Simulation.run

    def run_then_interrupt(self, progress=None, on_sample=None):
        def sample(t, sim):
            if t >= 0.2:
                raise KeyboardInterrupt
        return run(self, progress, sample)

    monkeypatch.setattr(runner.Simulation, "run", run_then_interrupt)
    out = tmp_path / "out"
    with pytest.raises(SimulationStopped) as info:
        run_mission(PAPER, out, duration=1.0, plots=False, quiet=True)
    assert info.value.status == "interrupted" and "interrupted" in str(info.value)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    with np.load(out / "log.npz") as f:
        assert 0.2 <= f["t"][-1] < 0.25 and str(f["status"]) == "interrupted"


def test_a_log_that_would_not_fit_in_memory_is_refused_up_front(tmp_path, capsys):
    """duration 1e7 s at 100 Hz: about 2 TB of log. One line with the estimate, before anything
    is allocated or written."""
    out = tmp_path / "out"
    rc = main(["run", str(PAPER), "--out", str(out), "--duration", "1e7", "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 1 and f"{PAPER}: simulation: the log would take" in lines[0]
    assert "GiB" in lines[0] and "log_every" in lines[0]
    assert not out.exists()
