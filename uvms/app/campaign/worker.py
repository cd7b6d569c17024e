"""One run of a campaign, on a Dask worker: the mission path and the dotted overrides in, the
run's table row out.

What crosses to the worker is a path and a mapping of plain values; the worker process loads
the mission itself, and its compiled kernels stay loaded for every later run (numba's cache
on disk serves the first). Any outcome is a row: ``completed``, ``diverged`` (the simulation's
own stop, with its message), ``invalid`` (the mission refused a value of this run) or ``failed``
(anything else, with the exception's type and message).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ...exceptions import ConfigError, UvmsError


def execute(mission: str, run_id: str, seed: int, values: dict, overrides: dict[str, Any],
            keep: str | None = None) -> dict:
    """Run one mission and return its row (:func:`uvms.app.campaign.table.make_row`).

    Args:
        mission: the base mission file (a path the worker can read).
        run_id, seed, values: the run's id, seed and varied values (for the row).
        overrides: the dotted keys to set.
        keep: a folder to write the run's results to (``--keep-logs``), or None.
    """
    from ...sim.simulation import Simulation
    from ..mission import load_mission
    from ..results import summarize, write_results
    from .table import make_row

    start = time.perf_counter()
    try:
        m = load_mission(Path(mission), overrides)
        m.name = run_id
        sim = Simulation(m)
        sim.prepare()
        result = sim.run()
        if keep is not None:
            out = Path(keep)
            out.mkdir(parents=True, exist_ok=True)
            summary = write_results(out, result, sim)
        else:
            summary = summarize(result, sim)
    except ConfigError as exc:
        return make_row(run_id, seed, values, "invalid", str(exc), None)
    except UvmsError as exc:
        return make_row(run_id, seed, values, "failed", str(exc), None)
    except Exception as exc:  # noqa: BLE001 - a run's fault is recorded, the campaign goes on
        return make_row(run_id, seed, values, "failed", f"{type(exc).__name__}: {exc}", None)
    row = make_row(run_id, seed, values, result.status, result.message, summary)
    row["run_time"] = time.perf_counter() - start  # load, set-up, run, summary: the whole of it
    return row
