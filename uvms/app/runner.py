"""``uvms run MISSION.yaml`` and ``uvms plot DIR``."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from pathlib import Path

import yaml

from ..compiled import kernels_cached
from ..config import StrictLoader
from ..exceptions import ConfigError, MissionError, OutputExistsError, Terminated, UvmsError
from ..sim.simulation import Simulation
from .health import health_lines
from .info import gain_warnings
from .mission import load_mission
from .results import prepare_output, release_output, write_results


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
                sets: dict | None = None) -> tuple[Path, dict]:
    """Load, run and write a mission; returns (results folder, summary). ``sets``: dotted mission
    keys to set first (``--set``)."""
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
    if mission.dt > mission.duration:
        raise MissionError(mission_path, "--dt", f"dt = {mission.dt} s exceeds the duration "
                           f"{mission.duration} s")
    # the file's name, not its `name:` key: a copy of a mission with other gains keeps the key
    out = Path(out) if out is not None else Path("results") / Path(mission_path).stem
    if html and (out / "mission.html").exists() and not force:
        raise OutputExistsError(f"{out / 'mission.html'}: exists; use --force to replace it")
    sim = Simulation(mission)  # before the output folder: a mission refused leaves nothing behind
    out = prepare_output(out, force)
    try:
        with TermGuard() as guard:
            return _run_into(out, mission, sim, plots, html, live, quiet, guard)
    finally:
        release_output(out)


class TermGuard:
    """SIGTERM during a run: while the loop runs (``armed``) it raises
    :class:`~uvms.exceptions.Terminated`, so the loop stops and its partial results are written
    (as on Ctrl-C); afterwards it is held until the results are written, so that they are never
    cut short. The handler before is restored at the end."""

    def __init__(self) -> None:
        self.armed, self.pending, self._previous = False, False, None

    def _handler(self, signum, frame) -> None:
        if self.armed:
            self.armed = False
            raise Terminated()
        self.pending = True

    def __enter__(self) -> TermGuard:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def _run_into(out: Path, mission, sim: Simulation, plots: bool, html: bool, live: bool,
              quiet: bool, guard: TermGuard) -> tuple[Path, dict]:
    """The run proper, into a prepared (and locked) results folder."""
    guard.armed = True  # SIGTERM stops the start-up (nothing to keep yet) and the loop (partial results)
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
        late = [t for t in sim.event_times() if t > mission.duration + 1e-9]
        if late:
            times = ", ".join(f"{t:g}" for t in late)
            print(f"uvms: warning: set-points at t = {times} s are after the end of the mission "
                  f"({mission.duration:g} s): they never apply", file=sys.stderr)
        for line in sim.slow_path:
            print(f"uvms: {line}", file=sys.stderr)
        for line in gain_warnings(mission):
            print(f"uvms: warning: robot {line}", file=sys.stderr)
    if not quiet and not kernels_cached():
        print("uvms: compiling the simulation kernels (the first run after installing or changing uvms; "
              "about a minute, then cached)", file=sys.stderr)
    compile_time = sim.prepare()
    if compile_time > 2.0 and not quiet:
        print(f"compiled the simulation's step in {compile_time:.0f} s (the first run after installation, "
              "after a change to uvms, or of a new combination of robot, task and controller types; numba "
              "caches it for the next runs)", file=sys.stderr)
    try:
        result = sim.run(progress=None if quiet else Progress(mission.duration), on_sample=on_sample)
    finally:
        guard.armed = False  # from here SIGTERM waits until the results are written
    summary = write_results(out, result, sim)
    if not quiet:
        for line in health_lines(summary["health"]):
            print(f"uvms: {line}", file=sys.stderr)
    files = [out / "log.npz", out / "summary.json", out / "mission.yaml"]
    if plots and result.log["t"].size > 1:
        from .plots import make_figures
        files += make_figures(out)
    if html:
        from .viewer import write_html
        files.append(write_html(out, force=True))
    summary["files"] = [p.name for p in files]
    if result.status != "completed":
        raise SimulationStopped(result.status, result.message, out)
    if guard.pending:  # SIGTERM while the results were written: they are complete, now stop
        raise SimulationStopped("terminated", "SIGTERM after the run, while its results were written", out)
    return out, summary


def _markers(sim: Simulation) -> dict:
    """Every cooperation scheme's markers of the 3-D view, together."""
    m: dict = {"points": [], "lines": []}
    for s in sim.schemes:
        spec = s.markers()
        m["points"] += spec.get("points", [])
        m["lines"] += spec.get("lines", [])
    return m


class SimulationStopped(UvmsError):
    """The run ended early (diverged or interrupted); partial results were written."""

    def __init__(self, status: str, message: str, out: Path) -> None:
        self.status = status
        self.out = out
        super().__init__(f"{message}; partial log and summary (status '{status}') written to {out}")


def _cmd_run(args: argparse.Namespace) -> int:
    try:
        out, summary = run_mission(Path(args.mission), args.out, args.duration, args.dt,
                                   plots=not args.no_plots, force=args.force, html=args.html,
                                   live=args.live, sets=parse_sets(args.set))
    except (KeyboardInterrupt, Terminated) as exc:  # during the start-up: no results yet
        what = "interrupted" if isinstance(exc, KeyboardInterrupt) else "terminated (SIGTERM)"
        print(f"uvms: {what} before the simulation started; no results written", file=sys.stderr)
        return 130 if isinstance(exc, KeyboardInterrupt) else 143
    except SimulationStopped as exc:
        print(f"uvms: {exc}", file=sys.stderr)
        return {"interrupted": 130, "terminated": 143}.get(exc.status, 1)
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
    run.add_argument("--force", action="store_true", help="overwrite an existing results folder")
    run.add_argument("--html", action="store_true", help="also write a 3-D recording mission.html")
    run.add_argument("--live", action="store_true", help="stream the run to a local meshcat viewer")
    run.set_defaults(func=_cmd_run)
    plot = sub.add_parser("plot", help="redraw the figures of a results folder")
    plot.add_argument("dir", help="results folder")
    plot.set_defaults(func=_cmd_plot)
