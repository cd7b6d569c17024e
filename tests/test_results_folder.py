"""A results folder describes one run (issue 34, classes 5 and 6): ``uvms run --force`` replaces
the earlier run's files and keeps the user's; the readers (plot, view, export, compare) refuse a
damaged or inconsistent folder, and an output they cannot write, with one line (exit 2, no
traceback, nothing written). Real processes, on copies of two short runs made once."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config/missions/eelume_alone.yaml"
UVMS = [sys.executable, "-m", "uvms.app.cli"]


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


def one_line(rc: subprocess.CompletedProcess, words: str = "") -> str:
    """The one error line of a refused command (exit 2, no traceback)."""
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1 and "Traceback" not in rc.stderr, rc.stderr
    assert lines[0].startswith("uvms: error: ") and words in lines[0], lines[0]
    return lines[0]


def tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


# -- uvms run --force ------------------------------------------------------------------------------
def test_force_replaces_the_earlier_run_and_keeps_the_users_files(tmp_path):
    """Everything an earlier run and the commands after it wrote (figures, mission.html, csv/,
    mission.mcap) goes with `--force --no-plots`; a file of the user's stays, and the folder is
    the new run's alone."""
    out = tmp_path / "r"
    assert run_cli("run", MISSION, "--out", out, "--duration", "0.5", "--html").returncode == 0
    assert run_cli("export", out, "--format", "csv").returncode == 0
    assert run_cli("export", out, "--format", "mcap").returncode == 0
    assert {"mission.html", "mission.mcap", "csv/eelume.csv", "fig6_actuators.png"} <= tree(out)
    (out / "notes.txt").write_text("mine")
    (out / "csv" / "mine.txt").write_text("mine too")
    (out / "fig12_an_older_version.png").write_bytes(b"png")  # a figure of another uvms version
    rc = run_cli("run", MISSION, "--out", out, "--duration", "0.3", "--no-plots", "--force")
    assert rc.returncode == 0, rc.stderr
    assert tree(out) == {"log.npz", "mission.yaml", "summary.json", "notes.txt", "csv", "csv/mine.txt"}
    assert (out / "notes.txt").read_text() == "mine"
    import json

    assert json.loads((out / "summary.json").read_text())["simulated_time"] == pytest.approx(0.3)


def test_force_refuses_a_folder_without_a_run(tmp_path):
    """`--out . --force` in a folder of the user's: refused, nothing removed or written."""
    mine = tmp_path / "work"
    mine.mkdir()
    (mine / "mission.yaml").write_text("my own notes")
    (mine / "fig1_sketch.png").write_bytes(b"png")
    rc = run_cli("run", MISSION, "--out", ".", "--duration", "0.1", "--no-plots", "--force", cwd=mine)
    one_line(rc, "is not a uvms results folder")
    assert tree(mine) == {"mission.yaml", "fig1_sketch.png"}
    assert (mine / "mission.yaml").read_text() == "my own notes"
