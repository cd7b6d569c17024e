"""Command line: ``uvms info | run | plot | view | compare | export | campaign | campaign-report``.

Every error a user can cause prints one line ``uvms: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import gc
import importlib
import math
import os
import signal
import sys
import threading
from typing import NoReturn

from ..exceptions import UvmsError


def _info(args: argparse.Namespace) -> int:
    from ..model.robot import load_robot
    from .info import mission_report, summary_with_gains

    if (args.robot is None) == (args.mission is None):
        raise UvmsError("info: give a robot directory or --mission MISSION.yaml")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        raise UvmsError(f"info: --dt: expected a step > 0 s, found {args.dt:g}")
    if args.mission is not None:
        from .mission import load_mission

        if args.beta is not None:
            raise UvmsError("info: --beta: with --mission each robot's controller section gives its gains")
        mission = load_mission(args.mission)
        if args.dt is not None:  # the mission's step replaced, as `uvms run --dt` does
            print(f"dt = {args.dt:g} s (--dt; the mission's simulation.dt is {mission.dt:g} s)")
            mission.dt = args.dt
        print(mission_report(mission))
        return 0
    dt, beta = 1e-3 if args.dt is None else args.dt, 80.0 if args.beta is None else args.beta
    if not (math.isfinite(beta) and beta > 0):
        raise UvmsError(f"info: --beta: expected a gain > 0, found {beta:g}")
    print(summary_with_gains(load_robot(args.robot), dt, beta))
    return 0


class Parser(argparse.ArgumentParser):
    """argparse, with its errors (an unknown option, a missing argument, a value of the wrong
    type) as one line like every other uvms error; exit status 2 as argparse's."""

    def error(self, message: str):
        self.exit(2, f"uvms: error: {self.prog}: {message} (see {self.prog} --help)\n")


# The module that registers each command (its ``register_cli(sub)``); ``info`` is this module's.
# A command line that names one imports only its module: `run` does not pay for meshcat (view),
# pyarrow and mcap (export) or matplotlib's comparison figures.
COMMAND_MODULES = {"run": "runner", "plot": "runner", "view": "viewer", "compare": "compare",
                   "campaign": "campaign.cli", "campaign-report": "campaign.cli", "export": "export",
                   "info": None}


def _command(argv: list[str]) -> str | None:
    """The command an argument list names: its first word that is not an option; None when help
    is asked for before it (``uvms -h run`` lists every command)."""
    for a in argv:
        if a in ("-h", "--help"):
            return None
        if not a.startswith("-"):
            return a
    return None


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``uvms`` parser; with ``argv`` naming a command, only that command's module is imported
    (any other argument list, e.g. ``--help`` or a misspelt command, registers every command)."""
    from .. import __version__

    p = Parser(prog="uvms", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"uvms {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a robot's summary, or a mission's gain check")
    info.add_argument("robot", nargs="?", default=None, help="robot directory or robot.yaml")
    info.add_argument("--mission", default=None, help="check every robot's gains of this mission instead")
    info.add_argument("--dt", type=float, default=None,
                      help="control step of the gains table [s] (default 0.001; with --mission, the "
                           "mission's simulation.dt replaced)")
    info.add_argument("--beta", type=float, default=None,
                      help="AGSTA beta of a robot's gains table (default 80, Table 1; not with --mission)")
    info.set_defaults(func=_info)
    named = _command(argv or [])
    modules = [COMMAND_MODULES[named]] if named in COMMAND_MODULES \
        else list(dict.fromkeys(COMMAND_MODULES.values()))
    for module in modules:
        if module is not None:
            importlib.import_module(f".{module}", __package__).register_cli(sub)
    return p


def _stopped_at_start(signum, frame) -> None:
    """Ctrl-C or SIGTERM before a command has begun its work (numba, Pinocchio and the models
    loading; on a first run the models' kernels compiling): nothing is written yet, so one line
    and exit, whatever library code is running."""
    what = "interrupted" if signum == signal.SIGINT else "terminated (SIGTERM)"
    os.write(2, f"uvms: {what} during the start-up; nothing written\n".encode())
    os._exit(130 if signum == signal.SIGINT else 143)


def main(argv: list[str] | None = None) -> int:
    """The ``uvms`` command (``argv`` None: the process's own arguments, and the process is the
    command's: it takes charge of Ctrl-C from its first line)."""
    if argv is None and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _stopped_at_start)
        signal.signal(signal.SIGTERM, _stopped_at_start)
    if argv is None:  # after the handler: a Ctrl-C while numba loads is one line too
        _tune_the_process()
    parser = build_parser(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    if argv is None and args.command != "run":  # `run` hands both to its own guard (runner.TermGuard)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        return int(args.func(args) or 0)
    except UvmsError as exc:
        print(f"uvms: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C in a command that has nothing to keep (info, plot, ...)
        print("uvms: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`uvms info ROBOT | head`): stop quietly, as `yes | head` does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:  # a fault of the machine (a full disk), not bad input
        print(f"uvms: error: {os_fault(exc)}", file=sys.stderr)
        return 1


def os_fault(exc: OSError) -> str:
    """One line for an OSError that no command turned into its own message (the results' writes
    do): the file, or numba's kernel cache, and the reason."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename:
        target = f" -> {exc.filename2}" if exc.filename2 else ""
        return f"{exc.filename}{target}: {reason}"
    frames = []
    tb = exc.__traceback__
    while tb is not None:
        frames.append(tb.tb_frame.f_code)
        tb = tb.tb_next
    cache = [f for f in frames if f.co_filename.endswith(os.path.join("numba", "core", "caching.py"))]
    if cache:
        where = os.environ.get("NUMBA_CACHE_DIR", "__pycache__ beside the sources")  # uvms.compiled sets it
        if any("save" in f.co_name for f in cache):
            return (f"{where}: the compiled kernels could not be saved in numba's cache ({reason}); "
                    "numba writes each file whole or not at all")
        return f"{where}: numba's cache of compiled kernels could not be read ({reason})"
    return reason


def exit_now(code: int) -> NoReturn:
    """End the process with ``code`` once the command's work is done and written.

    The atexit handlers run and the standard streams are flushed as in an ordinary exit; what is
    skipped is the interpreter's teardown, which destroys the objects of numba, LLVM and Pinocchio
    one by one (its cost: docs/performance.md, "The whole process"). A process with another live
    non-daemon thread exits the ordinary way, which waits for that thread.
    """
    others = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if any(t.is_alive() and not t.daemon for t in others):
        sys.exit(code)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away: as main() answers it
        code = code or 141
    except OSError as exc:  # the rest of the output is lost (a full disk): say so, fail
        reason = exc.strerror or exc
        os.write(2, f"uvms: error: the standard output could not be written ({reason})\n".encode())
        code = code or 1
    except ValueError:  # closed by the command
        pass
    with contextlib.suppress(OSError, ValueError):
        sys.stderr.flush()
    os._exit(code)


# allocations between two young collections of the cyclic GC (CPython's default: 700). The
# start-up makes some 10^5 objects that live as long as the process (numba's types, the models,
# the compiled kernels' wrappers); at 700 the collector scans them again and again
# (docs/performance.md, "The whole process")
GC_THRESHOLD = 50_000


def _tune_the_process() -> None:
    """What the command's own process sets first: the GC threshold."""
    gc.set_threshold(GC_THRESHOLD, *gc.get_threshold()[1:])


def entry() -> NoReturn:
    """The ``uvms`` executable: :func:`main`, then :func:`exit_now`."""
    exit_now(main())


if __name__ == "__main__":
    entry()
