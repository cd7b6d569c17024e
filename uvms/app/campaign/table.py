"""The runs' table of a campaign: one row per run, written as ``runs.parquet`` and ``runs.csv``.

Columns: ``run`` (id), ``status``, ``message``, ``seed``, one column per varied dotted key
(a vector as ``key[0]``, ``key[1]``, ...), then the run's summary figures flattened with dots,
robots by name (``phoenix.ee_position_error.max``, ``eelume.peak_thrust``, ``real_time_factor``).
Finished rows are appended to ``runs.jsonl`` the moment they arrive, so that an interrupted
campaign keeps them; the Parquet and CSV files are written from it, atomically.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..results import atomic_write

FIRST = ("run", "status", "message", "seed")
# summary entries that describe the run's set-up, not figures of it
NOT_FIGURES = frozenset({"mission", "controller_figure", "dof_names", "actuator_names", "actuator_limits",
                         "joint_limits_deg", "tasks", "controller", "cooperation", "gain_warnings",
                         "base_rpy_deg_before_events", "integrator", "status", "message"})


def flatten(value: Any, prefix: str = "", out: dict | None = None, skip=NOT_FIGURES) -> dict[str, Any]:
    """Scalars of a nested mapping by dotted key; lists of numbers as ``key[i]``."""
    out = {} if out is None else out
    if isinstance(value, dict):
        for k, v in value.items():
            if str(k) in skip:
                continue
            flatten(v, f"{prefix}.{k}" if prefix else str(k), out, skip)
    elif isinstance(value, (list, tuple)):
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            for i, v in enumerate(value):
                out[f"{prefix}[{i}]"] = float(v)
    elif isinstance(value, bool) or value is None or isinstance(value, str):
        out[prefix] = value
    elif isinstance(value, (int, float)):
        out[prefix] = float(value) if math.isfinite(value) else None
    return out


def summary_figures(summary: dict) -> dict[str, Any]:
    """The figures of a run's summary.json, robots by name (no ``robots.`` prefix)."""
    figures = flatten({k: v for k, v in summary.items() if k != "robots"})
    for name, rs in summary.get("robots", {}).items():
        flatten(rs, name, figures)
    return figures


def make_row(run_id: str, seed: int, values: dict, status: str, message: str,
             summary: dict | None) -> dict[str, Any]:
    row: dict[str, Any] = {"run": run_id, "status": status, "message": message, "seed": seed}
    for key, v in values.items():
        if isinstance(v, (list, tuple, dict)):  # a vector as key[i], a mapping as key.name
            flatten(v, key, row, skip=())
        else:
            row[key] = v
    if summary is not None:
        row.update(summary_figures(summary))
    return row


def append_row(journal: Path, row: dict) -> None:
    with open(journal, "a") as f:
        f.write(json.dumps(row) + "\n")
        f.flush()


def read_journal(journal: Path) -> list[dict]:
    """The rows of ``runs.jsonl``; a last line cut short by a killed process is dropped, and so
    is any line that is not a row (a mapping with the run's id)."""
    if not journal.is_file():
        return []
    rows = []
    for line in journal.read_text(errors="replace").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and isinstance(row.get("run"), str):
            rows.append(row)
    return rows


def columns(rows: list[dict], varied: list[str]) -> list[str]:
    """run, status, message, seed, the varied keys' columns, then the figures, sorted."""
    seen: dict[str, None] = {}
    for r in rows:
        seen.update(dict.fromkeys(r))
    head = [c for c in FIRST if c in seen]
    params = [c for c in seen if c not in head
              and any(c == k or c.startswith((f"{k}[", f"{k}.")) for k in varied)]
    rest = sorted(c for c in seen if c not in head and c not in params)
    return head + params + rest


def _column(values: list) -> list:
    """One type per column: text if any value is text or if booleans mix with numbers (a grid of
    ``[60, true]``), else floats if any is a float."""
    kinds = {type(v) for v in values if v is not None}
    if str in kinds or (bool in kinds and len(kinds) > 1) or not kinds <= {bool, int, float}:
        return [None if v is None else str(v) for v in values]
    if float in kinds:
        return [None if v is None else float(v) for v in values]
    return values


def write_tables(folder: Path, rows: list[dict], varied: list[str]) -> list[Path]:
    """``runs.parquet`` and ``runs.csv`` from the rows (columns: :func:`columns`)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    names = columns(rows, varied)
    arrays = {c: pa.array(_column([r.get(c) for r in rows])) for c in names}
    table = pa.table(arrays) if names else pa.table({"run": pa.array([], pa.string())})
    parquet, csv = folder / "runs.parquet", folder / "runs.csv"
    atomic_write(parquet, lambda p: pq.write_table(table, p))
    atomic_write(csv, lambda p: pacsv.write_csv(table, p))
    return [parquet, csv]


def read_table(folder: Path) -> list[dict]:
    """The rows of a campaign folder's ``runs.parquet``."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(folder) / "runs.parquet").to_pylist()
