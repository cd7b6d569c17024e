"""Running a campaign's runs on Dask distributed, from one machine to a cluster.

Default: an embedded ``LocalCluster`` of single-threaded worker processes, one per core (the
loop is single-threaded compiled code: two threads in one process would share the GIL between
the Python parts of their steps). ``scheduler`` (or ``DASK_SCHEDULER_ADDRESS``) connects to a
running cluster instead: ``dask scheduler`` on one machine, ``dask worker tcp://HOST:8786
--nthreads 1`` on each; every worker needs uvms installed and the mission files (and robots and
plugins) at the same paths, a shared file system or the same checkout.

Every finished row is appended to ``runs.jsonl`` at once; at the end and on Ctrl-C the tables
are written from it (after a crash of the client, ``--resume`` writes them). ``resume`` skips
the runs with a final row (completed, diverged, invalid) and runs the failed ones again.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

from ...exceptions import OutputExistsError, UvmsError
from ..results import atomic_write, check_writable
from .spec import Campaign
from .table import append_row, make_row, read_journal, write_tables
from .worker import execute

JOURNAL = "runs.jsonl"


@dataclass
class CampaignResult:
    folder: Path
    rows: list[dict]
    total: int
    skipped: int  # runs already in the table (resume)
    interrupted: bool
    files: list[Path]

    def count(self, status: str) -> int:
        return sum(r.get("status") == status for r in self.rows)


# the files a campaign writes into its folder (what --force may remove)
OWN_FILES = ("runs.jsonl", "runs.parquet", "runs.csv", "runs.yaml", "campaign.yaml", "campaign.json",
             "report.md")
# statuses --resume keeps; a failed run (a lost worker, an exception) is run again
FINAL = ("completed", "diverged", "invalid")


def check_folder(out: Path, camp: Campaign, resume: bool, force: bool) -> list[dict]:
    """Refuse a campaign folder this campaign cannot use, and return the rows it has already
    (with ``resume``); writes nothing (:func:`prepare_folder` does, once the runs can start).

    ``force`` replaces a campaign folder, and refuses a folder that is not one (``--out .
    --force`` must not delete a working directory); ``resume`` goes on with the campaign that
    made the folder, known by its name (``campaign.json``), and refuses another's."""
    out = Path(out)
    check_writable(out, folder=True, what="the campaign folder")
    if resume and force:
        raise UvmsError("campaign: give --resume or --force, not both")
    journal = out / JOURNAL
    if not (out.is_dir() and any(out.iterdir())):
        return []
    ours = journal.is_file() or (out / "campaign.json").is_file()
    if not ours:
        raise OutputExistsError(f"{out}: exists and is not a campaign folder; choose another --out")
    if not resume:
        if not force:
            raise OutputExistsError(f"{out}: campaign folder exists; use --resume to go on with it or "
                                    "--force to start again")
        return []
    spec = out / "campaign.json"
    rows = read_journal(journal)
    try:
        name = json.loads(spec.read_text()).get("name")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        name = None
    if not isinstance(name, str):  # campaign.json damaged: the journal's run ids tell
        ids = {r.id for r in camp.runs}
        if any(r["run"] in ids for r in rows):
            return rows
        raise OutputExistsError(f"{spec}: name: missing or unreadable, and no run of the folder's runs.jsonl "
                                f"is one of '{camp.name}': the campaign this folder belongs to is unknown; "
                                "--force starts it again")
    if name != camp.name:
        raise OutputExistsError(f"{spec}: name: the folder belongs to campaign '{name}', not to "
                                f"'{camp.name}' of {camp.file}; --resume goes on with the campaign that made "
                                "it: choose another --out (or --force to replace it)")
    return rows


def prepare_folder(out: Path, resume: bool, force: bool, rows: list[dict]) -> None:
    """Make the campaign folder that :func:`check_folder` accepted: with ``force`` empty it of
    what a campaign writes; with ``resume`` rewrite its journal from the ``rows`` that parsed (a
    line cut short by a killed process goes)."""
    out = Path(out)
    if resume and (out / JOURNAL).is_file():
        atomic_write(out / JOURNAL, lambda p: p.write_text("".join(json.dumps(r) + "\n" for r in rows)))
    if force and out.is_dir():
        for p in out.iterdir():
            if p.name in OWN_FILES or p.name.startswith("report_") and p.suffix == ".png":
                p.unlink()
            elif p.name == "runs" and p.is_dir():
                shutil.rmtree(p)
    out.mkdir(parents=True, exist_ok=True)


def current_rows(camp: Campaign, rows: list[dict]) -> list[dict]:
    """The table of the campaign as it stands: the last row of each of its runs (rows of runs
    an edited campaign no longer has stay in the journal only)."""
    ids = {r.id for r in camp.runs}
    last = {r["run"]: r for r in rows if r.get("run") in ids}
    return list(last.values())


def _client(workers: int | None, scheduler: str | None):
    """A Dask client, and the cluster it owns (None for an external scheduler)."""
    from dask.distributed import Client, LocalCluster

    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if address:
        try:
            return Client(address, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise UvmsError(f"campaign: cannot reach the Dask scheduler at {address}: {exc}") from None
    n = workers or os.cpu_count() or 1
    # the worker processes inherit an ignored SIGINT: a Ctrl-C in the terminal, which reaches the
    # whole process group, then stops the client alone, which keeps the rows and closes the
    # cluster (otherwise every nanny and worker prints its own KeyboardInterrupt traceback)
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        # CRITICAL: a worker whose scheduler went first at Ctrl-C logs its lost heartbeat with a
        # traceback at ERROR; a run's own failures reach the table, not the log
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.CRITICAL)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


class Progress:
    """runs done / total, failures, estimated time left: one line on stderr per finished run
    (rewritten in place on a terminal)."""

    def __init__(self, total: int, stream=None) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()

    def __call__(self, row: dict) -> None:
        self.done += 1
        self.failed += row.get("status") != "completed"
        wall = time.perf_counter() - self.start
        left = wall / self.done * (self.total - self.done)
        line = (f"campaign: {self.done}/{self.total} runs, {self.failed} not completed, "
                f"{wall:.0f} s, about {left:.0f} s left")
        tty = self.stream.isatty()
        self.stream.write(("\r" if tty else "") + line + ("" if tty and self.done < self.total else "\n"))
        self.stream.flush()


def run_campaign(camp: Campaign, out: Path, *, workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, force: bool = False, keep_logs: bool = False,
                 progress: Callable[[dict], None] | None = None,
                 started: Callable[[], None] | None = None) -> CampaignResult:
    """Run every run of ``camp`` not yet in ``out``'s table; returns the table's rows. Ctrl-C
    (KeyboardInterrupt) at any moment after the folder is prepared keeps every finished row.
    ``started()`` is called once the folder is accepted and the scheduler reached, before
    anything is written."""
    out = Path(out).resolve()  # workers write --keep-logs folders: not relative to their cwd
    rows = check_folder(out, camp, resume, force)
    done = {r["run"] for r in current_rows(camp, rows) if r.get("status") in FINAL}
    todo = [r for r in camp.runs if r.id not in done]
    journal = out / JOURNAL
    interrupted = False
    if progress is not None and hasattr(progress, "total"):
        progress.total = len(todo)
    client = cluster = None
    try:
        # the scheduler reached (or the local cluster started) before anything is written: a
        # campaign refused there leaves the folder as it was, and the retry needs no --force
        if todo:
            client, cluster = _client(workers, scheduler)
        if started is not None:
            started()
        prepare_folder(out, resume, force, rows)
        atomic_write(out / "campaign.yaml", lambda p: p.write_text(camp.file.read_text()))
        write_spec(out, camp)
        if todo:
            try:
                keep = out if keep_logs else None
                interrupted = _collect(client, camp, todo, keep, journal, rows, progress)
            except KeyboardInterrupt:
                interrupted = True
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    table = current_rows(camp, rows)
    files = write_tables(out, table, camp.varied)
    return CampaignResult(out, table, len(camp.runs), len(done), interrupted, [journal, *files])


def _collect(client, camp: Campaign, todo, keep: Path | None, journal: Path, rows: list[dict],
             progress) -> bool:
    """Submit the runs and record each row as it finishes; True if interrupted (Ctrl-C)."""
    from dask.distributed import as_completed

    futures = {}
    try:
        for run in todo:
            folder = str(keep / "runs" / run.id) if keep is not None else None
            f = client.submit(execute, str(camp.mission), run.id, run.seed, run.values, run.overrides,
                              folder, key=f"uvms-run-{run.id}", pure=False)
            futures[f.key] = (f, run)
        for f in as_completed([f for f, _ in futures.values()]):
            _, run = futures[f.key]
            try:
                row = f.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker, a pickling error: this run failed
                row = make_row(run.id, run.seed, run.values, "failed", f"{type(exc).__name__}: {exc}", None)
            if row["status"] == "interrupted":  # the worker saw the Ctrl-C: not a result
                continue
            append_row(journal, row)
            rows.append(row)
            if progress is not None:
                progress(row)
    except KeyboardInterrupt:
        for f, _ in futures.values():
            f.cancel()
        return True
    return False


def write_spec(out: Path, camp: Campaign) -> None:
    """``campaign.json`` (what the report needs: the mission, the varied keys, the criteria) and
    ``runs.yaml`` (every run's id, seed and dotted keys: what reproduces one alone, with
    ``uvms run MISSION --set KEY=VALUE ...``)."""
    spec = {"name": camp.name, "file": str(camp.file.resolve()), "mission": str(camp.mission),
            "varied": camp.varied, "criteria": {k: list(v) for k, v in camp.criteria.items()},
            "runs": len(camp.runs)}
    atomic_write(out / "campaign.json", lambda p: p.write_text(json.dumps(spec, indent=2)))
    text = yaml.safe_dump({r.id: {"seed": r.seed, "set": r.overrides} for r in camp.runs}, sort_keys=False)
    atomic_write(out / "runs.yaml", lambda p: p.write_text(text))
