"""``uvms campaign FILE`` and ``uvms campaign-report DIR``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...exceptions import UvmsError


def _cmd_campaign(args: argparse.Namespace) -> int:
    try:
        return _campaign(args)
    except KeyboardInterrupt:  # before the runs or while the report is drawn (the runs catch it)
        print("uvms: campaign interrupted; every finished run is in runs.jsonl (--resume goes on)",
              file=sys.stderr)
        return 130


def _campaign(args: argparse.Namespace) -> int:
    from .engine import Progress, run_campaign
    from .report import missing_criteria, write_report
    from .spec import check_first_run, load_campaign

    camp = load_campaign(args.campaign)
    if args.workers is not None and args.workers < 1:
        raise UvmsError(f"campaign: expected --workers >= 1, found {args.workers}")
    check_first_run(camp)
    out = args.out if args.out is not None else Path("results") / "campaigns" / camp.name
    res = run_campaign(camp, out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                       force=args.force, keep_logs=args.keep_logs, progress=Progress(len(camp.runs)),
                       started=lambda: print(f"campaign '{camp.name}': {len(camp.runs)} runs of "
                                             f"{camp.mission}", file=sys.stderr))
    files = res.files + write_report(res.folder)
    for fig in missing_criteria(res.rows, camp.criteria):
        print(f"uvms: warning: criterion '{fig}' names no figure of the table (a typo? runs.csv lists "
              "the figures)", file=sys.stderr)
    counts = ", ".join(f"{n} {s}" for s in ("completed", "diverged", "invalid", "failed")
                       if (n := res.count(s)))
    skipped = f" ({res.skipped} from before, --resume)" if res.skipped else ""
    print(f"campaign '{camp.name}': {len(res.rows)} of {res.total} runs in the table{skipped}: "
          f"{counts or 'none'}")
    print("written: " + ", ".join(str(p) for p in files))
    if res.interrupted:
        print("uvms: campaign interrupted; the finished runs are kept (--resume goes on)", file=sys.stderr)
        return 130
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report

    for p in write_report(Path(args.dir)):
        print(p)
    return 0


def register_cli(sub) -> None:
    c = sub.add_parser("campaign", help="run a campaign: a mission under parameter sweeps and random draws")
    c.add_argument("campaign", help="campaign YAML, e.g. config/campaigns/paper_robustness.yaml")
    c.add_argument("--out", type=Path, default=None,
                   help="campaign folder (default results/campaigns/<name>)")
    c.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    c.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler, e.g. tcp://10.0.0.1:8786 (default: "
                        "$DASK_SCHEDULER_ADDRESS, else an embedded local cluster)")
    c.add_argument("--resume", action="store_true",
                   help="skip the runs already in the folder's table (the folder of a campaign of the same "
                   "name; another campaign's is refused)")
    c.add_argument("--force", action="store_true",
                   help="empty an existing campaign folder of what a campaign writes (once the scheduler is "
                   "reached); a folder that is not a campaign's is refused")
    c.add_argument("--keep-logs", action="store_true", help="keep each run's results folder (runs/<id>)")
    c.set_defaults(func=_cmd_campaign)
    r = sub.add_parser("campaign-report", help="redraw a campaign folder's report")
    r.add_argument("dir", help="campaign folder")
    r.set_defaults(func=_cmd_report)
