#!/usr/bin/env python3
"""Where the first run's compile time goes: every compiled function's exclusive share.

    python tools/compile_times.py [MISSION.yaml] [--top N]
    python tools/compile_times.py [MISSION.yaml] --processes

Compiles the mission's step with an empty kernel cache (a new temporary folder; the user's cache
is not touched) and prints the total and, per function, the compile time spent in it and not in
the functions it calls (numba's "numba:compile" events, nested). With ``--processes``: runs
``uvms run MISSION --duration 1 --no-plots`` as a first run does (an empty cache, the command and
its helper process of uvms.app.first_compile), records the compile events of both, and prints
each process's top-level compiles on one clock and the functions both processes compiled.
Issue "Speed II" asks for a cold first run of a 1-s mission in 30 s; docs/performance.md
quotes this command's figures.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# imported first by every Python process of the run (PYTHONPATH): one line per compile event
_RECORDER = """
import json, os, time
from numba.core import event

_out = open(os.path.join(os.environ["UVMS_COMPILE_EVENTS"], f"{os.getpid()}.jsonl"), "a", buffering=1)


class _Recorder(event.Listener):
    def _row(self, kind, ev):
        f = ev.data["dispatcher"].py_func
        _out.write(json.dumps([kind, f"{f.__module__}.{f.__qualname__}", time.time()]) + "\\n")

    def on_start(self, ev):
        self._row("start", ev)

    def on_end(self, ev):
        self._row("end", ev)


event.register("numba:compile", _Recorder())
"""


def _processes(mission: str) -> int:
    """The first run's compiles in the command and its helper, on one clock."""
    import json
    import subprocess

    with tempfile.TemporaryDirectory(prefix="uvms-cold-") as tmp:
        tmp = Path(tmp)
        (tmp / "site").mkdir()
        (tmp / "site" / "sitecustomize.py").write_text(_RECORDER)
        (tmp / "events").mkdir()
        env = {**os.environ, "XDG_CACHE_HOME": str(tmp / "cache"), "UVMS_COMPILE_EVENTS": str(tmp / "events"),
               "PYTHONPATH": os.pathsep.join(p for p in (str(tmp / "site"), os.environ.get("PYTHONPATH")) if p)}
        env.pop("NUMBA_CACHE_DIR", None)
        uvms = Path(sys.executable).with_name("uvms")
        t0 = time.time()
        run = subprocess.Popen([str(uvms), "run", mission, "--duration", "1", "--no-plots", "--out", str(tmp / "out")],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        err = run.communicate()[1]
        wall = time.time() - t0
        if run.returncode != 0:
            print(err, file=sys.stderr)
            return 1
        per: dict[str, dict[str, int]] = {}
        for path in sorted((tmp / "events").glob("*.jsonl"), key=lambda p: p.stem != str(run.pid)):
            name = "command" if path.stem == str(run.pid) else "helper"
            print(f"{name} (pid {path.stem}): top-level compiles, seconds from the start")
            depth, counts = 0, collections.Counter()
            stack: list[float] = []
            for kind, fn, t in (json.loads(line) for line in path.read_text().splitlines()):
                if kind == "start":
                    depth += 1
                    stack.append(t)
                    counts[fn] += 1
                    continue
                start = stack.pop()
                depth -= 1
                if depth == 0 and t - start >= 0.5:
                    print(f"  {start - t0:6.1f} {t - t0:6.1f}  {t - start:5.2f} s  {fn}")
            per[name] = counts
        both = sorted(set.intersection(*(set(c) for c in per.values()))) if len(per) == 2 else []
        print(f"the run: {wall:.1f} s; compiled in both processes: {len(both)} functions")
        for fn in both:
            print(f"  {fn}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mission", nargs="?", default=str(ROOT / "config/missions/paper.yaml"))
    p.add_argument("--top", type=int, default=25)
    p.add_argument("--processes", action="store_true", help="the two processes of a first `uvms run`")
    args = p.parse_args(argv)
    if args.processes:
        return _processes(args.mission)
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="uvms-cold-")  # before numba loads
    sys.path.insert(0, str(ROOT))
    from numba.core import event

    exclusive: dict[str, float] = collections.defaultdict(float)
    stack: list[tuple[str, float]] = []

    class Listener(event.Listener):
        def on_start(self, ev):
            stack.append((ev.data["dispatcher"].py_func.__qualname__, time.perf_counter()))

        def on_end(self, ev):
            name, t0 = stack.pop()
            dt = time.perf_counter() - t0
            exclusive[name] += dt
            if stack:  # the caller's share excludes its callees'
                exclusive[stack[-1][0]] -= dt

    event.register("numba:compile", Listener())
    from uvms.app.mission import load_mission
    from uvms.sim.simulation import Simulation

    t0 = time.perf_counter()
    mission = load_mission(args.mission)
    mission.duration = 10 * mission.dt
    Simulation(mission).run()
    total = time.perf_counter() - t0
    ranked = sorted(exclusive.items(), key=lambda kv: -kv[1])
    print(f"{args.mission}: loaded, compiled and stepped with an empty cache in {total:.1f} s; "
          f"{len(ranked)} compiled functions, exclusive compile times:")
    for name, dt in ranked[:args.top]:
        print(f"  {dt:7.2f} s  {name}")
    print(f"  the {min(args.top, len(ranked))} largest: {sum(dt for _, dt in ranked[:args.top]):.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
