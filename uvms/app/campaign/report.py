"""A campaign's report: pass rates of its criteria, the worst runs, and the main figures
against every varied parameter (``report.md`` and ``report_<figure>.png`` in the folder)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ...exceptions import UvmsError
from ..results import atomic_write
from .table import read_table

MAIN_SUFFIX = ".ee_position_error.max"
MAX_FIGURES = 8


def _spec(folder: Path) -> dict:
    path = folder / "campaign.json"
    if not path.is_file() or not (folder / "runs.parquet").is_file():
        raise UvmsError(f"{folder}: no campaign.json and runs.parquet here (is it a campaign folder?)")
    try:
        spec = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UvmsError(f"{path}: unreadable ({exc})") from None

    def expect(ok: bool, key: str, what: str) -> None:
        if not ok:
            raise UvmsError(f"{path}: {key}: expected {what} (the campaign.json `uvms campaign` writes)")

    expect(isinstance(spec, dict), "name", "a mapping with the campaign's name, mission and criteria")
    expect(isinstance(spec.get("name"), str), "name", "the campaign's name")
    expect(isinstance(spec.get("mission"), str), "mission", "the mission file")
    runs = spec.get("runs")
    expect(isinstance(runs, int) and not isinstance(runs, bool), "runs", "the number of runs")
    varied = spec.get("varied", [])
    expect(isinstance(varied, list) and all(isinstance(k, str) for k in varied), "varied", "a list of keys")
    crit = spec.get("criteria", {})
    expect(isinstance(crit, dict), "criteria", "a mapping figure -> [min, max]")
    for fig, bounds in crit.items():
        expect(isinstance(bounds, list) and len(bounds) == 2 and all(b is None or _number(b) is not None
                                                                    for b in bounds),
               f"criteria.{fig}", "[min, max], numbers or null")
    return spec


def _number(x) -> float | None:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def passes(row: dict, figure: str, low: float | None, high: float | None) -> bool:
    """A completed run whose figure is within the bounds (a missing figure fails)."""
    x = _number(row.get(figure))
    if row.get("status") != "completed" or x is None:
        return False
    return (low is None or x >= low) and (high is None or x <= high)


def missing_criteria(rows: list[dict], criteria: dict) -> list[str]:
    """The criteria whose figure no completed row has."""
    have = {c for r in rows if r.get("status") == "completed" for c in r}
    return [f for f in criteria if f not in have]


def main_figures(rows: list[dict], criteria: dict) -> list[str]:
    """The criteria's figures, then every robot's end-effector position error."""
    cols = dict.fromkeys(c for r in rows for c in r)
    figs = list(criteria) + [c for c in cols if c.endswith(MAIN_SUFFIX) and c not in criteria]
    return figs[:MAX_FIGURES]


def parameter_columns(rows: list[dict], varied: list[str]) -> list[str]:
    """The numeric columns of the varied keys that vary, each pattern of values once (the six
    components of a noise mapping drawn by one `choice` are one parameter)."""
    cols = dict.fromkeys(c for r in rows for c in r)
    out, seen = [], set()
    for c in cols:
        if not any(c == k or c.startswith((f"{k}[", f"{k}.")) for k in varied):
            continue
        values = [_number(r.get(c)) for r in rows]
        known = [v for v in values if v is not None]
        if not known or min(known) == max(known):
            continue
        lo, hi = min(known), max(known)
        pattern = tuple(None if v is None else round((v - lo) / (hi - lo), 9) for v in values)
        if pattern not in seen:
            seen.add(pattern)
            out.append(c)
    return out


def _fmt(x) -> str:
    x = _number(x)
    return "-" if x is None else f"{x:.4g}"


def markdown(spec: dict, rows: list[dict]) -> str:
    crit = spec.get("criteria", {})
    kinds = dict.fromkeys(r.get("status") for r in rows)
    status = {s: sum(r.get("status") == s for r in rows) for s in kinds}
    lines = [f"# Campaign '{spec['name']}'", "",
             f"Mission `{spec['mission']}`; {len(rows)} of {spec['runs']} runs in the table: "
             + ", ".join(f"{n} {s}" for s, n in status.items()) + ".",
             "Written by `uvms campaign-report` from runs.parquet.", ""]
    if crit:
        lines += ["## Criteria", "", "| figure | bound | pass | of all runs | worst | worst run |",
                  "|---|---|---|---|---|---|"]
        every = [r for r in rows if all(passes(r, f, lo, hi) for f, (lo, hi) in crit.items())]
        for fig, (lo, hi) in crit.items():
            n = sum(passes(r, fig, lo, hi) for r in rows)
            vals = [(r, _number(r.get(fig))) for r in rows if _number(r.get(fig)) is not None]
            worst = (max(vals, key=lambda rv: rv[1]) if hi is not None else min(vals, key=lambda rv: rv[1])) \
                if vals else (None, None)
            bound = " and ".join(b for b in (f">= {lo:g}" if lo is not None else "",
                                             f"<= {hi:g}" if hi is not None else "") if b)
            lines.append(f"| `{fig}` | {bound} | {n} | {100 * n / max(len(rows), 1):.1f} % | "
                         f"{_fmt(worst[1])} | {worst[0]['run'] if worst[0] else '-'} |")
        lines += ["", f"All criteria: {len(every)} of {len(rows)} runs "
                  f"({100 * len(every) / max(len(rows), 1):.1f} %).", ""]
        lines += [f"Criterion `{f}` names no figure of the table: every run fails it." for f in
                  missing_criteria(rows, crit)]
    figs = main_figures(rows, crit)
    if figs:
        lines += ["## Figures", "", "| figure | min | median | max | runs |", "|---|---|---|---|---|"]
        for fig in figs:
            vals = np.array([v for r in rows if (v := _number(r.get(fig))) is not None])
            if vals.size:
                lines.append(f"| `{fig}` | {_fmt(vals.min())} | {_fmt(np.median(vals))} | "
                             f"{_fmt(vals.max())} | {vals.size} |")
        lines.append("")
    bad = [r for r in rows if r.get("status") != "completed"]
    if bad:
        lines += ["## Runs that did not complete", "", "| run | status | message |", "|---|---|---|"]
        lines += [f"| {r['run']} | {r['status']} | {str(r.get('message', '')).replace('|', '/')} |"
                  for r in bad[:50]]
        lines.append("")
    return "\n".join(lines)


def figure(fig: str, rows: list[dict], params: list[str], bounds, path: Path) -> None:
    """One figure against every varied parameter (a scatter each), and its histogram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(params) + 1
    ncol = min(n, 3)
    nrow = math.ceil(n / ncol)
    f, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
    axes = axes.ravel()
    ok = [r for r in rows if r.get("status") == "completed" and _number(r.get(fig)) is not None]
    y = np.array([r[fig] for r in ok])
    for ax, p in zip(axes, params, strict=False):
        x = np.array([_number(r.get(p)) if _number(r.get(p)) is not None else np.nan for r in ok])
        ax.plot(x, y, "o", ms=3, alpha=0.7)
        ax.set_xlabel(p, fontsize=8)
        ax.set_ylabel(fig, fontsize=8)
    hist = axes[len(params)]
    # figures spanning decades (millimetres to tens of metres) on a log scale
    log = y.size > 0 and y.min() > 0 and y.max() / y.min() > 100
    if log:
        for ax in axes[:len(params)]:
            ax.set_yscale("log")
    if y.size:
        bins = np.geomspace(y.min(), y.max(), 30) if log else min(30, max(5, y.size // 4))
        hist.hist(y, bins=bins)
        if log:
            hist.set_xscale("log")
    hist.set_xlabel(fig, fontsize=8)
    hist.set_ylabel("runs")
    lo, hi = bounds if bounds is not None else (None, None)
    for ax in axes[:len(params)]:
        for b in (lo, hi):
            if b is not None:
                ax.axhline(b, color="r", lw=0.8, ls="--")
    for b in (lo, hi):
        if b is not None:
            hist.axvline(b, color="r", lw=0.8, ls="--")
    for ax in axes[n:]:
        ax.set_visible(False)
    f.suptitle(f"{fig}: {y.size} completed runs", fontsize=10)
    f.tight_layout()
    atomic_write(path, lambda p: f.savefig(p, dpi=110, format="png"))
    plt.close(f)


def write_report(folder: Path) -> list[Path]:
    """report.md and one figure per main figure; returns the files written."""
    folder = Path(folder)
    spec = _spec(folder)
    try:
        rows = read_table(folder)
    except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise UvmsError(f"{folder / 'runs.parquet'}: unreadable ({exc}); `uvms campaign --resume` writes "
                        "it again from runs.jsonl") from None
    md = folder / "report.md"
    atomic_write(md, lambda p: p.write_text(markdown(spec, rows)))
    files = [md]
    params = parameter_columns(rows, spec.get("varied", []))
    crit = spec.get("criteria", {})
    for fig in main_figures(rows, crit):
        path = folder / f"report_{fig.replace('.', '_').replace('[', '_').replace(']', '')}.png"
        figure(fig, rows, params, crit.get(fig), path)
        files.append(path)
    return files
