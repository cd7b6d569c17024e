"""Settings that disagree are never resolved silently, and no step's result is lost (issue 34,
classes 2 and 3): what the user sees of a run whose duration is not a whole number of steps,
whose log_every does not divide its steps, whose robot describes other water than the
mission's, and of `uvms info --mission --dt`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config/missions/eelume_alone.yaml"
UVMS = [sys.executable, "-m", "uvms.app.cli"]


def run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=600)


def warnings(rc: subprocess.CompletedProcess) -> list[str]:
    return [line for line in rc.stderr.splitlines() if line.startswith("uvms: warning:")]


@pytest.mark.parametrize(("duration", "dt", "log_every", "times"), [
    (0.025, 0.001, 10, [0.0, 0.01, 0.02, 0.025]),  # 25 steps, log_every 10: the 25th is logged too
    (1.0, 0.3, 10, [0.0, 0.9]),  # three steps, none of them a multiple of 10 but the first
    (0.02, 0.001, 10, [0.0, 0.01, 0.02]),  # log_every divides the steps: no extra row
])
def test_the_final_state_is_logged_and_summarised(tmp_path, duration, dt, log_every, times):
    out = tmp_path / "r"
    rc = run("run", MISSION, "--out", out, "--no-plots", "--duration", duration, "--dt", dt,
             "--set", f"simulation.log_every={log_every}")
    assert rc.returncode == 0, rc.stderr
    log = np.load(out / "log.npz")
    np.testing.assert_allclose(log["t"], times, rtol=0, atol=1e-12)
    assert len(log["eelume.q"]) == len(times)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulated_time"] == pytest.approx(times[-1], abs=1e-12)
    assert summary["samples"] == len(times)
    # the last row is the final state, not a copy of an earlier one
    assert not np.array_equal(log["eelume.q"][-1], log["eelume.q"][-2])


def test_a_duration_that_is_not_whole_steps_says_where_the_run_ends(tmp_path):
    rc = run("run", MISSION, "--out", tmp_path / "r", "--no-plots", "--duration", "0.2504")
    assert rc.returncode == 0, rc.stderr
    [line] = [w for w in warnings(rc) if "simulation.duration" in w]
    assert "0.2504 s" in line and "dt = 0.001 s" in line and "250 steps" in line and "t = 0.25 s" in line
    rc = run("run", MISSION, "--out", tmp_path / "s", "--no-plots", "--duration", "0.25")
    assert rc.returncode == 0 and not [w for w in warnings(rc) if "simulation.duration" in w], rc.stderr


def test_a_robot_described_for_other_water_names_both_densities(tmp_path):
    """robots/eelume/robot.yaml states 1025 kg/m^3; a mission in fresh water uses its own 1000
    and says so in one line naming both."""
    rc = run("run", MISSION, "--out", tmp_path / "r", "--no-plots", "--duration", "0.01",
             "--set", "environment.water_density=1000")
    assert rc.returncode == 0, rc.stderr
    [line] = [w for w in warnings(rc) if "water_density" in w]
    assert "robots.eelume" in line and "1025 kg/m^3" in line and "1000 kg/m^3" in line
    assert "the mission's is used" in line
    rc = run("run", MISSION, "--out", tmp_path / "s", "--no-plots", "--duration", "0.01")
    assert rc.returncode == 0 and not [w for w in warnings(rc) if "water_density" in w], rc.stderr


def test_info_of_a_mission_takes_dt():
    rc = run("info", "--mission", ROOT / "config/missions/paper.yaml", "--dt", "0.002")
    assert rc.returncode == 0, rc.stderr
    assert "the mission's simulation.dt is 0.001 s" in rc.stdout
    assert "AGSTA gains for dt = 0.002 s" in rc.stdout and "dt = 0.001 s (docs" not in rc.stdout
    rc = run("info", "--mission", ROOT / "config/missions/paper.yaml", "--beta", "60")
    assert rc.returncode == 2 and rc.stderr.count("\n") == 1 and "--beta" in rc.stderr


def test_a_grasp_outside_the_object_names_the_distance(tmp_path):
    """transport.yaml's grasps lie on the pipe (0.8 m from its centre along its 2-m axis): no
    line. The same pipe with Eelume's grasp frame moved 3 m further out: one line naming the
    distance, 2.8 m beyond the pipe's end."""
    import shutil

    import yaml

    from uvms.app.mission import load_mission

    mission = ROOT / "config/missions/transport.yaml"
    assert load_mission(mission).warnings == []
    obj = tmp_path / "pipe"
    shutil.copytree(ROOT / "objects/pipe", obj)
    urdf = (obj / "pipe.urdf").read_text()
    assert '<origin xyz="0.8 0 0" rpy="0 0 -1.5707963267948966"/>' in urdf
    (obj / "pipe.urdf").write_text(urdf.replace('<origin xyz="0.8 0 0" rpy="0 0 -1.5707963267948966"/>',
                                                '<origin xyz="3.8 0 0" rpy="0 0 -1.5707963267948966"/>'))
    data = yaml.safe_load(mission.read_text())
    for r in data["robots"].values():
        r["path"] = str((mission.parent / r["path"]).resolve())
    data["object"]["path"] = str(obj)
    moved = tmp_path / "transport.yaml"
    moved.write_text(yaml.safe_dump(data))
    [line] = load_mission(moved).warnings
    assert "object.grasps.eelume" in line and "'grasp_eelume'" in line and "2.8 m outside" in line


@pytest.mark.parametrize(("kind", "size", "point", "distance"), [
    ("box", (2.0, 1.0, 0.5), [0.5, 0.2, 0.1], 0.0),  # inside
    ("box", (2.0, 1.0, 0.5), [4.0, 0.0, 0.0], 3.0),  # beyond a face
    ("box", (2.0, 1.0, 0.5), [2.0, 1.5, 0.25], np.hypot(1.0, 1.0)),  # beyond an edge
    ("sphere", (0.5,), [0.0, 3.0, 4.0], 4.5),
    ("cylinder", (0.1, 2.0), [0.0, 0.0, 3.0], 2.0),  # beyond an end, along the axis (URDF z)
    ("cylinder", (0.1, 2.0), [0.0, 1.1, 0.5], 1.0),  # beside it
])
def test_the_distance_outside_a_primitive(kind, size, point, distance):
    """Primitive.distance in its own frame and in a link frame it is turned and moved in."""
    from uvms.model.conventions import rpy_to_matrix
    from uvms.model.description import Primitive

    assert Primitive(kind, size, np.eye(3), np.zeros(3)).distance(np.array(point)) == pytest.approx(distance)
    R, p = rpy_to_matrix(np.array([0.3, -0.2, 1.1])), np.array([1.0, -2.0, 0.5])
    moved = Primitive(kind, size, R, p)
    assert moved.distance(R @ np.array(point, dtype=float) + p) == pytest.approx(distance)
