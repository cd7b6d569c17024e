"""``uvms run MISSION.yaml`` and ``uvms plot DIR``."""

from __future__ import annotations

import argparse
import atexit
import contextlib
import functools
import math
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import NoReturn

import yaml
from numba.core import event

from ..compiled import kernels_cached
from ..config import StrictLoader
from ..exceptions import (
    ConfigError,
    MissionError,
    ResultsWriteError,
    Terminated,
    UvmsError,
)
from ..sim.simulation import Simulation
from . import first_compile
from .health import health_lines
from .info import gain_warnings
from .mission import load_mission, steps_note
from .reports import scheme_report
from .results import (
    check_output,
    check_writable,
    prepare_output,
    release_output,
    write_checkpoint,
    write_results,
)

CHECKPOINT_EVERY = 60.0  # [s] of wall time between checkpoints of a long run's log


class Progress:
    """One status line on stderr: simulated time, wall time, real-time factor."""

    def __init__(self, duration: float, stream=None, every: float = 0.5) -> None:
        self.duration = duration
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self._last = -1e9
        self._tenth = 0
        self.tty = self.stream.isatty()

    def __call__(self, t: float, wall: float) -> None:
        now = time.perf_counter()
        final = t >= self.duration - 1e-9
        if not self.tty:  # a log file or a pipe: one line per tenth of the mission
            tenth = int(10 * t / self.duration + 1e-9) if self.duration > 0 else 10
            if tenth <= self._tenth and not final:
                return
            self._tenth = tenth
        elif now - self._last < self.every and not final:
            return
        self._last = now
        frac = min(1.0, t / self.duration) if self.duration > 0 else 1.0
        bar = "#" * int(30 * frac)
        rtf = t / wall if wall > 0 else 0.0
        line = (f"[{bar:<30}] t = {t:7.2f} / {self.duration:.1f} s  wall {wall:6.1f} s  "
                f"real-time factor {rtf:5.2f}x")
        if self.tty:
            self.stream.write("\r" + line + ("\n" if final else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def parse_sets(items: list[str]) -> dict:
    """``--set KEY=VALUE`` arguments as dotted key -> value (the value read as YAML: numbers,
    lists ``[1, 2]``, mappings ``{std: [0.1, 0.1, 0]}``, strings)."""
    out = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise UvmsError(f"--set {item}: expected KEY=VALUE, e.g. --set robots.phoenix.controller.beta=60")
        try:
            out[key.strip()] = yaml.load(text, Loader=StrictLoader)  # noqa: S506 - safe, YAML 1.2 scalars
        except yaml.YAMLError as exc:
            raise UvmsError(f"--set {item}: the value is not valid YAML ({getattr(exc, 'problem', exc)})") \
                from None
    return out


def run_mission(mission_path: Path, out: Path | None = None, duration: float | None = None,
                dt: float | None = None, plots: bool = True, force: bool = False,
                html: bool = False, live: bool = False, quiet: bool = False,
                sets: dict | None = None, checkpoint_every: float = CHECKPOINT_EVERY,
                exiting: bool = False) -> tuple[Path, dict]:
    """Load, run and write a mission; returns (results folder, summary). ``sets``: dotted mission
    keys to set first (``--set``); ``checkpoint_every``: wall seconds between checkpoints of the
    log (0: none); ``exiting``: the process exits after this (:class:`TermGuard`)."""
    # the file's name, not its `name:` key: a copy of a mission with other gains keeps the key
    out = Path(out) if out is not None else Path("results") / Path(mission_path).stem
    check_output(out, force)  # before the load, which may compile for half a minute
    notice = _CompileNotice(not quiet and not kernels_cached())
    helper = None
    try:
        helper = first_compile.start(mission_path, sets)  # on a first run: compiles beside the load
        mission, sim = _load(mission_path, out, duration, dt, sets, checkpoint_every)
        created = not Path(out).exists()
        out = prepare_output(out, force)
        try:
            with TermGuard(exiting) as guard:
                if exiting:  # until the step is compiled (in _run_into): see _stopped_in_the_compile
                    guard.at_once = functools.partial(_stopped_in_the_compile, out, created)
                outputs = (plots, html, live, quiet)
                return _run_into(out, mission, sim, outputs, guard, checkpoint_every, notice, helper)
        finally:
            release_output(out)
            if created:  # a run stopped before its first write (the step's compile) leaves no folder
                with contextlib.suppress(OSError):
                    out.rmdir()  # only if empty
    finally:
        first_compile.stop(helper)  # a mission refused, or a run stopped, before the compile
        notice.close()


class _CompileNotice(event.Listener):
    """The first run's line, printed as numba starts this run's first compile (loading the
    mission compiles the models' kernels, before the step's compile in
    :meth:`Simulation.prepare`), and never after :meth:`close` (called once the step is
    compiled)."""

    def __init__(self, active: bool) -> None:
        self.active, self.said = active, False
        if active:
            event.register("numba:compile", self)

    def on_start(self, e) -> None:
        if not self.said:
            self.said = True
            print("uvms: compiling the simulation kernels (the first run after installing or changing uvms; "
                  "about half a minute, then cached)", file=sys.stderr, flush=True)

    def on_end(self, e) -> None:
        pass

    def close(self) -> None:
        if self.active:
            self.active = False
            event.unregister("numba:compile", self)


def _load(mission_path: Path, out: Path, duration: float | None, dt: float | None, sets: dict | None,
          checkpoint_every: float) -> tuple:
    """The mission with the command's overrides and its Simulation (writing into ``out``), every
    check made before anything is written."""
    mission = load_mission(mission_path, sets)
    if duration is not None:
        if not math.isfinite(duration) or duration <= 0:
            raise MissionError(mission_path, "--duration", f"expected a duration > 0 s, found {duration}")
        mission.duration = duration
        mission.data.setdefault("simulation", {})["duration"] = duration
    if dt is not None:
        if not math.isfinite(dt) or dt <= 0:
            raise MissionError(mission_path, "--dt", f"expected a step > 0 s, found {dt}")
        mission.dt = dt
        mission.data.setdefault("simulation", {})["dt"] = dt
    if not (math.isfinite(checkpoint_every) and checkpoint_every >= 0):
        raise UvmsError(f"--checkpoint-every: expected seconds of wall time >= 0 (0: never), found "
                        f"{checkpoint_every}")
    if mission.dt > mission.duration:
        raise MissionError(mission_path, "--dt", f"dt = {mission.dt} s exceeds the duration "
                           f"{mission.duration} s")
    sim = Simulation(mission)  # before the output folder: a mission refused leaves nothing behind
    _check_disk(mission, sim, out)
    return mission, sim


def _stopped_in_the_compile(out: Path, created: bool, signum: int) -> NoReturn:
    """Ctrl-C or SIGTERM before the loop (numba compiling the step, on the first run): one line,
    the results folder released (removed if this run created it), and exit now. Why not an
    exception: numba cannot be interrupted safely while it compiles, a KeyboardInterrupt raised
    in one of llvmlite's callbacks is swallowed there and leaves the compile broken (its next
    step fails with a traceback). A helper compiling beside this process
    (:mod:`uvms.app.first_compile`) sees its parent gone and stops too."""
    what = "interrupted" if signum == signal.SIGINT else "terminated (SIGTERM)"
    try:  # nothing may escape into the compile this interrupted
        with contextlib.suppress(Exception):
            os.write(2, f"uvms: {what} before the simulation started; no results written\n".encode())
        with contextlib.suppress(Exception):
            release_output(out)
            if created:
                out.rmdir()  # only if empty
        with contextlib.suppress(Exception):
            atexit._run_exitfuncs()  # what an ordinary exit runs (a live view's server, for one)
    finally:
        os._exit(130 if signum == signal.SIGINT else 143)


def _check_disk(mission, sim: Simulation, out: Path) -> None:
    """Refuse, before anything is written, a run whose log may not fit on the disk of ``out``:
    the uncompressed size bounds log.npz (and a checkpoint replaces it, which needs the room
    twice for a moment); figures and the HTML recording add a few MB."""
    where = Path(out).absolute()
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        free = shutil.disk_usage(where).free
    except OSError:
        return  # no answer (a special file system): the writes will tell
    need = 2 * sim.log_bytes + 20 * 2**20
    if need > free:
        mb = 2.0**20
        raise MissionError(mission.file, "simulation", f"the log may take up to {sim.log_bytes / mb:.4g} MB "
                           f"on disk (uncompressed; {need / mb:.4g} MB with a checkpoint and the figures), "
                           f"more than the {free / mb:.4g} MB free under {where}: raise "
                           f"simulation.log_every (now {mission.log_every}), shorten simulation.duration, or "
                           "choose another --out")


class TermGuard:
    """SIGTERM and Ctrl-C (SIGINT) during a run. While it is ``armed`` (the start-up and the
    loop) the first one raises :class:`~uvms.exceptions.Terminated` or ``KeyboardInterrupt``, so
    that the start-up ends with one line and the loop stops with its partial results kept; it
    disarms itself as it raises, so every further one, and every one after the loop, is held in
    ``pending`` until the results are written, which are never cut short.

    At the end the handlers before are restored, or, with ``exiting`` (the command line, whose
    process only reports and exits afterwards), both signals are ignored from then on: nothing
    is left to stop, and a Ctrl-C in the interpreter's exit would print a traceback.
    """

    def __init__(self, exiting: bool = False) -> None:
        self.armed, self.exiting, self._previous = False, exiting, {}
        self.pending: list[str] = []  # the signals held while the results were written
        self.at_once = None  # while set (and armed): called with the signal, instead of raising

    def _handler(self, signum, frame) -> None:
        if self.armed and self.at_once is not None:
            at_once, self.at_once, self.armed = self.at_once, None, False  # once: a second signal waits
            at_once(signum)
        if self.armed:
            self.armed = False
            raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()
        self.pending.append(signal.Signals(signum).name)

    def __enter__(self) -> TermGuard:
        if threading.current_thread() is threading.main_thread():
            self.armed = True
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, signal.SIG_IGN if self.exiting else previous)


def _run_into(out: Path, mission, sim: Simulation, outputs: tuple[bool, bool, bool, bool],
              guard: TermGuard, checkpoint_every: float, notice: _CompileNotice,
              helper=None) -> tuple[Path, dict]:
    """The run proper, into a prepared (and locked) results folder; ``outputs``: plots, html,
    live, quiet; ``helper``: the first compile's (:func:`uvms.app.first_compile.start`)."""
    plots, html, live, quiet = outputs
    on_sample = None
    if live:
        from .viewer import LiveView, view_keys
        obj, markers = mission.object, _markers(sim)
        grasps = list(obj.grasps) if obj else []
        keys = view_keys(markers, obj is not None, grasps)
        view = LiveView({n: s.robot for n, s in mission.robots.items()}, markers=markers,
                        payload=obj.payload if obj else None, grasps=grasps)
        if not quiet:
            print(f"live view: {view.url}", file=sys.stderr)

        def on_sample(t, s, view=view):
            # the logged row of instant t: a compiled robot's live q has already moved to t + dt
            i = s.log.n - 1
            lg = s.log.data
            view.update(t, {n: lg[f"{n}.q"][i] for n in s.robots}, {k: lg[k][i] for k in keys if k in lg})
    if not quiet:
        for line in [*mission.warnings, steps_note(mission, sim.n_steps)]:
            if line:
                print(f"uvms: warning: {line}", file=sys.stderr)
        late = [t for t in sim.event_times() if t > mission.duration + 1e-9]
        if late:
            times = ", ".join(f"{t:g}" for t in late)
            print(f"uvms: warning: set-points at t = {times} s are after the end of the mission "
                  f"({mission.duration:g} s): they never apply", file=sys.stderr)
        for line in sim.slow_path:
            print(f"uvms: {line}", file=sys.stderr)
        for line in gain_warnings(mission):
            print(f"uvms: warning: robot {line}", file=sys.stderr)
    compile_time = first_compile.prepare(sim, helper)
    notice.close()
    guard.at_once = None  # from here a Ctrl-C stops the loop and keeps its results
    if compile_time > 2.0 and not quiet:
        print(f"compiled the simulation's step in {compile_time:.0f} s (the first run after installation, "
              "after a change to uvms, or of a new combination of robot, task and controller types; numba "
              "caches it for the next runs)", file=sys.stderr)
    ticker = Ticker(None if quiet else Progress(mission.duration), out, sim, checkpoint_every)
    try:
        result = sim.run(progress=ticker, on_sample=on_sample)
    finally:
        guard.armed = False  # from here SIGTERM and Ctrl-C wait until the results are written
    summary = write_results(out, result, sim)
    if not quiet:
        for line in health_lines(summary["health"]):
            print(f"uvms: {line}", file=sys.stderr)
    if result.status != "completed":
        raise SimulationStopped(result.status, result.message, out)
    for signame in guard.pending:  # after the run, while its results were written: they are whole
        status = "terminated" if signame == "SIGTERM" else "interrupted"
        raise SimulationStopped(status, f"{signame} after the run, while its results were written: the log "
                                "and summary are complete; no figures drawn", out, complete=True)
    files = [out / "log.npz", out / "mission.yaml", out / "summary.json"]
    guard.armed = True  # the figures may be stopped: the results are whole
    try:
        if plots and result.log["t"].size > 1:
            from .plots import make_figures
            files += make_figures(out)
        if html:
            from .viewer import write_html
            files.append(write_html(out, force=True))
    except (KeyboardInterrupt, Terminated) as exc:
        status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "terminated"
        raise SimulationStopped(status, f"{status} while drawing the figures: the log and summary are "
                                "complete", out, complete=True) from None
    finally:
        guard.armed = False
    summary["files"] = [p.name for p in files]
    return out, summary


class Ticker:
    """Called by the loop every simulated second: the progress line, and every
    ``checkpoint_every`` seconds of wall time a checkpoint of the log
    (:func:`~uvms.app.results.write_checkpoint`)."""

    def __init__(self, progress: Progress | None, out: Path, sim: Simulation,
                 checkpoint_every: float) -> None:
        self.progress, self.out, self.sim, self.every = progress, out, sim, checkpoint_every
        self._last = 0.0

    def __call__(self, t: float, wall: float) -> None:
        if self.progress is not None:
            self.progress(t, wall)
        if self.every > 0 and wall - self._last >= self.every and t < self.sim.mission.duration:
            self._last = wall
            try:
                write_checkpoint(self.out, self.sim, t, wall)
            except ResultsWriteError as exc:  # the run goes on; its end will try again
                print(f"uvms: warning: checkpoint not written: {exc}", file=sys.stderr)


def _markers(sim: Simulation) -> dict:
    """Every cooperation scheme's markers of the 3-D view, together."""
    m: dict = {"points": [], "lines": []}
    for s in sim.schemes:
        spec = scheme_report(s).markers(s)
        m["points"] += spec.get("points", [])
        m["lines"] += spec.get("lines", [])
    return m


class SimulationStopped(UvmsError):
    """The run ended early (diverged or interrupted); partial results were written."""

    def __init__(self, status: str, message: str, out: Path, complete: bool = False) -> None:
        self.status = status
        self.out = out
        where = f"results in {out}" if complete else \
            f"partial log and summary (status '{status}') written to {out}"
        super().__init__(f"{message}; {where}")


def _cmd_run(args: argparse.Namespace) -> int:
    try:
        out, summary = run_mission(Path(args.mission), args.out, args.duration, args.dt,
                                   plots=not args.no_plots, force=args.force, html=args.html,
                                   live=args.live, sets=parse_sets(args.set),
                                   checkpoint_every=args.checkpoint_every, exiting=True)
    except (KeyboardInterrupt, Terminated) as exc:  # during the start-up: no results yet
        what = "interrupted" if isinstance(exc, KeyboardInterrupt) else "terminated (SIGTERM)"
        print(f"uvms: {what} before the simulation started; no results written", file=sys.stderr)
        return 130 if isinstance(exc, KeyboardInterrupt) else 143
    except SimulationStopped as exc:
        print(f"uvms: {exc}", file=sys.stderr)
        return {"interrupted": 130, "terminated": 143}.get(exc.status, 1)
    except ResultsWriteError as exc:  # a fault (a full disk), not bad input
        print(f"uvms: error: {exc}", file=sys.stderr)
        return 1
    rtf = summary.get("real_time_factor")
    print(f"results written to {out.resolve()}  (simulated {summary['simulated_time']:.1f} s in "
          f"{summary['wall_time']:.1f} s, real-time factor {rtf:.2f}x): {', '.join(summary['files'])}")
    if args.strict and summary["health"]["verdict"] != "healthy":
        print("uvms: --strict: the health verdict has warnings", file=sys.stderr)
        return 1
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from .plots import make_figures

    folder = Path(args.dir)
    if not (folder / "summary.json").is_file():
        raise ConfigError(folder, "", "no summary.json in this folder (is it a uvms results folder?)")
    check_writable(folder, folder=True)  # the figures go into it
    for p in make_figures(folder):
        print(p)
    return 0


def register_cli(sub) -> None:
    run = sub.add_parser("run", help="run a mission YAML and write a results folder")
    run.add_argument("mission", help="mission YAML, e.g. config/missions/paper.yaml")
    run.add_argument("--out", type=Path, default=None, help="results folder (default results/<name>)")
    run.add_argument("--duration", type=float, default=None, help="override the duration [s]")
    run.add_argument("--dt", type=float, default=None, help="override the step [s]")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="set a dotted mission key, e.g. robots.phoenix.controller.beta=60 (repeatable)")
    run.add_argument("--no-plots", action="store_true", help="do not draw the figures")
    run.add_argument("--strict", action="store_true", help="exit with status 1 if the health verdict warns")
    run.add_argument("--force", action="store_true",
                     help="replace the earlier run in an existing results folder: once this run's log is "
                     "written whole, the files uvms wrote there are removed (log.npz, summary.json, "
                     "mission.yaml, the figures fig<N>_*.png, mission.html, mission.mcap, comparison.md and "
                     ".png, csv/*.csv); files of yours stay; a folder without a run (no log.npz or "
                     "summary.json) is refused")
    run.add_argument("--html", action="store_true", help="also write a 3-D recording mission.html")
    run.add_argument("--live", action="store_true", help="stream the run to a local meshcat viewer")
    run.add_argument("--checkpoint-every", type=float, default=CHECKPOINT_EVERY, metavar="SECONDS",
                     help="write the log so far every this many seconds of wall time, so that a killed "
                     f"run leaves a readable log (default {CHECKPOINT_EVERY:g}; 0: never)")
    run.set_defaults(func=_cmd_run)
    plot = sub.add_parser("plot", help="redraw the figures of a results folder")
    plot.add_argument("dir", help="results folder")
    plot.set_defaults(func=_cmd_plot)
