"""Bad input of the kinds issue 12 lists, table-driven: each is one line naming the file and the
key (exit 2, no traceback), or, where the input is valid under YAML 1.2, read as meant."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from uvms import load_robot
from uvms.app.mission import load_mission
from uvms.exceptions import StateError

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config/missions/eelume_alone.yaml"
UVMS = [sys.executable, "-m", "uvms.app.cli"]


def mission_text() -> str:
    return MISSION.read_text().replace("../../robots", str(ROOT / "robots"))


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=300)


def latin1(text: str) -> bytes:
    return text.replace("# Eelume alone", "# Eelume seule, pr\u00e9cis\u00e9ment").encode("latin-1")


# (case id, the bytes of the mission file, what the one error line must contain)
BAD_MISSIONS = [
    ("latin-1", lambda: latin1(mission_text()), "not UTF-8 text: byte 0xe9 on line 1"),
    ("binary", lambda: b"\x00\x01\x02garbage\xff", "not a text file"),
    ("duplicate-dt", lambda: mission_text().replace("  dt: 0.001", "  dt: 0.001\n  dt: 0.002").encode(),
     "duplicate key 'dt'"),
    ("robot-twice", lambda: mission_text().replace("robots:\n", "robots:\n  eelume: {path: x}\n", 1).encode(),
     "duplicate key 'eelume'"),
    ("log-every-fraction", lambda: mission_text().replace("log_every: 10", "log_every: 1.5").encode(),
     "simulation.log_every: expected a whole number of steps, found 1.5"),
    # the pure-Python parser's account of the error (libyaml's omits the character)
    ("tab", lambda: mission_text().replace("  dt: 0.001", "\tdt: 0.001").encode(),
     "found character '\\t' that cannot start any token"),
]


@pytest.mark.parametrize("case, content, expected", BAD_MISSIONS, ids=[c[0] for c in BAD_MISSIONS])
def test_a_bad_mission_file_is_one_line(tmp_path, case, content, expected):
    path = tmp_path / "m.yaml"
    path.write_bytes(content())
    out = tmp_path / "out"
    rc = run_cli("run", path, "--out", out)
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1, rc.stderr
    assert lines[0].startswith(f"uvms: error: {path}") and expected in lines[0], lines[0]
    assert not out.exists()


def test_a_robot_description_not_in_utf8_names_its_file(tmp_path):
    robot = tmp_path / "eelume"
    robot.mkdir()
    for f in (ROOT / "robots/eelume").iterdir():
        (robot / f.name).write_bytes(f.read_bytes())
    text = (robot / "robot.yaml").read_text()
    (robot / "robot.yaml").write_bytes(("# pr\u00e9cis\n" + text).encode("latin-1"))
    rc = run_cli("info", robot)
    assert rc.returncode == 2 and rc.stderr.startswith(f"uvms: error: {robot / 'robot.yaml'}: not UTF-8")


def test_yaml_12_scalars(tmp_path):
    """A robot named `no` stays `no` (YAML 1.1 read it as false), and 1e-3 is a number."""
    d = yaml.safe_load(mission_text())
    text = yaml.safe_dump(d).replace("eelume:", "'no':", 1).replace("dt: 0.001", "dt: 1e-3")
    assert "'no':" in text and "dt: 1e-3" in text
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("'no':", "no:"))
    m = load_mission(path)
    assert list(m.robots) == ["no"] and m.dt == 0.001


def test_set_points_after_the_end_are_flagged(tmp_path):
    rc = run_cli("run", MISSION, "--out", tmp_path / "r", "--no-plots", "--duration", "3")
    assert rc.returncode == 0
    assert "set-points at t = 5" in rc.stderr and "after the end of the mission (3 s)" in rc.stderr


def test_a_closed_pipe_is_not_a_traceback():
    p = subprocess.run(" ".join([*UVMS, "info", str(ROOT / "robots/eelume")]) + " | head -n 1", shell=True,
                       capture_output=True, text=True, timeout=120)
    assert p.stdout.count("\n") == 1 and "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr


@pytest.mark.parametrize("change, words", [
    ("q_short", "configuration of size"), ("v_short", "velocity zeta of size"),
    ("tau_one", "generalized forces tau of size"), ("quat_zero", "zero or non-finite quaternion"),
    ("tau_nan", "non-finite"),
])
def test_the_python_api_checks_its_state(change, words):
    rb = load_robot(ROOT / "robots/eelume")
    q, v, tau = rb.neutral(), np.zeros(rb.nv), np.zeros(rb.nv)
    if change == "q_short":
        q = q[:-1]
    elif change == "v_short":
        v = v[:-1]
    elif change == "tau_one":
        tau = np.zeros(1)  # was broadcast to every entry
    elif change == "quat_zero":
        q[3:7] = 0.0
    else:
        tau[2] = np.nan
    with pytest.raises(StateError, match=words):
        rb.forward_dynamics(q, v, tau)


# every public function of Robot that takes a state: how to call it at (q, v, tau, current)
STATE_FUNCTIONS = {
    "check_configuration": lambda rb, q, v, tau, c: rb.check_configuration(q),
    "kinematics": lambda rb, q, v, tau, c: rb.kinematics(q, v),
    "body_placements": lambda rb, q, v, tau, c: rb.body_placements(q),
    "end_effector_pose": lambda rb, q, v, tau, c: rb.end_effector_pose(q),
    "end_effector_jacobian": lambda rb, q, v, tau, c: rb.end_effector_jacobian(q),
    "base_rotation": lambda rb, q, v, tau, c: rb.base_rotation(q),
    "base_rpy": lambda rb, q, v, tau, c: rb.base_rpy(q),
    "terms": lambda rb, q, v, tau, c: rb.terms(q, v, c),
    "mass_matrix": lambda rb, q, v, tau, c: rb.mass_matrix(q),
    "rigid_body_mass_matrix": lambda rb, q, v, tau, c: rb.rigid_body_mass_matrix(q),
    "coriolis": lambda rb, q, v, tau, c: rb.coriolis(q, v, c),
    "damping": lambda rb, q, v, tau, c: rb.damping(q, v, c),
    "restoring": lambda rb, q, v, tau, c: rb.restoring(q),
    "forward_dynamics": lambda rb, q, v, tau, c: rb.forward_dynamics(q, v, tau, c),
    "thrust_matrix": lambda rb, q, v, tau, c: rb.thrust_matrix(q),
    "thrust_matrices": lambda rb, q, v, tau, c: rb.thrust_matrices([rb.neutral(), q]),
    "new_plant": lambda rb, q, v, tau, c: rb.new_plant(q, v),
    "new_kinematics": lambda rb, q, v, tau, c: rb.new_kinematics(q, v),
    "configuration": lambda rb, q, v, tau, c: rb.configuration(q[:3], q[[6, 3, 4, 5]], q[7:]),
}
# (the change, the words of the StateError): NaN or inf in each part of the state, a wrong size
NON_FINITE = [
    ("q_position_nan", r"eelume: the configuration has non-finite entries \(base position\)"),
    ("q_joint_nan", r"eelume: the configuration has non-finite entries \(joint 'joint2'\)"),
    ("q_joint_inf", r"eelume: the configuration has non-finite entries \(joint 'joint4'\)"),
    ("q_quaternion_nan", r"eelume: base quaternion: a zero or non-finite quaternion"),
    ("q_quaternion_zero", r"eelume: base quaternion: a zero or non-finite quaternion"),
    ("q_short", r"eelume: (expected a configuration of size 11|expected 4 joint values"
                r"|configurations: expected numbers)"),
    ("v_nan", r"eelume: velocity zeta has non-finite entries"),
    ("tau_inf", r"eelume: generalized forces tau has non-finite entries"),
    ("current_nan", r"eelume: current velocity has non-finite entries"),
    ("current_function_nan", r"eelume: current velocity at t = 0.0 has non-finite entries"),
]
STATE_PARAMETERS = {"q", "qs", "v", "tau", "current", "position", "quaternion", "joints"}


def _takes(name: str, change: str) -> bool:
    """Whether the function ``name`` takes the part of the state ``change`` breaks."""
    import inspect

    from uvms.model.robot import Robot

    params = set(inspect.signature(getattr(Robot, name)).parameters)
    part = change.split("_")[0]
    return bool(params & {"q", "qs", "position", "quaternion", "joints"}) if part == "q" else part in params


def test_the_state_functions_are_every_public_function_that_takes_a_state():
    """The table below is complete: a new public function of Robot with a state argument is in it."""
    import inspect

    from uvms.model.robot import Robot

    takes_state = {name for name, fn in inspect.getmembers(Robot, inspect.isfunction)
                   if not name.startswith("_") and set(inspect.signature(fn).parameters) & STATE_PARAMETERS}
    assert takes_state == set(STATE_FUNCTIONS)


@pytest.mark.parametrize("function, change, words", [
    pytest.param(f, c, w, id=f"{f}-{c}")
    for f in sorted(STATE_FUNCTIONS) for c, w in NON_FINITE if _takes(f, c)])
def test_every_public_function_of_robot_checks_its_state(eelume, function, change, words):
    """Each function of Robot that takes a state raises the StateError the docs promise, naming
    the robot and the quantity, for a non-finite or mis-sized part of the state it takes (a NaN
    in the base position or a joint gave numbers or NaN)."""
    rb = eelume
    q, v, tau, current = rb.neutral(), np.zeros(rb.nv), np.zeros(rb.nv), None
    if change == "q_position_nan":
        q[1] = np.nan
    elif change == "q_joint_nan":
        q[8] = np.nan
    elif change == "q_joint_inf":
        q[10] = np.inf
    elif change == "q_quaternion_nan":
        q[4] = np.nan
    elif change == "q_quaternion_zero":
        q[3:7] = 0.0
    elif change == "q_short":
        q = q[:-1]
    elif change == "v_nan":
        v[7] = np.nan
    elif change == "tau_inf":
        tau[0] = np.inf
    elif change == "current_nan":
        current = [0.0, np.nan, 0.0]
    else:
        current = lambda t: np.array([0.0, 0.0, np.nan])  # noqa: E731
    with pytest.raises(StateError, match=words):
        STATE_FUNCTIONS[function](rb, q, v, tau, current)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rel") / "run"
    assert run_cli("run", MISSION, "--out", out, "--no-plots", "--duration", "0.5").returncode == 0
    assert not (out / ".uvms-run.lock").exists()  # released at the end
    return out


@pytest.mark.parametrize("damage", ["truncated_log", "garbage_log", "corrupt_summary"])
def test_a_damaged_results_folder_is_one_line(short_run, tmp_path, damage):
    folder = tmp_path / "copy"
    folder.mkdir()
    for f in short_run.iterdir():
        (folder / f.name).write_bytes(f.read_bytes())
    if damage == "truncated_log":
        data = (folder / "log.npz").read_bytes()
        (folder / "log.npz").write_bytes(data[: len(data) // 2])
        what = "log.npz: unreadable log"
    elif damage == "garbage_log":
        (folder / "log.npz").write_bytes(b"PK\x03\x04" + b"\x00" * 100)
        what = "log.npz: unreadable log"
    else:
        (folder / "summary.json").write_text("{broken")
        what = "summary.json: unreadable summary"
    commands = [("plot", folder), ("export", folder, "--format", "csv"), ("compare", folder, short_run,
                                                                          "--out", tmp_path / "cmp")]
    if damage != "corrupt_summary":
        commands.append(("view", folder))
    for cmd in commands:
        rc = run_cli(*cmd)
        lines = rc.stderr.strip().splitlines()
        assert rc.returncode == 2 and len(lines) == 1 and what in lines[0], (cmd, rc.stderr)


def test_output_paths_that_cannot_be_written(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    rc = run_cli("run", MISSION, "--out", afile / "sub", "--no-plots", "--duration", "0.1")
    assert rc.returncode == 2 and "cannot write the results folder" in rc.stderr, rc.stderr


def test_a_results_folder_in_use_is_refused_and_a_stale_lock_is_not(tmp_path):
    """A live process's lock (this test's own process stands for a running uvms) refuses a second
    run into the folder; the lock of a process that is gone does not."""
    import os

    out = tmp_path / "r"
    out.mkdir()
    (out / ".uvms-run.lock").write_text(str(os.getpid()))
    rc = run_cli("run", MISSION, "--out", out, "--no-plots", "--duration", "0.1", "--force")
    assert rc.returncode == 2 and "in use by another uvms run" in rc.stderr
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (out / ".uvms-run.lock").write_text(dead)
    rc = run_cli("run", MISSION, "--out", out, "--no-plots", "--duration", "0.1", "--force")
    assert rc.returncode == 0, rc.stderr
    assert (out / "summary.json").is_file() and not (out / ".uvms-run.lock").exists()


def eelume_copy(tmp_path: Path, urdf=lambda s: s, yaml_text=lambda s: s) -> Path:
    robot = tmp_path / "eelume"
    robot.mkdir()
    (robot / "eelume.urdf").write_text(urdf((ROOT / "robots/eelume/eelume.urdf").read_text()))
    (robot / "robot.yaml").write_text(yaml_text((ROOT / "robots/eelume/robot.yaml").read_text()))
    return robot


LINK5 = ('<mass value="7.9950"/><inertia ixx="0.028882" ixy="0" ixz="0" iyy="0.105651" iyz="0" '
         'izz="0.105651"/>')
INERTIAL5 = f'<inertial><origin xyz="0.185 0 0.02" rpy="0 0 0"/>{LINK5}</inertial>'
BAD_URDFS = [
    ("nan-mass", lambda s: s.replace('<mass value="7.9950"/>', '<mass value="nan"/>'),
     lambda s: s, "link 'link5'.inertial.mass: expected a finite mass >= 0"),
    ("triangle", lambda s: s.replace(LINK5, '<mass value="8"/><inertia ixx="1.0" ixy="0" ixz="0" iyy="0.1" '
                                            'iyz="0" izz="0.1"/>'),
     lambda s: s, "link 'link5'.inertial.inertia: principal moments"),
    ("not-psd", lambda s: s.replace(LINK5, '<mass value="8"/><inertia ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" '
                                           'iyz="0" izz="0.1"/>'),
     lambda s: s, "not positive semi-definite"),
    ("volume-no-inertial", lambda s: s.replace(INERTIAL5, ""),
     lambda s: s, "links.link5.volume: link 'link5' displaces water but has no <inertial>"),
    ("massless-joint", lambda s: s.replace(INERTIAL5, ""),
     lambda s: s.replace("  link5: {<<: *eel, volume: 0.0078}\n", "")
     .replace("  joint4: {armature: 1.0}\n", ""),
     "M(theta) is singular: joint4"),
    # urdfdom's own "Error:" line becomes part of the one line, instead of reaching stderr first
    ("undefined-link", lambda s: s.replace('<parent link="link4"/>', '<parent link="link9"/>'), lambda s: s,
     "joint 'joint4'.parent: malformed URDF: names link 'link9', which the file does not define"),
    ("urdfdom-error", lambda s: s.replace('<limit lower="-1.134464" upper="1.134464" effort="17.0" '
                                          'velocity="1.0"/>', ""), lambda s: s,
     "Pinocchio cannot build the model: "),
]


@pytest.mark.parametrize("case, urdf, robot_yaml, expected", BAD_URDFS, ids=[c[0] for c in BAD_URDFS])
def test_a_non_physical_robot_is_one_line(tmp_path, case, urdf, robot_yaml, expected):
    robot = eelume_copy(tmp_path, urdf, robot_yaml)
    rc = run_cli("info", robot)
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1, rc.stderr
    assert lines[0].startswith("uvms: error: ") and expected in lines[0], lines[0]


def test_sigterm_keeps_the_partial_results(tmp_path):
    """`kill` (SIGTERM) during a run: the loop stops, the log up to then and the summary are
    written (status terminated, health failed), exit 143; the folder's lock is released."""
    import json
    import signal

    out = tmp_path / "r"
    p = subprocess.Popen([*UVMS, "run", str(MISSION), "--out", str(out), "--no-plots"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stderr.readline()
    while first and "real-time factor" not in first:  # the first progress line: inside the loop
        first = p.stderr.readline()
    p.send_signal(signal.SIGTERM)
    _, rest = p.communicate(timeout=120)
    err = first + rest
    assert p.returncode == 143, err
    assert "Traceback" not in err and "terminated (SIGTERM) at t = " in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "terminated" and summary["health"]["verdict"] == "failed"
    with np.load(out / "log.npz") as log:
        t = log["t"]
    assert 0 < t[-1] < 150.0 and t[-1] == pytest.approx(summary["simulated_time"])
    assert not (out / ".uvms-run.lock").exists()


PAPER = ROOT / "config/missions/paper.yaml"


def _wait_for(path: Path, p: subprocess.Popen, timeout: float = 120.0) -> None:
    import time

    end = time.monotonic() + timeout
    while not path.is_file():
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < end, f"{path} did not appear"
        time.sleep(0.05)


def test_sigkill_leaves_the_last_checkpoint_readable(tmp_path):
    """A run killed outright (SIGKILL: no handler runs) leaves its last checkpoint: a log that
    plot and view read, and a summary marked incomplete; the next run into the folder takes over
    its stale lock and its half-written temporary files."""
    import json
    import signal

    out = tmp_path / "r"
    p = subprocess.Popen([*UVMS, "run", str(PAPER), "--out", str(out), "--no-plots",
                          "--checkpoint-every", "0.3"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    _wait_for(out / "summary.json", p)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "incomplete" and "checkpoint at t = " in summary["message"]
    with np.load(out / "log.npz") as log:
        t = log["t"]
    assert 0 < t[-1] < 180.0 and t[-1] == pytest.approx(summary["simulated_time"])
    assert run_cli("plot", out).returncode == 0
    assert (out / "fig1_operation_point_virtual_line.png").is_file()
    rc = run_cli("view", out)
    assert rc.returncode == 0 and (out / "mission.html").is_file(), rc.stderr
    (out / ".log.npz.abc123.npz").write_bytes(b"half")  # as a kill during a write leaves it
    rc = run_cli("run", MISSION, "--out", out, "--no-plots", "--duration", "0.2", "--force")
    assert rc.returncode == 0, rc.stderr
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []


def test_a_summary_is_never_beside_a_folder_plot_and_view_refuse(tmp_path, monkeypatch):
    """summary.json is what marks a folder as results (a checkpoint's too): a process killed
    after any one of the writes leaves no summary beside a missing log or mission.yaml."""
    from uvms.app import cli, results

    out = tmp_path / "r"
    seen: list[tuple[str, set[str]]] = []
    write = results.atomic_write

    def recording(path, fn, *rest):
        write(path, fn, *rest)
        seen.append((Path(path).name, {x.name for x in out.iterdir() if not x.name.startswith(".")}))

    monkeypatch.setattr(results, "atomic_write", recording)
    assert cli.main(["run", str(MISSION), "--out", str(out), "--no-plots", "--duration", "20",
                     "--checkpoint-every", "0.02"]) == 0
    assert len(seen) >= 6  # at least one checkpoint and the end
    for name, present in seen:  # the folder as a kill right after this write would leave it
        if "summary.json" in present:
            assert {"log.npz", "mission.yaml"} <= present, (name, present)
    assert results.mission_robots(out)


def test_a_run_stopped_before_its_first_write_leaves_no_folder(tmp_path, monkeypatch, capsys):
    """A fault while the step compiles (after the results folder was made, before anything is
    written in it): one line, exit 1, and the folder this run created is gone."""
    from uvms.app import cli
    from uvms.sim.simulation import Simulation

    def full_disk(self):
        raise OSError(27, "File too large")

    monkeypatch.setattr(Simulation, "prepare", full_disk)
    out = tmp_path / "new" / "r"
    assert cli.main(["run", str(MISSION), "--out", str(out), "--no-plots"]) == 1
    assert capsys.readouterr().err.strip().splitlines()[-1] == "uvms: error: File too large"
    assert not out.exists()


def _file_size_limit(limit: int):
    """A child process whose files cannot grow beyond ``limit`` bytes, as on a full disk (EFBIG
    instead of ENOSPC: the same OSError on write)."""
    import resource
    import signal

    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails instead of killing the process
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_full_disk_is_one_line_and_keeps_the_files_before(tmp_path):
    """The log cannot be written: one line naming the file, the reason and what was written, exit
    1, no temporary file left; with --force over an earlier run, its files stay as they were."""
    out = tmp_path / "r"
    args = [*UVMS, "run", str(PAPER), "--out", str(out), "--no-plots", "--duration", "5"]
    limit = _file_size_limit(100_000)
    p = subprocess.run(args, capture_output=True, text=True, timeout=300, preexec_fn=limit)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[-1].startswith("uvms: error: ")
    assert "log.npz: could not be written (File too large)" in lines[-1]
    assert "written before it: nothing" in lines[-1]
    assert not out.exists()  # no temporary file, no lock: the folder this run made is gone
    # an earlier run's results survive a failed --force over them
    assert run_cli("run", PAPER, "--out", out, "--no-plots", "--duration", "1").returncode == 0
    before = {x.name: x.read_bytes() for x in out.iterdir()}
    p = subprocess.run([*args, "--force"], capture_output=True, text=True, timeout=300, preexec_fn=limit)
    assert p.returncode == 1 and "the file there before is unchanged" in p.stderr, p.stderr
    assert {x.name: x.read_bytes() for x in out.iterdir()} == before


def test_a_log_that_may_not_fit_on_the_disk_is_refused(tmp_path, monkeypatch, capsys):
    """Before anything is written: the estimate, the free space and the keys that fix it."""
    import shutil

    from uvms.app import cli, runner

    free = 5 * 2**20
    usage = shutil._ntuple_diskusage(10 * free, 9 * free, free)
    monkeypatch.setattr(runner.shutil, "disk_usage", lambda p: usage)
    rc = cli.main(["run", str(PAPER), "--out", str(tmp_path / "r"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "MB free under" in err[0] and "simulation.log_every" in err[0] and str(PAPER) in err[0]
    assert not (tmp_path / "r").exists()


def test_ctrl_c_again_while_the_results_are_written(tmp_path):
    """Ctrl-C pressed over and over (a user who keeps pressing it): the first stops the loop, the
    ones while the results are written wait for them; the log and summary are whole, exit 130."""
    import json
    import signal
    import time

    out = tmp_path / "r"
    p = subprocess.Popen([*UVMS, "run", str(PAPER), "--out", str(out)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    while line and "real-time factor" not in line:
        line = p.stderr.readline()
    while p.poll() is None:
        p.send_signal(signal.SIGINT)
        time.sleep(0.01)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "Traceback" not in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    with np.load(out / "log.npz") as log:
        assert log["t"][-1] == pytest.approx(summary["simulated_time"])
    assert sorted(x.name for x in out.iterdir() if x.name.startswith(".")) == []


@pytest.mark.parametrize("delay", [0.05, 0.4, 1.0])
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_ctrl_c_in_the_start_up_is_one_line(tmp_path, delay, sig):
    """Ctrl-C or SIGTERM while the interpreter loads numba, Pinocchio and the models (or, on a
    fast machine, already in the loop): never a traceback, never ignored; exit 130 or 143."""
    import signal
    import time

    out = tmp_path / "r"
    # the delay counts from the command's first line (the `uvms` executable's import of the cli
    # module): before it, a Ctrl-C meets the interpreter's own start-up (site, the editable
    # install's finder), which prints Python's traceback (or, seen once in a suite run, loses it)
    ready = "import os; from uvms.app.cli import entry; os.write(1, b'ready\\n'); entry()"
    p = subprocess.Popen([sys.executable, "-c", ready, "run", str(PAPER), "--out", str(out), "--no-plots"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline() == "ready\n"
    time.sleep(delay)
    p.send_signal(getattr(signal, sig))
    _, err = p.communicate(timeout=120)
    assert p.returncode == (130 if sig == "SIGINT" else 143) and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    what, in_loop = (("interrupted", "interrupted by the user") if sig == "SIGINT" else
                      ("terminated (SIGTERM)", "terminated (SIGTERM) at t ="))
    assert (f"{what} during the start-up; nothing written" in last
            or f"{what} before the simulation started" in last or in_loop in last), last


def _list_summary(folder: Path) -> Path:
    (folder / "summary.json").write_text("[1, 2]")
    return folder


@pytest.mark.parametrize("args, words", [
    (("run", MISSION, "--checkpoint-every", "-1"), "--checkpoint-every: expected seconds"),
    (("run", MISSION, "--checkpoint-every", "nan"), "--checkpoint-every: expected seconds"),
    (("run", MISSION, "--checkpoint-every", "abc"), "invalid float value: 'abc'"),
    (("run", MISSION, "--no-such-option"), "unrecognized arguments: --no-such-option"),
    (("export", "RUN", "--format", "xls"), "invalid choice: 'xls'"),
    (("export", "RUN"), "the following arguments are required: --format"),
    (("export", "RUN", "--format", "csv", "--out", "AFILE"), "is not a folder"),
    (("compare", "RUN", "RUN", "--out", "AFILE"), "is not a folder"),
    (("view", "LISTSUMMARY"), "expected the summary uvms run writes"),
])
def test_bad_command_lines_are_one_line(short_run, tmp_path, args, words):
    """Arguments argparse refuses, and outputs that are files, are one line with exit 2 too."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    listed = tmp_path / "listed"
    listed.mkdir()
    for f in short_run.iterdir():
        (listed / f.name).write_bytes(f.read_bytes())
    _list_summary(listed)
    subst = {"RUN": short_run, "AFILE": afile, "LISTSUMMARY": listed}
    extra = ("--out", tmp_path / "out") if args[0] == "run" else ()
    rc = run_cli(*[subst.get(a, a) if isinstance(a, str) else a for a in args], *extra)
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1 and "Traceback" not in rc.stderr, rc.stderr
    assert lines[0].startswith("uvms: error: ") and words in lines[0], lines[0]
    assert afile.read_text() == "x" and not (tmp_path / "out").exists()


def test_a_full_disk_while_the_kernels_compile_is_one_line(tmp_path):
    """A cold kernel cache on a disk that takes no more (a file-size limit): one line naming
    numba's cache folder and the reason, exit 1, no traceback, no results folder."""
    import os

    cache = tmp_path / "cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    p = subprocess.run([*UVMS, "run", str(MISSION), "--out", str(tmp_path / "r"), "--no-plots"],
                       capture_output=True, text=True, timeout=300, env=env,
                       preexec_fn=_file_size_limit(1000))
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith(f"uvms: error: {cache}: the compiled kernels could not be saved"), last
    assert "(File too large)" in last
    assert not (tmp_path / "r").exists()
