"""The first run's compile of a mission's step, on two processes.

With no compiled step in numba's cache (the first run after installing or changing uvms),
:func:`prepare` starts a helper process (``python -m uvms.app.first_compile``) that loads the
same mission and compiles the team's stages and the later stages of every compiled robot's step
(``conclude``: the log row, the dynamics, the Euler step, the reference models), while this
process compiles the earlier ones (``sense``, ``plan``, the controller, ``actuate``). Both write
numba's on-disk cache, whose writes :mod:`uvms.compiled` locks; the compile of
:func:`~uvms.sim.step.mission_steps` then loads the helper's functions from it instead of
compiling them again. The compiled code is the same either way: only who compiles which
function changes.

Used by ``uvms run``; the Python API (:meth:`~uvms.sim.simulation.Simulation.prepare`) and a
campaign's workers (already one process per core) compile in their own process.
``UVMS_COMPILE_PROCESSES=1`` keeps ``uvms run`` to one process too.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ENV = "UVMS_COMPILE_PROCESSES"  # "1": the first compile in one process


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def wanted(sim) -> bool:
    """Whether a helper would shorten this simulation's compile: the step is not in the cache,
    a robot runs compiled, there are two cores and the user has not said otherwise."""
    from .. import compiled

    return (os.environ.get(ENV, "") != "1" and _cores() >= 2 and compiled.CACHE_WRITES_LOCKED
            and not compiled.kernels_cached() and any(not r.staged for r in sim.robots.values()))


def _distinct(sim) -> list:
    """One compiled robot per numba type of its step's state (robots of one type share code)."""
    import numba

    seen, out = set(), []
    for r in sim.robots.values():
        t = numba.typeof(r.loop.ref)
        if not r.staged and t not in seen:
            seen.add(t)
            out.append(r)
    return out


def compile_early(r) -> None:
    """This process's share for robot ``r`` (a :class:`~uvms.sim.robot.SimRobot`): the stages
    of :func:`~uvms.sim.step.robot_step` up to the applied forces."""
    from numba import typeof
    from numba.types import float64

    from ..sim.step import actuate, control_stage, plan, sense

    loop, signals = typeof(r.loop.ref), typeof(r.signals.ref)
    sense.compile((loop,))
    plan.compile((typeof(r.stack.ref), signals))
    control_stage.compile((loop, float64))
    actuate.compile((typeof(r.plant.ref), typeof(r.sensed.ref), typeof(r.alloc.ref), signals))


def compile_late(sim) -> None:
    """The helper's share: for every robot type :func:`~uvms.sim.step.conclude`, which compiles
    everything after the applied forces (its own, inlined, layer is not what the step uses: its
    callees are), then the team's stages (the schemes' references and reference models, the
    mission's log row)."""
    from numba import typeof
    from numba.types import float64, int64

    from ..sim.step import conclude, team_advance, team_references

    for r in reversed(_distinct(sim)):  # the other process starts from the first
        conclude.compile((typeof(r.loop.ref), float64, int64, int64))
    # last: team_references in the cache says "compiled" (uvms.compiled.kernels_cached), and a
    # first run stopped before its end is not one
    team = typeof(sim.team.ref)
    team_advance.compile((team, float64))
    team_references.compile((team, int64))


def start(mission) -> subprocess.Popen:
    """The helper process, given the mission's resolved data on its standard input."""
    import yaml

    root = str(Path(__file__).resolve().parents[2])  # this uvms, installed or not
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}
    proc = subprocess.Popen([sys.executable, "-m", __name__, str(mission.file), str(os.getpid())],
                            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=env)
    try:
        proc.stdin.write(yaml.safe_dump(mission.data, sort_keys=False).encode())
        proc.stdin.close()
    except OSError:  # it could not start its work: this process compiles everything
        proc.kill()
        with contextlib.suppress(OSError):
            proc.stdin.close()
    return proc


def prepare(sim, patience: float = 1.0) -> float:
    """:meth:`~uvms.sim.simulation.Simulation.prepare`, on two processes when :func:`wanted`;
    returns the seconds it took. The helper is waited for at most ``patience`` times as long as
    this process's own share took (the shares are about equal); then this process compiles
    whatever is still missing itself."""
    if not wanted(sim):
        return sim.prepare()
    t0 = time.perf_counter()
    try:
        helper = start(sim.mission)
    except OSError:  # no process to be had (fork refused): one process
        return sim.prepare()
    try:
        for r in _distinct(sim):
            compile_early(r)
        try:
            helper.wait(timeout=patience * (time.perf_counter() - t0))
        except subprocess.TimeoutExpired:
            pass
        sim.prepare()  # loads what the helper has written, compiles the rest
    finally:
        if helper.poll() is None:
            helper.kill()  # a stopped compile, or done without it: its writes are whole files
        helper.wait()
    return time.perf_counter() - t0


def _stop_with(parent: int) -> None:
    """Exit as soon as the process that started this helper is gone (stopped by a signal, or
    killed outright): its compile is over, and a compile of its own would only be wasted."""
    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(0)


def _helper(argv: list[str]) -> int:
    """``python -m uvms.app.first_compile MISSION PARENT_PID``: the mission's data on standard
    input. The process is tuned as the command's own (:func:`uvms.app.cli._tune_the_process`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)  # the terminal's Ctrl-C: stop, without a word
    threading.Thread(target=_stop_with, args=(int(argv[1]),), daemon=True).start()
    from .cli import _tune_the_process

    _tune_the_process()
    import yaml

    from ..sim.simulation import Simulation
    from .mission import mission_from_data

    compile_late(Simulation(mission_from_data(yaml.safe_load(sys.stdin.buffer), Path(argv[0]))))
    return 0


if __name__ == "__main__":
    sys.stdout.flush()
    os._exit(_helper(sys.argv[1:]))  # no teardown of numba and LLVM: the cache is written
