"""Plugins (docs/extending.md): the examples run through ``uvms run`` and do what they say; a
plugin that cannot be loaded is a one-line error naming the mission file and the key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from uvms.app.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def run_example(tmp_path: Path, capsys, name: str, duration: float):
    out = tmp_path / name
    rc = main(["run", str(EXAMPLES / f"{name}.yaml"), "--out", str(out), "--duration", str(duration),
               "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 0, err
    with np.load(out / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    return log, json.loads((out / "summary.json").read_text()), err


def test_task_plugin_lowers_the_end_effector(tmp_path, capsys):
    log, summary, err = run_example(tmp_path, capsys, "plugin_task", 20.0)
    assert "robot 'eelume' runs the loop stage by stage from Python" in err and "ee_depth" in err
    z0 = log["eelume.ee_pos"][0, 2]
    z = log["eelume.ee_pos"][:, 2]
    assert z0 == pytest.approx(0.0, abs=1e-9)
    assert abs(z[-1] - 0.3) < 0.01  # the task's depth, reached (K = 0.5 1/s: e^-10 of the step)
    # the lower levels hold: base north/east within a few cm of the start
    assert np.abs(log["eelume.q"][:, :2] - log["eelume.q"][0, :2]).max() < 0.05
    assert summary["robots"]["eelume"]["tasks"][0] == {"name": "ee_depth", "type": "ee_depth"}


def test_controller_plugin_tracks_and_logs_its_signal(tmp_path, capsys):
    log, summary, err = run_example(tmp_path, capsys, "plugin_controller", 20.0)
    assert "controller (type pd)" in err
    assert summary["robots"]["eelume"]["controller"] == "pd"
    e = np.linalg.norm(log["eelume.ee_pos"] - log["eelume.ee_pos_d"], axis=1)
    assert np.ptp(log["eelume.ee_pos_d"][:, 0]) > 0.15  # the set-point moved 0.2 m north
    assert e[log["t"] > 10].max() < 0.02
    # the plugin's own signal: tau_c . zeta, logged as eelume.power
    assert log["eelume.power"].shape == (log["t"].size, 1)
    assert np.abs(log["eelume.power"]).max() > 0.0


def test_cooperation_plugin_keeps_the_follower_at_its_offset(tmp_path, capsys):
    log, summary, err = run_example(tmp_path, capsys, "plugin_cooperation", 20.0)
    assert "stage by stage" not in err  # a Python scheme, compiled robots: the robots stay compiled
    offset = log["eelume.ee_pos"] - log["phoenix.ee_pos"]
    want = yaml.safe_load((EXAMPLES / "plugin_cooperation.yaml").read_text())["cooperation"]["offset"]
    np.testing.assert_allclose(offset[-1], want, atol=0.01)
    assert log["phoenix.ee_pos"][-1, 0] - log["phoenix.ee_pos"][0, 0] > 0.25  # the leader moved north
    assert summary["follower_error_max"] == pytest.approx(
        np.linalg.norm(log["follower_error"][log["t"] > 10], axis=1).max())


@pytest.mark.parametrize("source, fragments", [
    ("import numpy as np\nraise RuntimeError('calibration file missing')\n",
     ["failed to load", "RuntimeError: calibration file missing", "bad_plugin.py:2"]),
    ("def broken(:\n", ["failed to load", "SyntaxError"]),
])
def test_a_plugin_that_fails_is_one_line_naming_mission_and_key(tmp_path, capsys, source, fragments):
    (tmp_path / "bad_plugin.py").write_text(source)
    mission = yaml.safe_load((EXAMPLES / "plugin_task.yaml").read_text())
    mission["plugins"] = ["bad_plugin.py"]
    mission["robots"]["eelume"]["path"] = str(ROOT / "robots/eelume")
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(mission))
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"uvms: error: {path}: plugins[0]: "), err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    assert not (tmp_path / "out").exists()


def test_an_unknown_type_lists_the_plugins_types(tmp_path, capsys):
    mission = yaml.safe_load((EXAMPLES / "plugin_task.yaml").read_text())
    mission["plugins"] = [str(EXAMPLES / "plugins/ee_depth.py")]
    mission["robots"]["eelume"]["path"] = str(ROOT / "robots/eelume")
    mission["robots"]["eelume"]["tasks"][0][0]["type"] = "ee_dept"
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(mission))
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2 and "did you mean 'ee_depth'" in err and "tasks[0][0].type" in err


def test_a_plugin_module_on_the_path_is_imported_by_name(tmp_path, capsys, monkeypatch):
    """``plugins: [a.module]``: an importable module, not a file; its task type is then usable."""
    pkg = tmp_path / "lab_plugins"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "depth.py").write_text((EXAMPLES / "plugins" / "ee_depth.py").read_text()
                                  .replace('"ee_depth"', '"lab_depth"'))
    monkeypatch.syspath_prepend(str(tmp_path))
    mission = yaml.safe_load((EXAMPLES / "plugin_task.yaml").read_text())
    mission["plugins"] = ["lab_plugins.depth"]
    mission["robots"]["eelume"]["path"] = str(ROOT / "robots/eelume")
    mission["robots"]["eelume"]["tasks"][0][0]["type"] = "lab_depth"
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(mission))
    out = tmp_path / "out"
    rc = main(["run", str(path), "--out", str(out), "--duration", "2", "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "(type lab_depth)" in err
    written = yaml.safe_load((out / "mission.yaml").read_text())
    assert written["plugins"] == ["lab_plugins.depth"]  # a module stays a name


def test_a_plugin_cannot_take_a_built_in_type_name(tmp_path, capsys):
    (tmp_path / "clash.py").write_text(
        "from uvms.control.controllers import DynamicController, register_controller\n\n\n"
        "@register_controller('agsta')\nclass Mine(DynamicController):\n    pass\n")
    mission = yaml.safe_load((EXAMPLES / "plugin_task.yaml").read_text())
    mission["plugins"] = ["clash.py"]
    mission["robots"]["eelume"]["path"] = str(ROOT / "robots/eelume")
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(mission))
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "plugins[0]" in err and "controller type 'agsta' is registered already" in err
