"""numba's on-disk cache shared by processes: the locked writes of :mod:`uvms.compiled`, and the
first run's compile on two processes (:mod:`uvms.app.first_compile`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from numba.core import caching

import uvms.compiled  # noqa: F401  (installs the locked writes)

pytest.importorskip("fcntl")


@pytest.fixture
def cache_folder(tmp_path, monkeypatch):
    """numba's cache folder for this test (the locked writes apply inside it)."""
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path))
    return tmp_path


def _racing_writers(tmp_path, save) -> caching.IndexDataCacheFile:
    """Two writers save two overloads of one function at once, each reading the index and then
    pausing (as a compile would between its read and its write)."""
    files = [caching.IndexDataCacheFile(str(tmp_path), "step.f-1.py311", "stamp") for _ in range(2)]
    barrier = threading.Barrier(2, timeout=10)
    for f in files:
        load = f._load_index

        def slow_load(load=load):
            index = load()
            time.sleep(0.2)  # both have read the (empty) index before either writes
            return index

        f._load_index = slow_load

    def write(f, key):
        barrier.wait()
        save(f, key, f"machine code of {key}".encode())

    keys = ["float64", "int64"]
    threads = [threading.Thread(target=write, args=(f, k)) for f, k in zip(files, keys, strict=True)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return caching.IndexDataCacheFile(str(tmp_path), "step.f-1.py311", "stamp")


def test_two_writers_at_once_keep_both_overloads_each_with_its_own_code(cache_folder):
    reader = _racing_writers(cache_folder, caching.IndexDataCacheFile.save)
    assert reader.load("float64") == b"machine code of float64"
    assert reader.load("int64") == b"machine code of int64"


def test_numba_s_own_writes_lose_one_of_them(cache_folder):
    """The race the lock closes is real: numba's unlocked writes give both overloads the same data
    file, so one key is lost or names the other's code."""
    from uvms.compiled._cache import NUMBA_SAVE, _locked_save

    assert caching.IndexDataCacheFile.save is _locked_save and NUMBA_SAVE is not _locked_save
    unlocked = NUMBA_SAVE
    reader = _racing_writers(cache_folder, unlocked)
    got = {k: reader.load(k) for k in ["float64", "int64"]}
    assert got != {"float64": b"machine code of float64", "int64": b"machine code of int64"}


def test_the_data_file_is_whole_before_the_index_names_it(cache_folder):
    f = caching.IndexDataCacheFile(str(cache_folder), "step.g-1.py311", "stamp")
    save_data, seen = f._save_data, []

    def checked_save_data(name, data):
        seen.append(f._load_index().get("float64"))  # what a reader would find now
        save_data(name, data)

    f._save_data = checked_save_data
    f.save("float64", b"code")
    assert seen == [None] and f.load("float64") == b"code"


def test_outside_numba_s_cache_folder_the_write_is_numba_s_own(tmp_path, monkeypatch):
    """Another library's cache (numba's default, next to its sources) gets no lock file of ours."""
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "uvms-cache"))
    f = caching.IndexDataCacheFile(str(tmp_path / "elsewhere"), "lib.h-1.py311", "stamp")
    (tmp_path / "elsewhere").mkdir()
    f.save("float64", b"code")
    assert f.load("float64") == b"code"
    assert not list((tmp_path / "elsewhere").glob(".uvms-cache-lock"))


# -- the first run's compile on two processes ------------------------------------------------------
ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config/missions/paper.yaml"


class _Robot:
    def __init__(self, staged: bool):
        self.staged = staged


class _Sim:
    def __init__(self, *staged: bool):
        self.robots = {f"r{i}": _Robot(s) for i, s in enumerate(staged)}


@pytest.mark.parametrize(("cached", "env", "cores", "locked", "expected"), [
    (False, None, 2, True, True),
    (True, None, 2, True, False),  # the step is in the cache: nothing to share
    (False, "1", 2, True, False),  # the user's choice
    (False, None, 1, True, False),  # one core: a helper would only compete
    (False, None, 2, False, False),  # no locked cache writes (Windows): not safe
])
def test_a_helper_only_when_it_can_shorten_the_compile(monkeypatch, cached, env, cores, locked, expected):
    """(Every robot staged: the next test.)"""
    from uvms.app import first_compile

    monkeypatch.setattr("uvms.compiled.kernels_cached", lambda: cached)
    monkeypatch.setattr("uvms.compiled.CACHE_WRITES_LOCKED", locked)
    monkeypatch.setattr(first_compile, "_cores", lambda: cores)
    if env is None:
        monkeypatch.delenv(first_compile.ENV, raising=False)
    else:
        monkeypatch.setenv(first_compile.ENV, env)
    assert first_compile.wanted() is expected


def test_a_helper_is_stopped_when_no_robot_runs_compiled():
    """``uvms run`` starts the helper before it knows the robots; when every robot turns out to
    be staged (Python plugins), there is no compiled step to share: the helper is stopped and
    reaped, and this process prepares alone."""
    from uvms.app import first_compile

    class StagedSim(_Sim):
        prepared = 0

        def prepare(self):
            self.prepared += 1
            return 0.0

    sim = StagedSim(True, True)
    helper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        first_compile.prepare(sim, helper)
        assert helper.returncode is not None  # killed and waited for
        assert sim.prepared == 1
    finally:
        if helper.poll() is None:
            helper.kill()
            helper.wait()


def test_the_helper_loads_the_mission_with_the_command_s_overrides(tmp_path):
    """``uvms run --set`` can change a robot's types (another controller): the helper loads the
    mission with the same overrides, or it would compile another step. A misspelt key makes the
    helper's load fail as the command's does (the helper's output goes nowhere in a run)."""
    from uvms.app import first_compile

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    cmd = [sys.executable, "-m", first_compile.__name__, str(PAPER), str(os.getpid())]
    p = subprocess.run(cmd, input="robots.eelume.controller.no_such_gain: 1\n", capture_output=True,
                       text=True, env=env, timeout=120)
    assert p.returncode != 0
    assert "robots.eelume.controller.no_such_gain" in p.stderr, p.stderr


PROBE = """
import json, math, sys
from numba.core import event
from uvms.app import first_compile
from uvms.app.mission import load_mission
from uvms.sim.simulation import Simulation

names = []
class Compiles(event.Listener):
    def on_start(self, e):
        names.append(e.data["dispatcher"].py_func.__name__)
    def on_end(self, e):
        pass
event.register("numba:compile", Compiles())
helper = first_compile.start(sys.argv[1])  # before the load, as `uvms run` does
m = load_mission(sys.argv[1])
m.duration = 1.0
sim = Simulation(m)
parallel = helper is not None
first_compile.prepare(sim, helper, patience=math.inf)  # the suite's load must not decide who compiles what
r = sim.run()
import numpy as np
np.savez(sys.argv[2], **r.log)
print(json.dumps({"parallel": parallel, "compiled": sorted(set(names))}))
"""


def _cold_compile(tmp_path, name: str) -> tuple[dict, Path]:
    """The probe above in a new process with a new empty cache: what it compiled, and its log."""
    from uvms.app import first_compile

    env = {k: v for k, v in os.environ.items() if k != first_compile.ENV}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / f"cache-{name}")
    log = tmp_path / f"{name}.npz"
    p = subprocess.run([sys.executable, "-c", PROBE, str(PAPER), str(log)], env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.splitlines()[-1]), log


@pytest.mark.slow
def test_the_first_compile_on_two_processes_shares_the_work_and_runs_the_same(tmp_path):
    """With an empty cache, the helper compiles its share (this process then loads it from the
    cache and compiles none of it), and the run's log is bitwise the one this test's
    process gets from its own cache (another compile of the same code)."""
    import numba

    from uvms.app import first_compile
    from uvms.app.mission import load_mission
    from uvms.sim import step
    from uvms.sim.simulation import Simulation

    if first_compile._cores() < 2:
        pytest.skip("one core: the first compile stays in one process")
    helpers_share = {"sense", "finish_step", "euler_step", "advance_reference", "team_references"}
    step_functions = {n: getattr(step, n) for n in helpers_share}
    # the names are the step's own compiled functions (a rename would make the check below empty)
    assert all(isinstance(f, numba.core.registry.CPUDispatcher) for f in step_functions.values())
    two, two_log = _cold_compile(tmp_path, "two")
    assert two["parallel"]
    assert not helpers_share & set(two["compiled"]), two["compiled"]
    assert {"task_priority", "allocate_into", "team_advance", "mission_steps"} <= set(two["compiled"])
    m = load_mission(PAPER)
    m.duration = 1.0
    here = Simulation(m).run().log
    with np.load(two_log) as cold:
        assert sorted(cold.files) == sorted(here)
        for k in here:
            assert np.array_equal(cold[k], here[k]), k


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


@pytest.mark.skipif(not list(Path("/proc/self/task").glob("*/children")),
                    reason="reads the process tree from /proc (CONFIG_PROC_CHILDREN)")
@pytest.mark.parametrize("phase", ["load", "step"])
def test_ctrl_c_during_the_first_compile_stops_the_helper_too(tmp_path, phase):
    """Ctrl-C to the command alone (not to its process group) while both processes compile, as
    the command loads the mission (compiling the models' kernels) or compiles the step: one
    line, exit 130, no results folder, and no helper left compiling. A Ctrl-C raised as an
    exception inside numba's compile was once swallowed by an llvmlite callback."""

    from uvms.app import first_compile

    if first_compile._cores() < 2:
        pytest.skip("one core: no helper")
    env = {k: v for k, v in os.environ.items() if k != first_compile.ENV}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "empty")
    out = tmp_path / "r"
    # 1 s: the warning that set-points come after the end is the line just before the step's compile
    cmd = [sys.executable, "-m", "uvms.app.cli", "run", str(PAPER), "--out", str(out), "--no-plots",
           "--duration", "1"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=env)
    try:
        _interrupt_while_compiling(p, phase, out)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text(errors="replace")
    except OSError:  # gone already
        return ""


def _interrupt_while_compiling(p: subprocess.Popen, phase: str, out: Path) -> None:
    import signal

    line = p.stderr.readline()  # the first line says what the silence that follows is
    assert line.startswith("uvms: compiling the simulation kernels"), line
    deadline = time.monotonic() + 30
    helpers = []
    while not helpers and time.monotonic() < deadline:
        helpers = [c for c in _children(p.pid) if "uvms.app.first_compile" in _cmdline(c)]
        time.sleep(0.05)
    assert len(helpers) == 1
    if phase == "step":  # the mission is loaded: the next thing is the step's compile
        line = p.stderr.readline()
        assert "after the end of the mission" in line, line
        assert Path(f"/proc/{helpers[0]}").exists()  # still compiling its share
    time.sleep(0.5)  # both compiling
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith("uvms: interrupted"), err
    deadline = time.monotonic() + 10  # the helper sees its parent gone within 0.2 s
    while Path(f"/proc/{helpers[0]}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not Path(f"/proc/{helpers[0]}").exists()
    assert not out.exists()
