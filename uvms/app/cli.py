"""Command line: ``uvms info | run | plot | view | compare | export | campaign | campaign-report``.

Every error a user can cause prints one line ``uvms: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..exceptions import UvmsError


def _info(args: argparse.Namespace) -> int:
    from ..model.robot import load_robot
    from .info import mission_report, summary_with_gains

    if (args.robot is None) == (args.mission is None):
        raise UvmsError("info: give a robot directory or --mission MISSION.yaml")
    if args.mission is not None:
        from .mission import load_mission

        print(mission_report(load_mission(args.mission)))
        return 0
    if not (args.dt > 0 and args.beta > 0):
        raise UvmsError(f"info: expected --dt and --beta > 0, found {args.dt:g} and {args.beta:g}")
    print(summary_with_gains(load_robot(args.robot), args.dt, args.beta))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = argparse.ArgumentParser(prog="uvms", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"uvms {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a robot's summary, or a mission's gain check")
    info.add_argument("robot", nargs="?", default=None, help="robot directory or robot.yaml")
    info.add_argument("--mission", default=None, help="check every robot's gains of this mission instead")
    info.add_argument("--dt", type=float, default=1e-3, help="control step for the gains table [s]")
    info.add_argument("--beta", type=float, default=80.0, help="AGSTA beta for the gains table (Table 1)")
    info.set_defaults(func=_info)
    from .campaign.cli import register_cli as campaign_cli
    from .compare import register_cli as compare_cli
    from .export import register_cli as export_cli
    from .runner import register_cli as run_cli
    from .viewer import register_cli as view_cli

    run_cli(sub)
    view_cli(sub)
    compare_cli(sub)
    campaign_cli(sub)
    export_cli(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UvmsError as exc:
        print(f"uvms: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`uvms info ROBOT | head`): stop quietly, as `yes | head` does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
