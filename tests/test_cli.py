"""What a user sees of the command line: --version, where results go, what the run prints, and
that the README's own sequence (make run, then uvms view) works."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from uvms import __version__
from uvms.app.mission import load_mission

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config/missions/eelume_alone.yaml"
UVMS = [sys.executable, "-m", "uvms.app.cli"]


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_version():
    rc = run_cli("--version")
    assert rc.returncode == 0 and rc.stdout.strip() == f"uvms {__version__}"


def test_a_copy_of_a_mission_writes_to_a_folder_of_its_own_name(tmp_path):
    """The copy keeps the original's `name:`; its results go to results/<file name>."""
    data = yaml.safe_load(MISSION.read_text().replace("../../robots", str(ROOT / "robots")))
    copy = tmp_path / "eelume_beta60.yaml"
    data["robots"]["eelume"]["controller"]["beta"] = 60.0
    copy.write_text(yaml.safe_dump(data))
    rc = run_cli("run", copy, "--no-plots", "--duration", "0.5", cwd=tmp_path)
    assert rc.returncode == 0, rc.stderr
    assert (tmp_path / "results/eelume_beta60/summary.json").is_file()
    assert not (tmp_path / "results/eelume_alone").exists()
    # the final line lists the files written
    assert rc.stdout.strip().endswith("log.npz, mission.yaml, summary.json")


def test_progress_in_a_log_file_is_one_line_per_tenth(tmp_path):
    rc = run_cli("run", MISSION, "--out", tmp_path / "r", "--no-plots", "--duration", "20")
    lines = [x for x in rc.stderr.splitlines() if "real-time factor" in x]
    assert rc.returncode == 0 and 9 <= len(lines) <= 11, rc.stderr
    assert lines[-1].split("t =")[1].strip().startswith("20.00 / 20.0")


def test_view_after_run_html_replaces_its_own_recording(tmp_path):
    """`make run` writes mission.html; `uvms view` on the same folder then replaces it."""
    out = tmp_path / "r"
    assert run_cli("run", MISSION, "--out", out, "--no-plots", "--duration", "0.5", "--html").returncode == 0
    first = (out / "mission.html").stat().st_mtime_ns
    rc = run_cli("view", out)
    assert rc.returncode == 0, rc.stderr
    assert (out / "mission.html").stat().st_mtime_ns > first
    other = tmp_path / "other.html"
    other.write_text("mine")
    rc = run_cli("view", out, "--out", other)  # a file of the user's: still refused without --force
    assert rc.returncode == 2 and other.read_text() == "mine"


def test_the_water_density_is_the_missions(tmp_path):
    """The mission's environment.water_density sets the robots' buoyancy: rho g V per link."""
    data = yaml.safe_load(MISSION.read_text().replace("../../robots", str(ROOT / "robots")))
    data["environment"]["water_density"] = 1000.0
    path = tmp_path / "fresh.yaml"
    path.write_text(yaml.safe_dump(data))
    fresh = load_mission(path).robots["eelume"].robot
    sea = load_mission(MISSION).robots["eelume"].robot
    assert fresh.rho == 1000.0 and sea.rho == 1025.0
    np.testing.assert_allclose(fresh.hydro.up, sea.hydro.up * 1000.0 / 1025.0, rtol=1e-12)


def test_a_cold_kernel_cache_is_recognised(tmp_path, monkeypatch):
    """`uvms run` says it compiles before it does: an empty cache folder is cold, the one the
    test session has used is warm (this module's runs compiled or loaded the step)."""
    from uvms.compiled import kernels_cached

    assert run_cli("run", MISSION, "--out", tmp_path / "w", "--no-plots", "--duration", "0.1").returncode == 0
    assert kernels_cached()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "empty"))
    assert not kernels_cached()


def test_help_lists_every_command_and_a_command_line_imports_only_its_module():
    """`uvms --help` and `uvms -h run` list every command; `uvms run ...` does not import the
    modules of the other commands (meshcat's viewer, the MCAP and Parquet export)."""
    from uvms.app.cli import COMMAND_MODULES

    for args in (["--help"], ["-h", "run"]):
        rc = run_cli(*args)
        assert rc.returncode == 0
        assert all(name in rc.stdout for name in COMMAND_MODULES), rc.stdout
    rc = run_cli("view", "--help")
    assert rc.returncode == 0 and "--fps" in rc.stdout
    probe = ("import sys; from uvms.app.cli import build_parser; build_parser(['run', 'x.yaml']); "
             "print(sorted(m for m in ('uvms.app.viewer', 'uvms.app.export', 'uvms.app.compare', "
             "'uvms.app.runner') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "['uvms.app.runner']", out.stdout + out.stderr


def test_the_quick_exit_keeps_what_an_ordinary_exit_does(tmp_path):
    """uvms ends without the interpreter's teardown (uvms.app.cli.exit_now): its status, the
    whole of a buffered output through a pipe, the atexit handlers and a live non-daemon thread's
    work all survive; output that cannot be written (a full disk) is an error, not a silent 0."""
    import os
    import resource
    import signal

    code = f"""
import atexit, pathlib, sys, threading, time
from uvms.app.cli import exit_now
out = pathlib.Path({str(tmp_path)!r})
atexit.register(lambda: (out / "atexit").write_text("ran"))
def late():
    time.sleep(0.3)
    (out / "thread").write_text("done")
threading.Thread(target=late).start()
sys.stdout.write("x" * 200_000 + "\\n")
sys.stdout.write("tail\\n")  # small: it waits in the buffer until the flush
exit_now(3)
"""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # a buffered stdout

    def run(source, **kw):
        return subprocess.run([sys.executable, "-c", source], capture_output=True, text=True, timeout=60,
                              env=env, **kw)

    rc = run(code)
    assert rc.returncode == 3, rc.stderr
    assert rc.stdout.endswith("x\ntail\n") and len(rc.stdout) == 200_006
    assert (tmp_path / "atexit").read_text() == "ran"
    assert (tmp_path / "thread").read_text() == "done"
    # without another thread: the quick path itself
    code = code.replace("threading.Thread(target=late).start()", "")
    (tmp_path / "atexit").unlink()
    rc = run(code)
    assert rc.returncode == 3 and rc.stdout.endswith("x\ntail\n") and (tmp_path / "atexit").is_file()
    # stdout into a file that cannot grow (a full disk): one line, and a failure status
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (100, 100))

    small = "import sys\nfrom uvms.app.cli import exit_now\nsys.stdout.write('line\\n' * 50)\nexit_now(0)\n"
    with open(tmp_path / "out.txt", "w") as f:
        rc = subprocess.run([sys.executable, "-c", small], stdout=f,
                            stderr=subprocess.PIPE, text=True, timeout=60, env=env, preexec_fn=limit)
    assert rc.returncode == 1 and "the standard output could not be written" in rc.stderr, rc.stderr


def test_the_log_does_not_depend_on_how_references_are_counted(tmp_path):
    """uvms' code counts references inline (uvms.compiled._refcounts.inline_reference_counts);
    UVMS_ATOMIC_REFCOUNTS=1 keeps numba's own counts, compiled anew (the choice is part of the
    cache key). The log of a run is bitwise the same either way."""
    import os

    logs = {}
    for atomic in ("0", "1"):
        out = tmp_path / f"atomic{atomic}"
        rc = subprocess.run([*UVMS, "run", str(MISSION), "--out", str(out), "--no-plots", "--duration", "2"],
                            capture_output=True, text=True, timeout=600,
                            env={**os.environ, "UVMS_ATOMIC_REFCOUNTS": atomic})
        assert rc.returncode == 0, rc.stderr
        logs[atomic] = dict(np.load(out / "log.npz"))
    assert logs["0"].keys() == logs["1"].keys()
    for k in logs["0"]:
        assert np.array_equal(logs["0"][k], logs["1"][k]), k


def test_an_existing_results_folder_is_refused_before_the_mission_loads(tmp_path):
    """`uvms run --out DIR` onto a folder with files, without --force: one line, exit 2, the
    folder untouched, and no compile first (an empty cache would compile for tens of seconds
    while loading the mission; the line that announces it is never printed)."""
    out = tmp_path / "r"
    out.mkdir()
    (out / "log.npz").write_bytes(b"an earlier run")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cold"), "NUMBA_CACHE_DIR": ""}
    rc = subprocess.run([*UVMS, "run", str(MISSION), "--out", str(out), "--no-plots"], capture_output=True,
                        text=True, timeout=300, env=env)
    assert rc.returncode == 2, rc.stderr
    assert rc.stderr.strip().count("\n") == 0 and "use --force" in rc.stderr, rc.stderr
    assert "compiling" not in rc.stderr
    assert (out / "log.npz").read_bytes() == b"an earlier run" and sorted(out.iterdir()) == [out / "log.npz"]
    assert not (tmp_path / "cold" / "uvms" / "numba").exists() or not any(
        (tmp_path / "cold" / "uvms" / "numba").rglob("*.nbi"))
