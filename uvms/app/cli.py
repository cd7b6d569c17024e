"""Command line: ``uvms info | run | plot | view``.

Every error a user can cause prints one line ``uvms: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys

from ..exceptions import UvmsError


def _info(args: argparse.Namespace) -> int:
    from ..model.robot import load_robot
    from .info import summary

    print(summary(load_robot(args.robot)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uvms", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print a robot's summary")
    info.add_argument("robot", help="robot directory or robot.yaml")
    info.set_defaults(func=_info)
    from .compare import register_cli as compare_cli
    from .runner import register_cli as run_cli
    from .viewer import register_cli as view_cli

    run_cli(sub)
    view_cli(sub)
    compare_cli(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UvmsError as exc:
        print(f"uvms: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
