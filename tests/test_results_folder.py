"""A results folder describes one run (issue 34, classes 5 and 6): ``uvms run --force`` replaces
the earlier run's files and keeps the user's; the readers (plot, view, export, compare) refuse a
damaged or inconsistent folder, and an output they cannot write, with one line (exit 2, no
traceback, nothing written). Real processes, on copies of two short runs made once."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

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
    (out / "csv" / "my_table.csv").write_text("a CSV of the user's, beside the export's")
    (out / "fig12_an_older_version.png").write_bytes(b"png")  # a figure of another uvms version
    rc = run_cli("run", MISSION, "--out", out, "--duration", "0.3", "--no-plots", "--force")
    assert rc.returncode == 0, rc.stderr
    assert tree(out) == {"log.npz", "mission.yaml", "summary.json", "notes.txt", "csv", "csv/mine.txt",
                         "csv/my_table.csv"}
    assert (out / "notes.txt").read_text() == "mine"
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


# -- the readers: damaged and inconsistent results folders ------------------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Three short runs: Eelume alone, the same with its robot named `eel2` (no robot in common
    with the first) and the paper's mission (a cooperation scheme)."""
    d = tmp_path_factory.mktemp("runs")
    renamed = d / "eel2.yaml"
    renamed.write_text(MISSION.read_text().replace("../../robots", str(ROOT / "robots"))
                       .replace("\n  eelume:\n", "\n  eel2:\n"))
    out = {"eelume": d / "eelume", "eel2": d / "eel2", "paper": d / "paper"}
    for name, mission, duration in (("eelume", MISSION, 0.5), ("eel2", renamed, 0.3),
                                    ("paper", ROOT / "config/missions/paper.yaml", 0.5)):
        rc = run_cli("run", mission, "--out", out[name], "--no-plots", "--duration", duration)
        assert rc.returncode == 0, rc.stderr
    return out


def copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_plot_of_a_member_cut_short_is_one_line(runs, tmp_path):
    """`<robot>.q` with fewer rows than `t` (matplotlib's traceback before): one line naming
    log.npz and the member, exit 2, no figure drawn."""
    folder = copy(runs["eelume"], tmp_path / "r")
    with np.load(folder / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    log["eelume.q"] = log["eelume.q"][:-1]
    np.savez(folder / "log.npz", **log)
    line = one_line(run_cli("plot", folder), "eelume.q: expected shape (51, 11)")
    assert line.startswith(f"uvms: error: {folder / 'log.npz'}: eelume.q: ")
    assert not list(folder.glob("fig*.png"))


def test_compare_without_a_robot_in_common_is_one_line(runs, tmp_path):
    """The comparison is per robot: two runs with none in common are refused before anything
    is written (before: a traceback, and an empty comparison.md left behind)."""
    out = tmp_path / "cmp"
    one_line(run_cli("compare", runs["eelume"], runs["eel2"], "--out", out), "no robot in common")
    assert not out.exists()


@pytest.mark.parametrize("where", ["under-a-file", "proc", "a-folder"])
def test_view_into_a_path_it_cannot_write_is_one_line(runs, tmp_path, where):
    """`uvms view --out` where no file can be written: one line naming the target (before: exit
    1 naming a temporary file), before the page is built."""
    target = {"under-a-file": runs["eelume"] / "log.npz" / "v.html", "proc": Path("/proc/uvms-test.html"),
              "a-folder": tmp_path}[where]
    one_line(run_cli("view", runs["eelume"], "--out", target, "--force"), f"{target}: ")
    assert not (tmp_path / "v.html").exists()


# The sweep: every reader on damaged and inconsistent copies of the runs. Each case is a damage
# of one file and what the one line must name; it is run through every command that reads that
# file (LOG: plot, view, export csv and mcap, compare; SUMMARY: all but view, which reads only a
# scheme's markers there; MISSION: view and export mcap, which load the robots). In the test's
# own process (uvms.app.cli.main, as tests/test_mission.py does): some 300 command lines, a
# process each would take minutes; the tests above run the brief's cases as real processes.
R = "eelume"


def _damaging(name: str, read, write):
    """A decorator: ``fn`` (which changes a file's content in place) -> a damage of the file
    ``name`` of a results folder, read with ``read(path)`` and written back with ``write(path,
    content)``."""
    def wrap(fn):
        def damage(folder: Path) -> None:
            content = read(folder / name)
            fn(content)
            write(folder / name, content)
        return damage
    return wrap


def _read_npz(path: Path) -> dict:
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


_log = _damaging("log.npz", _read_npz, lambda path, log: np.savez(path, **log))
_summary = _damaging("summary.json", lambda path: json.loads(path.read_text()),
                     lambda path, s: path.write_text(json.dumps(s)))
_mission = _damaging("mission.yaml", lambda path: yaml.safe_load(path.read_text()),
                     lambda path, m: path.write_text(yaml.safe_dump(m)))


def _set(*path_value):
    *path, value = path_value

    def f(d):
        for k in path[:-1]:
            d = d[k]
        d[path[-1]] = value
    return f


def _del(*path):
    def f(d):
        for k in path[:-1]:
            d = d[k]
        del d[path[-1]]
    return f


def _short(key):
    return lambda log: log.__setitem__(key, log[key][:-1])


def _narrow(key):
    return lambda log: log.__setitem__(key, log[key][:, :-1])


def _every_member(fn):
    return lambda log: log.update({k: fn(a) for k, a in log.items() if k != "status"})


LOG, SUMMARY, MISSION_FILE = ("plot", "view", "csv", "mcap", "compare"), ("plot", "csv", "mcap", "compare"), \
    ("view", "mcap")
# (case, the run it damages, the damage, the commands, what the line names)
SWEEP = [
    # the first two were one line before issue 34 already: the sweep's controls
    ("log-missing", R, lambda d: (d / "log.npz").unlink(), LOG, "log.npz"),
    ("log-is-a-folder", R, lambda d: ((d / "log.npz").unlink(), (d / "log.npz").mkdir()), LOG, "log.npz"),
    ("t-missing", R, _log(lambda log: log.pop("t")), LOG, "log.npz: t: missing array"),
    ("t-cut-short", R, _log(_short("t")), LOG, "expected shape (50,"),
    ("t-2d", R, _log(lambda log: log.__setitem__("t", log["t"][:, None])), LOG,
     "log.npz: t: expected shape (N,)"),
    ("t-text", R, _log(lambda log: log.__setitem__("t", log["t"].astype(str))), LOG,
     "log.npz: t: expected an array of numbers"),
    ("no-sample", R, _log(_every_member(lambda a: a[:0])), LOG, "log.npz: t: expected at least one sample"),
    ("q-cut-short", R, _log(_short(f"{R}.q")), LOG, f"log.npz: {R}.q: expected shape (51, 11)"),
    ("q-narrow", R, _log(_narrow(f"{R}.q")), LOG, f"log.npz: {R}.q: expected shape (51, 11)"),
    ("q-missing", R, _log(lambda log: log.pop(f"{R}.q")), LOG, f"log.npz: {R}.q: missing array"),
    ("q-text", R, _log(lambda log: log.__setitem__(f"{R}.q", log[f"{R}.q"].astype(str))), LOG,
     f"log.npz: {R}.q: expected an array of numbers"),
    ("q-1d", R, _log(lambda log: log.__setitem__(f"{R}.q", log[f"{R}.q"][:, 0])), LOG, f"log.npz: {R}.q: "),
    ("u-cut-short", R, _log(_short(f"{R}.u")), LOG, f"log.npz: {R}.u: expected shape (51, 10)"),
    ("u-narrow", R, _log(_narrow(f"{R}.u")), SUMMARY, f"log.npz: {R}.u: expected shape (51, 10)"),
    ("u-missing", R, _log(lambda log: log.pop(f"{R}.u")), SUMMARY, f"log.npz: {R}.u: missing array"),
    ("u_cmd-cut-short", R, _log(_short(f"{R}.u_cmd")), LOG, f"log.npz: {R}.u_cmd: expected shape (51, 10)"),
    ("rpy-missing", R, _log(lambda log: log.pop(f"{R}.rpy")), SUMMARY, f"log.npz: {R}.rpy: missing array"),
    ("rpy-narrow", R, _log(_narrow(f"{R}.rpy")), SUMMARY, f"log.npz: {R}.rpy: expected shape (51, 3)"),
    ("ee_pos-missing", R, _log(lambda log: log.pop(f"{R}.ee_pos")), SUMMARY, f"log.npz: {R}.ee_pos: missing"),
    ("ee_pos-cut-short", R, _log(_short(f"{R}.ee_pos")), LOG, f"log.npz: {R}.ee_pos: expected shape (51, 3)"),
    ("ee_quat-missing", R, _log(lambda log: log.pop(f"{R}.ee_quat")), SUMMARY,
     f"log.npz: {R}.ee_quat: missing"),
    ("ee_quat_d-narrow", R, _log(_narrow(f"{R}.ee_quat_d")), SUMMARY,
     f"log.npz: {R}.ee_quat_d: expected shape (51, 4)"),
    ("sigma-narrow", R, _log(_narrow(f"{R}.sigma")), SUMMARY, f"log.npz: {R}.sigma: expected shape (51, 10)"),
    ("k1-cut-short", R, _log(_short(f"{R}.k1")), LOG, f"log.npz: {R}.k1: expected shape (51, 10)"),
    ("v-cut-short", R, _log(_short(f"{R}.v")), LOG, f"log.npz: {R}.v: expected shape (51, 10)"),
    ("current-cut-short", R, _log(_short("current")), LOG, "log.npz: current: expected shape (51, 3)"),
    ("object-pos-narrow", R, _log(lambda log: log.__setitem__("object.pos", log["current"][:, :2])), SUMMARY,
     "log.npz: object.pos: expected shape (51, 3)"),
    ("robot-renamed-in-log", R, _log(lambda log: log.update(
        {k.replace(f"{R}.", "zz."): log.pop(k) for k in [k for k in log if k.startswith(f"{R}.")]})), LOG,
     f"log.npz: {R}.q: missing array"),
    ("P-cut-short", "paper", _log(_short("P")), LOG, "log.npz: P: expected shape (51, 3)"),
    ("L_d-narrow", "paper", _log(_narrow("L_d")), LOG, "log.npz: L_d: expected shape (51, 3)"),
    ("phoenix-q-cut-short", "paper", _log(_short("phoenix.q")), LOG,
     "log.npz: phoenix.q: expected shape (51, 10)"),
    # summary.json
    ("robots-empty", R, _summary(_set("robots", {})), SUMMARY,
     "summary.json: robots: expected a mapping of one"),
    ("robot-not-a-mapping", R, _summary(_set("robots", R, 3)), SUMMARY,
     f"summary.json: robots.{R}: expected"),
    ("robot-not-in-log", R, _summary(lambda s: s["robots"].__setitem__("ghost", s["robots"][R])), SUMMARY,
     "log.npz: ghost.q: missing array"),
    ("actuator_names-missing", R, _summary(_del("robots", R, "actuator_names")), SUMMARY,
     f"summary.json: robots.{R}.actuator_names: expected a list of names"),
    ("actuator_names-text", R, _summary(_set("robots", R, "actuator_names", "abc")), SUMMARY,
     f"summary.json: robots.{R}.actuator_names: expected a list of names"),
    ("actuator_names-one-short", R, _summary(lambda s: s["robots"][R]["actuator_names"].pop()), SUMMARY,
     f"log.npz: {R}.u: expected shape (51, 9)"),
    ("actuator_limits-missing", R, _summary(_del("robots", R, "actuator_limits")), SUMMARY,
     f"summary.json: robots.{R}.actuator_limits: expected a mapping"),
    ("actuator_limits-text", R, _summary(lambda s: s["robots"][R]["actuator_limits"].update(
        dict.fromkeys(s["robots"][R]["actuator_limits"], "big"))), SUMMARY,
     f"summary.json: robots.{R}.actuator_limits.stern: expected the actuator's limit"),
    ("dof_names-missing", R, _summary(_del("robots", R, "dof_names")), SUMMARY,
     f"summary.json: robots.{R}.dof_names: expected"),
    ("dof_names-one-short", R, _summary(lambda s: s["robots"][R]["dof_names"].pop()), SUMMARY,
     f"summary.json: robots.{R}.joint_limits_deg: expected a [lower, upper] per joint: 3"),
    ("joint_limits-missing", R, _summary(_del("robots", R, "joint_limits_deg")), SUMMARY,
     f"summary.json: robots.{R}.joint_limits_deg: expected a mapping"),
    ("joint_limits-a-list", R, _summary(_set("robots", R, "joint_limits_deg", [1, 2])), SUMMARY,
     f"summary.json: robots.{R}.joint_limits_deg: expected a mapping"),
    ("joint_limit-text", R, _summary(lambda s: s["robots"][R]["joint_limits_deg"].update(
        dict.fromkeys(s["robots"][R]["joint_limits_deg"], "x"))), SUMMARY,
     f"summary.json: robots.{R}.joint_limits_deg.joint1: expected [lower, upper]"),
    ("controller_figure-text", R, _summary(_set("robots", R, "controller_figure", "sigma")), SUMMARY,
     f"summary.json: robots.{R}.controller_figure: expected a mapping"),
    ("controller_figure-no-signal", R, _summary(_del("robots", R, "controller_figure", "signal")), SUMMARY,
     f"summary.json: robots.{R}.controller_figure.signal: expected"),
    ("controller_figure-bands-text", R, _summary(_set("robots", R, "controller_figure", "bands",
     "x")), SUMMARY,
     f"summary.json: robots.{R}.controller_figure.bands: expected a number per DOF"),
    ("transient-text", R, _summary(_set("transient", "ten")), SUMMARY, "summary.json: transient: expected"),
    ("transient-null", R, _summary(_set("transient", None)), SUMMARY, "summary.json: transient: expected"),
    ("total-variation-missing", R, _summary(_del("robots", R, "input_total_variation_per_s")), SUMMARY,
     f"summary.json: robots.{R}.input_total_variation_per_s: expected a mapping"),
    ("saturated-text", R, _summary(_set("robots", R, "saturated_fraction", "half")), SUMMARY,
     f"summary.json: robots.{R}.saturated_fraction: expected a number"),
    ("ee-error-text", R, _summary(_set("robots", R, "ee_position_error", "big")), SUMMARY,
     f"summary.json: robots.{R}.ee_position_error: expected a mapping"),
    ("ee-error-max-text", R, _summary(_set("robots", R, "ee_position_error", "max", "big")), SUMMARY,
     f"summary.json: robots.{R}.ee_position_error.max: expected a number or null"),
    ("controller-a-number", R, _summary(_set("robots", R, "controller", 3)), SUMMARY,
     f"summary.json: robots.{R}.controller: expected"),
    ("cooperation-text", "paper", _summary(_set("cooperation", "virtual_line")), LOG,
     "summary.json: cooperation: expected a list of mappings"),
    ("cooperation-figure-text", "paper", _summary(lambda s: s["cooperation"][0].__setitem__("figure",
     "x")), LOG,
     "summary.json: cooperation[0].figure: expected a mapping"),
    ("cooperation-pair-of-one", "paper", _summary(lambda s: s["cooperation"][0]["figure"].__setitem__(
        "pairs", [["P"]])), LOG, "summary.json: cooperation[0].figure.pairs: expected"),
    ("cooperation-markers-text", "paper", _summary(lambda s: s["cooperation"][0].__setitem__(
        "markers", {"points": "P"})), LOG, "summary.json: cooperation[0].markers.points: expected"),
    ("cooperation-line-without-anchor",
     "paper", _summary(lambda s: s["cooperation"][0]["markers"].__setitem__(
        "lines", [{"key": "L", "key_d": "L_d"}])), LOG,
        "summary.json: cooperation[0].markers.lines: expected"),
    # mission.yaml, for the readers that load the robots
    ("mission-robot-renamed", R, _mission(lambda m: m["robots"].__setitem__("zz", m["robots"].pop(R))),
     MISSION_FILE, "log.npz: zz.q: missing array"),
    ("mission-another-robot", R, _mission(_set("robots", R, "path", str(ROOT / "robots/phoenix"))),
     MISSION_FILE, f"log.npz: {R}.q: expected shape (51, 10)"),
]


def _commands(folder: Path, out: Path, other: Path) -> dict[str, list]:
    return {"plot": ["plot", folder], "view": ["view", folder, "--out", out / "v.html"],
            "csv": ["export", folder, "--format", "csv", "--out", out / "csv"],
            "mcap": ["export", folder, "--format", "mcap", "--out", out / "x.mcap"],
            "compare": ["compare", other, folder, "--out", out / "cmp"]}


@pytest.mark.parametrize("case, base, damage, commands, words", SWEEP, ids=[c[0] for c in SWEEP])
def test_every_reader_refuses_a_damaged_folder_with_one_line(runs, tmp_path, capsys, case, base, damage,
                                                             commands, words):
    from uvms.app.cli import main

    folder = copy(runs[base], tmp_path / case)
    damage(folder)
    before = tree(folder)
    out = tmp_path / "out"
    lines = _commands(folder, out, runs[base])
    for name in commands:
        rc = main([str(a) for a in lines[name]])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, (name, err)
        assert err[0].startswith("uvms: error: ") and words in err[0], (name, err[0])
        assert tree(folder) == before and not out.exists(), name  # nothing written


@pytest.mark.parametrize("args, words", [
    (("export", "RUN", "--format", "csv", "--out", "AFILE/c"), "AFILE/c: cannot be written (AFILE is a file"),
    (("export", "RUN", "--format", "csv", "--out", "/proc/uvms-csv"), "/proc/uvms-csv: cannot be written"),
    (("export", "RUN", "--format", "mcap", "--out", "AFILE/x.mcap"), "AFILE/x.mcap: cannot be written"),
    (("export", "RUN", "--format", "mcap", "--out", "/proc/uvms.mcap"), "/proc/uvms.mcap: cannot be written"),
    (("export", "RUN", "--format", "mcap", "--out", "TMP", "--force"), "TMP: is a folder"),
    (("compare", "RUN", "RUN", "--out", "/proc/uvms-cmp"), "/proc/uvms-cmp: cannot be written"),
    (("compare", "RUN", "RUN", "--out", "AFILE/c"), "AFILE/c: cannot write the comparison folder (AFILE is"),
    (("campaign", "CAMPAIGN", "--out", "AFILE/c"), "AFILE/c: cannot write the campaign folder (AFILE is"),
])
def test_outputs_that_cannot_be_written_are_one_line(runs, tmp_path, args, words):
    """An --out under a file, in /proc, or a folder where a file goes: one line naming it, exit
    2 (before: exit 1 naming a temporary file, or the path's parent), nothing written."""
    import yaml

    afile = tmp_path / "afile"
    afile.write_text("x")
    campaign = tmp_path / "c.yaml"
    campaign.write_text(yaml.safe_dump({"mission": str(MISSION),
                                        "grid": {"robots.eelume.controller.beta": [60]}}))
    subst = {"RUN": str(runs["eelume"]), "AFILE": str(afile), "TMP": str(tmp_path), "CAMPAIGN": str(campaign)}

    def fill(a: str) -> str:
        for k, v in subst.items():
            a = a.replace(k, v)
        return a

    one_line(run_cli(*map(fill, args)), fill(words))
    assert afile.read_text() == "x" and tree(tmp_path) == {"afile", "c.yaml"}


# -- a campaign folder's readers ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def campaign_run(tmp_path_factory) -> Path:
    import yaml

    d = tmp_path_factory.mktemp("campaign")
    spec = d / "c.yaml"
    spec.write_text(yaml.safe_dump({"mission": str(MISSION), "overrides": {"simulation.duration": 0.3},
                                    "grid": {"robots.eelume.controller.beta": [60, 80]}}))
    rc = run_cli("campaign", spec, "--out", d / "out", "--workers", "1")
    assert rc.returncode == 0, rc.stderr
    return d / "out"


def _json(name, fn):
    def damage(folder: Path) -> None:
        d = json.loads((folder / name).read_text())
        fn(d)
        (folder / name).write_text(json.dumps(d))
    return damage


@pytest.mark.parametrize("damage, words", [
    (lambda d: (d / "campaign.json").write_text("[1, 2]"), "campaign.json: name: expected a mapping"),
    (_json("campaign.json", _del("name")), "campaign.json: name: expected the campaign's name"),
    (_json("campaign.json", _del("runs")), "campaign.json: runs: expected the number of runs"),
    (_json("campaign.json", _del("mission")), "campaign.json: mission: expected the mission file"),
    (_json("campaign.json", _set("criteria", ["x"])), "campaign.json: criteria: expected a mapping"),
    (_json("campaign.json", _set("criteria", {"eelume.peak_thrust": "low"})),
     "campaign.json: criteria.eelume.peak_thrust: expected [min, max]"),
    (_json("campaign.json", _set("varied", 3)), "campaign.json: varied: expected a list of keys"),
    (lambda d: (d / "runs.parquet").write_text("garbage"), "runs.parquet: unreadable"),
], ids=["spec-a-list", "no-name", "no-runs", "no-mission", "criteria-a-list", "bound-text", "varied-a-number",
        "parquet-garbage"])
def test_campaign_report_of_a_damaged_folder_is_one_line(campaign_run, tmp_path, capsys, damage, words):
    """`uvms campaign-report` on a campaign folder whose campaign.json lacks a key or has one of
    the wrong type, or whose runs.parquet is not one: one line naming the file and the key."""
    from uvms.app.cli import main

    folder = copy(campaign_run, tmp_path / "c")
    damage(folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert main(["campaign-report", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"uvms: error: {folder}/") and words in err[0], err
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_resume_drops_journal_lines_that_are_not_rows(campaign_run, tmp_path):
    """A runs.jsonl with lines that are JSON but not rows (a list, a string, a row without its
    id): --resume reads the rows and goes on (before: a traceback)."""
    folder = copy(campaign_run, tmp_path / "c")
    journal = folder / "runs.jsonl"
    journal.write_text(journal.read_text() + '[1]\n"x"\n{"run": 3}\n')
    spec = campaign_run.parent / "c.yaml"
    rc = run_cli("campaign", spec, "--out", folder, "--resume", "--workers", "1")
    assert rc.returncode == 0 and "Traceback" not in rc.stderr, rc.stderr
    assert "(2 from before, --resume)" in rc.stdout
    assert len(journal.read_text().splitlines()) == 2


def test_resume_with_a_damaged_campaign_json_asks_the_journal(campaign_run, tmp_path):
    """campaign.json unreadable: --resume goes on if the journal holds runs of this campaign
    (and writes campaign.json again), and refuses another campaign's file with one line."""
    import yaml

    folder = copy(campaign_run, tmp_path / "c")
    (folder / "campaign.json").write_text("{broken")
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump({"mission": str(MISSION),
                                     "grid": {"robots.eelume.controller.beta": [90]}}))
    one_line(run_cli("campaign", other, "--out", folder, "--resume", "--workers", "1"),
             "campaign.json: name: missing or unreadable, and no run of the folder's runs.jsonl is one of "
             "'other'")
    assert (folder / "campaign.json").read_text() == "{broken"
    rc = run_cli("campaign", campaign_run.parent / "c.yaml", "--out", folder, "--resume", "--workers", "1")
    assert rc.returncode == 0 and "(2 from before, --resume)" in rc.stdout, rc.stderr
    assert json.loads((folder / "campaign.json").read_text())["name"] == "c"
