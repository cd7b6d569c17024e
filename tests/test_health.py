"""The health verdict every run ends with: what it flags, in the terminal, in summary.json, and
``--strict``; the transient as a mission key."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from uvms.app.mission import load_mission
from uvms.app.results import summarize
from uvms.exceptions import MissionError
from uvms.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config/missions/eelume_alone.yaml"
UVMS = [sys.executable, "-m", "uvms.app.cli"]


def summary_of(overrides: dict) -> dict:
    m = load_mission(MISSION, overrides)
    sim = Simulation(m)
    return summarize(sim.run(), sim)


def checks(summary: dict, robot: str = "eelume") -> dict:
    return {f["check"]: f for f in summary["health"]["checks"][robot]}


def test_a_nominal_run_is_healthy():
    s = summary_of({"simulation.duration": 15.0})
    assert s["health"]["verdict"] == "healthy" and not s["health"]["warnings"]
    c = checks(s)
    assert {"ee_position_error", "ee_orientation_error", "saturated_fraction", "allocation_condition",
            "sigma_inside_alpha", "k1_settled"} <= set(c)
    assert c["ee_position_error"]["value"] == s["robots"]["eelume"]["ee_position_error"]["max"]


def test_dead_thrusters_are_flagged():
    """Two of Eelume's six thrusters dead from the start: the allocation has lost two
    directions (a singular B diag(limits)), the end effector drifts, AGSTA's gains run away; each
    is a warning naming the robot."""
    s = summary_of({"simulation.duration": 15.0, "robots.eelume.faults": [
        {"actuator": "stern", "time": 0.0, "fraction": 0.0},
        {"actuator": "heave_1", "time": 0.0, "fraction": 0.0}]})
    c = checks(s)
    assert s["health"]["verdict"] == "warnings"
    assert not c["allocation_condition"]["ok"] and "singular" in c["allocation_condition"]["message"]
    assert not c["ee_position_error"]["ok"] and not c["k1_settled"]["ok"]
    assert all(w.startswith("robot 'eelume': ") for w in s["health"]["warnings"])


def test_saturation_is_flagged():
    """Eelume in a 0.6-m/s current from the side, beyond what its 60-N thrusters hold: commands
    beyond the limits after the transient. (At 0.4 m/s its sway tunnels hold it with 29 + 21 N;
    the cross-flow drag grows with the square of the speed, so at 0.6 m/s link2's tunnel would
    need about 65 N.)"""
    c = checks(summary_of({"simulation.duration": 15.0, "environment.current": [0.0, 0.6, 0.0]}))
    assert not c["saturated_fraction"]["ok"] and c["saturated_fraction"]["value"] > 0.05


def test_the_limits_and_the_transient_are_mission_keys():
    base = summary_of({"simulation.duration": 15.0})
    e = base["robots"]["eelume"]["ee_position_error"]["max"]
    tight = summary_of({"simulation.duration": 15.0, "health.ee_position_error": e / 2})
    c = checks(tight)["ee_position_error"]
    assert not c["ok"] and c["limit"] == e / 2
    late = summary_of({"simulation.duration": 15.0, "simulation.transient": 14.0})
    assert late["transient"] == 14.0
    assert late["robots"]["eelume"]["ee_position_error"]["max"] <= e
    assert late["robots"]["eelume"]["ee_position_error"]["max"] != e


def test_a_diverged_run_fails():
    s = summary_of({"simulation.duration": 2.0, "robots.eelume.initial.velocity": [0, 0, 0, 150.0] + [0] * 6})
    assert s["health"]["verdict"] == "failed" and "diverged" in s["health"]["warnings"][0]


def test_agsta_under_measurement_noise_is_flagged():
    """Noise on the joint velocities keeps AGSTA's sliding surfaces outside alpha_m, so its
    adaptive gains keep growing (towards the saturation docs/robustness.md measures)."""
    s = summary_of({"simulation.duration": 15.0, "robots.eelume.measurement_noise": {"joint_velocity": 1e-3}})
    c = checks(s)
    assert not c["sigma_inside_alpha"]["ok"] and not c["k1_settled"]["ok"]
    assert c["ee_position_error"]["ok"]  # the end effector itself is fine


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=300)


def test_strict_exits_1_on_warnings_and_the_terminal_shows_them(tmp_path):
    ok = run_cli("run", MISSION, "--out", tmp_path / "a", "--no-plots", "--strict", "--duration", "12")
    assert ok.returncode == 0 and "health: healthy" in ok.stderr, ok.stderr
    bad = run_cli("run", MISSION, "--out", tmp_path / "b", "--no-plots", "--strict", "--duration", "12",
                  "--set", "robots.eelume.faults=[{actuator: stern, time: 0, fraction: 0}, "
                  "{actuator: heave_1, time: 0, fraction: 0}]")
    assert bad.returncode == 1, bad.stderr
    assert "warning(s)" in bad.stderr and "robot 'eelume'" in bad.stderr
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["health"]["verdict"] == "warnings"  # the results are written all the same


@pytest.mark.parametrize("health, key", [({"saturated_fraction": 2.0}, "health.saturated_fraction"),
                                         ({"ee_error": 0.01}, "health.ee_error")])
def test_bad_health_keys(tmp_path, health, key):
    d = yaml.safe_load(MISSION.read_text().replace("../../robots", str(ROOT / "robots")))
    d["health"] = health
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(MissionError) as exc:
        load_mission(path)
    assert exc.value.key == key
