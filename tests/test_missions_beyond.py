"""Missions beyond the paper: a lone robot, and N robots cooperating through an operation point
and N - 1 virtual lines (uvms/control/cooperation/virtual_lines.py).

Simulated time in this file: 180 s twice (the paper mission with both schemes), 180 s (three
robots), 150 + 120 s (the lone robots), each a few seconds of wall time.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_viewer import animation, has_object, page_commands

from uvms.app.cli import main
from uvms.app.mission import load_mission
from uvms.control.cooperation.virtual_lines import coupling_matrix, edges
from uvms.exceptions import MissionError
from uvms.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "config" / "missions"


def paper_data() -> dict:
    return yaml.safe_load((MISSIONS / "paper.yaml").read_text().replace("../../", f"{ROOT}/"))


def as_n_scheme(data: dict) -> dict:
    """The paper mission with its cooperation written for the N-robot scheme: the same gains,
    reference model and set-points (L_d = |L| times the normalised line direction)."""
    c = data["cooperation"]
    d = np.array(c["line_direction"], dtype=float)
    d = d / np.linalg.norm(d)
    sched, length = [], None
    for e in c["schedule"]:
        length = e.get("L_length", length)
        entry = {"t": e["t"], "lines": [(length * d).tolist()]}
        if "P" in e:
            entry["P"] = e["P"]
        sched.append(entry)
    out = yaml.safe_load(yaml.safe_dump(data))
    out["cooperation"] = {"type": "operation_point_virtual_lines", "robots": c["robots"],
                          "gain_P": c["gain_P"], "gain_L": c["gain_L"],
                          "reference_model": c["reference_model"], "schedule": sched}
    return out


def test_with_two_robots_the_n_scheme_is_the_papers(tmp_path):
    """N = 2, equal weights: T = J_PL of eq. (5)-(7), so the whole paper mission gives the same
    log with either scheme, to the last bit (L is L1 in the N-robot scheme's names)."""
    logs = []
    for name, data in (("paper", paper_data()), ("n", as_n_scheme(paper_data()))):
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(data))
        res = Simulation(load_mission(path)).run()
        assert res.status == "completed"
        logs.append(res.log)
    a, b = logs
    rename = {"L": "L1", "L_d": "L1_d", "L_set": "L1_set"}
    assert {rename.get(k, k) for k in a} <= set(b)
    for k, v in a.items():
        np.testing.assert_array_equal(v, b[rename.get(k, k)], err_msg=k)


@pytest.mark.parametrize("graph", ["chain", "star"])
@pytest.mark.parametrize("n", [2, 3, 5])
def test_the_coupling_matrix_gives_the_centroid_and_the_lines(rng, graph, n):
    """rho = (T (x) I) p is the weighted centroid and p_a - p_b of every edge of the tree; T is
    invertible, and T^-1 puts the end effectors where the references say."""
    w = rng.uniform(0.1, 1.0, n)
    w /= w.sum()
    p = rng.normal(size=(n, 3))
    T = coupling_matrix(w, graph)
    rho = T @ p
    np.testing.assert_allclose(rho[0], w @ p, atol=1e-14)
    for k, (a, b) in enumerate(edges(n, graph)):
        np.testing.assert_allclose(rho[k + 1], p[a] - p[b], atol=1e-14)
    assert len({frozenset(e) for e in edges(n, graph)}) == n - 1  # a tree: n - 1 distinct edges
    rho_d = rng.normal(size=(n, 3))
    p_d = np.linalg.solve(T, rho_d)
    np.testing.assert_allclose(T @ p_d, rho_d, atol=1e-12)


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    out = tmp_path_factory.mktemp("three") / "results"
    rc = main(["run", str(MISSIONS / "three_robots.yaml"), "--out", str(out), "--html"])
    assert rc == 0
    with np.load(out / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    return out, log, json.loads((out / "summary.json").read_text())


def test_three_heterogeneous_robots_cooperate(three):
    """config/missions/three_robots.yaml: Phoenix and Eelume (AGSTA), the box ROV (PID). After the
    10-s transient every end-effector error <= 10 mm, P and both lines track, and no actuator
    command is beyond its limit. Measured: 3.5, 1.4 and 1.8 mm; P 1.2 mm, L1 3.4 mm, L2 1.8 mm."""
    out, log, summary = three
    assert summary["status"] == "completed"
    assert set(summary["robots"]) == {"phoenix", "eelume", "rov"}
    assert {summary["robots"][n]["controller"] for n in summary["robots"]} == {"agsta", "pid"}
    after = log["t"] > 10.0
    for name, r in summary["robots"].items():
        assert r["ee_position_error"]["max"] <= 10e-3, name
        lim = np.array(list(r["actuator_limits"].values()))
        assert np.all(np.abs(log[f"{name}.u_cmd"][after]) <= lim), name
    for key in ("P", "L1", "L2"):
        assert summary[f"{key}_error"]["max"] <= 10e-3, key
    # not vacuous: the operation point moved 4.6 m and the formation changed
    assert np.linalg.norm(log["P"][-1] - log["P"][0]) > 4.0
    assert np.linalg.norm(log["L2"][-1] - log["L2"][0]) > 0.5
    # P is the centroid, L1 and L2 the chain's lines (eq. 3-4 generalised)
    pe = [log[f"{n}.ee_pos"] for n in ("phoenix", "eelume", "rov")]
    np.testing.assert_allclose(log["P"], (pe[0] + pe[1] + pe[2]) / 3.0, atol=1e-12)
    np.testing.assert_allclose(log["L1"], pe[0] - pe[1], atol=1e-12)
    np.testing.assert_allclose(log["L2"], pe[1] - pe[2], atol=1e-12)


def test_three_robots_figures_and_recording(three):
    out, _, _ = three
    for name in ("fig1_operation_point_virtual_line.png", "fig6_actuators.png",
                 "fig7_end_effector_tracking.png"):
        assert (out / name).stat().st_size > 10_000, name
    page = (out / "mission.html").read_text()
    for name in ("phoenix", "eelume", "rov"):
        assert f"{name}: end-effector trace" in page
    assert page.count('class="sw"') >= 5  # three traces, the markers and their references
    cmds = page_commands(page)
    clips = {a["path"] for a in animation(cmds)["animations"]}
    for key in ("P", "P_d", "L1", "L1_d", "L2", "L2_d"):  # the scheme's markers, drawn and animated
        assert has_object(cmds, f"/meshcat/uvms/{key}") and f"/meshcat/uvms/{key}" in clips, key


@pytest.mark.parametrize("mission, robot", [("eelume_alone", "eelume"), ("box_rov_alone", "rov")])
def test_a_lone_robot_follows_its_set_points(tmp_path, capsys, mission, robot):
    """A lone robot's end effector visits its set-points (reference models, no cooperation):
    measured 2.2 mm (Eelume, AGSTA) and 3.5 mm (the box ROV, PID) after the transient; --html,
    ``uvms plot`` and ``uvms view`` work on it."""
    out = tmp_path / mission
    assert main(["run", str(MISSIONS / f"{mission}.yaml"), "--out", str(out), "--html"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    r = summary["robots"][robot]
    assert summary["status"] == "completed" and "P_error" not in summary
    assert r["ee_position_error"]["max"] <= 10e-3
    assert r["saturated_fraction"] == 0.0
    with np.load(out / "log.npz") as f:
        assert np.ptp(f[f"{robot}.ee_pos_d"], axis=0).max() > 0.2  # the set-points moved it
    assert (out / "fig7_end_effector_tracking.png").is_file()
    assert not (out / "fig1_operation_point_virtual_line.png").exists()
    capsys.readouterr()
    assert main(["plot", str(out)]) == 0 and main(["view", str(out), "--force"]) == 0
    assert (out / "mission.html").stat().st_size > 100_000


def _three_data() -> dict:
    return yaml.safe_load((MISSIONS / "three_robots.yaml").read_text().replace("../../", f"{ROOT}/"))


def _bad(d, where, value):
    node = d
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = value
    return d


@pytest.mark.parametrize("where, value, key, fragment", [
    (["cooperation", "schedule", 0, "lines"], [[1.0, 0.0, 0.0]], "cooperation.schedule[0].lines",
     "expected 2 lines"),
    (["cooperation", "schedule", 1, "lines"], [[1.0, 0.0], [0.0, 1.0, 0.0]],
     "cooperation.schedule[1].lines[0]", "3 numbers"),
    (["cooperation", "graph"], "ring", "cooperation.graph", "'ring' is not one of ['chain', 'star']"),
    (["cooperation", "weights"], [0.0, 0.0, 0.0], "cooperation.weights", "positive sum"),
    (["cooperation", "weights"], [1.0, -1.0, 1.0], "cooperation.weights", ">= 0"),
    (["cooperation", "gain_L"], [[0.5, 0.5, 0.5]], "cooperation.gain_L", "one 3-vector per line (2)"),
    (["cooperation", "robots"], ["phoenix", "eelume", "phoenix"], "cooperation.robots", "different robot"),
])
def test_bad_n_scheme_input_is_one_line(tmp_path, where, value, key, fragment):
    d = _bad(_three_data(), where, value)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: {key}: "), msg
    assert fragment in msg, msg


def test_the_first_set_point_gives_every_line(tmp_path):
    d = _three_data()
    del d["cooperation"]["schedule"][0]["lines"]
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(MissionError, match=r"schedule\[0\]\.lines: required key is missing"):
        load_mission(path)
