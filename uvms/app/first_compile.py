"""The first run's compile of a mission's step, on two processes.

With no compiled step in numba's cache (the first run after installing or changing uvms),
``uvms run`` starts a helper process (``python -m uvms.app.first_compile``, :func:`start`)
before it loads the mission. The helper loads the same mission without the robots' checks of
M(theta) and B(theta), which this process makes and which compile the dynamics, and compiles
for every compiled robot ``sense`` (the task rows), the end of the step (``finish_step``: the
reference models, the placements) and ``conclude`` (the log row, the dynamics, the Euler step),
then the team's references. Meanwhile this process loads and checks the mission (compiling the
models' kernels) and then, in :func:`prepare`, compiles ``plan``, the controller, ``actuate``
and the schemes' reference models. Both write numba's on-disk cache, whose writes
:mod:`uvms.compiled` locks; the compile of :func:`~uvms.sim.step.mission_steps` then loads
the helper's functions from it instead of compiling them again. The compiled code is the same
either way: only who compiles which function changes.

Used by ``uvms run`` (:func:`uvms.app.runner.run_mission`); :meth:`Simulation.prepare
<uvms.sim.simulation.Simulation.prepare>` and a campaign's workers (already one process per
core) compile in their own process. The helper is started before the robots are known: for a
mission whose robots are all staged (Python plugins) :func:`prepare` stops it.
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


def wanted() -> bool:
    """Whether a helper could shorten the compile: the step is not in the cache, there are two
    cores, the cache writes are locked and the user has not said otherwise. (Whether a robot
    runs compiled is known only after the load: :func:`prepare` stops a helper that has no
    compiled step to share.)"""
    from .. import compiled

    return (os.environ.get(ENV, "") != "1" and _cores() >= 2 and compiled.CACHE_WRITES_LOCKED
            and not compiled.kernels_cached())


def _distinct(sim) -> list:
    """One compiled robot per numba type of its step's state (robots of one type share code)."""
    import numba

    seen, out = set(), []
    for r in sim.robots.values():
        if r.staged:
            continue
        t = numba.typeof(r.loop.ref)
        if t not in seen:
            seen.add(t)
            out.append(r)
    return out


def compile_early(sim) -> None:
    """This process's share, after its load of the mission: for every robot type the stages of
    :func:`~uvms.sim.step.robot_step` from the task priority to the applied forces, then the
    schemes' reference models (their functions are mostly in the cache by then: the helper's
    tasks use the same)."""
    from numba import typeof
    from numba.types import float64

    from ..sim.step import actuate, control_stage, plan, team_advance

    for r in _distinct(sim):
        signals = typeof(r.signals.ref)
        plan.compile((typeof(r.stack.ref), signals))
        control_stage.compile((typeof(r.loop.ref), float64))
        actuate.compile((typeof(r.plant.ref), typeof(r.sensed.ref), typeof(r.alloc.ref), signals))
    team_advance.compile((typeof(sim.team.ref), float64))


def compile_late(sim) -> None:
    """The helper's share: for every robot type :func:`~uvms.sim.step.sense`,
    :func:`~uvms.sim.step.finish_step` and :func:`~uvms.sim.step.conclude`, which compiles the rest
    after the applied forces (its own, inlined, layer is not what the step uses: its callees
    are), then the team's references and log row. ``finish_step`` comes before ``conclude``: by
    then the other process, which compiles the dynamics while it checks the robots, has them
    in the cache."""
    from numba import typeof
    from numba.types import float64, int64

    from ..sim.step import conclude, finish_step, sense, team_references

    for r in _distinct(sim):
        loop = typeof(r.loop.ref)
        sense.compile((loop,))
        finish_step.compile((loop, float64))
        conclude.compile((loop, float64, int64, int64))
    # last: team_references in the cache says "compiled" (uvms.compiled.kernels_cached), and a
    # first run stopped before its end is not one
    team_references.compile((typeof(sim.team.ref), int64))


def start(mission_file: str | Path, sets: dict | None = None) -> subprocess.Popen | None:
    """The helper for the mission ``mission_file`` with the dotted overrides ``sets``
    (:func:`~uvms.app.mission.load_mission`), given on its standard input; None when it would
    not help (:func:`wanted`) or cannot start. Called before this process loads the mission."""
    import yaml

    if not wanted():
        return None
    try:
        payload = yaml.safe_dump(dict(sets or {}), sort_keys=False).encode()
    except (TypeError, ValueError, yaml.YAMLError):  # overrides YAML cannot carry (the Python API)
        return None
    root = str(Path(__file__).resolve().parents[2])  # this uvms, installed or not
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}
    # absolute but not resolved: a symlinked mission anchors its relative paths where the command does
    mission = os.path.abspath(mission_file)
    try:
        proc = subprocess.Popen([sys.executable, "-m", __name__, mission, str(os.getpid())],
                                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env)
    except OSError:  # no process to be had (fork refused): one process
        return None
    try:
        proc.stdin.write(payload)
        proc.stdin.close()
    except OSError:  # it could not start its work: this process compiles everything
        with contextlib.suppress(OSError):
            proc.stdin.close()
        stop(proc)
        return None
    return proc


def stop(helper: subprocess.Popen | None) -> None:
    """Stop the helper if it still runs (a stopped compile, or one the step did not need: its
    cache writes are whole files), and reap it."""
    if helper is None:
        return
    if helper.poll() is None:
        helper.kill()
    helper.wait()


def prepare(sim, helper: subprocess.Popen | None = None, patience: float = 1.0) -> float:
    """:meth:`~uvms.sim.simulation.Simulation.prepare`, with the ``helper`` of :func:`start`
    if there is one; returns the seconds it took. The helper is waited for at most ``patience``
    times as long as this process's own share took; then this process compiles whatever is
    still missing itself."""
    t0 = time.perf_counter()
    try:
        distinct = _distinct(sim)
        if helper is None or not distinct:  # no helper, or no compiled step to share
            stop(helper)
            sim.prepare()
            return time.perf_counter() - t0
        compile_early(sim)
        try:
            helper.wait(timeout=patience * (time.perf_counter() - t0))
        except subprocess.TimeoutExpired:
            pass
        sim.prepare()  # loads what the helper has written, compiles the rest
    finally:
        stop(helper)
    return time.perf_counter() - t0


def _stop_with(parent: int) -> None:
    """Exit as soon as the process that started this helper is gone (stopped by a signal, or
    killed outright): its compile is over, and a compile of its own would only be wasted."""
    while os.getppid() == parent:
        time.sleep(0.2)
    os._exit(0)


def _helper(argv: list[str]) -> int:
    """``python -m uvms.app.first_compile MISSION PARENT_PID``: the mission's overrides on
    standard input. The process is tuned as the command's own (:func:`uvms.app.cli._tune_the_process`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)  # the terminal's Ctrl-C: stop, without a word
    threading.Thread(target=_stop_with, args=(int(argv[1]),), daemon=True).start()
    from .cli import _tune_the_process

    _tune_the_process()
    import yaml

    from ..sim.simulation import Simulation
    from .mission import load_mission

    sets = yaml.safe_load(sys.stdin.buffer) or {}
    compile_late(Simulation(load_mission(Path(argv[0]), sets, checks=False)))
    return 0


if __name__ == "__main__":
    sys.stdout.flush()
    os._exit(_helper(sys.argv[1:]))  # no teardown of numba and LLVM: the cache is written
