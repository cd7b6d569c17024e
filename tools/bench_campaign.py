"""``python tools/bench.py campaign``: a campaign's throughput with one and two local workers,
and the per-run overhead on a warm worker against the paper mission's simulation time.

A 16-run campaign of a short mission (Eelume alone, 20 s simulated, the beta of AGSTA varied)
runs on an embedded LocalCluster of 1 and of 2 single-threaded worker processes. Throughput is
taken between the first and the last finished run (the cluster's start and the kernels' first
load in each worker are reported apart, as start-up). The overhead of a run on its worker is its
row's ``run_time`` (load, set-up, simulation, summary) minus its loop's ``wall_time``; end to end
it is a worker's wall time per run (workers / throughput) minus the loop, which adds the
scheduling and the row's way back to the client's table.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
RUNS = 16


def _campaign(folder: Path) -> Path:
    path = folder / "bench.yaml"
    betas = [60.0 + 2.0 * i for i in range(RUNS)]
    path.write_text(yaml.safe_dump({"mission": str(ROOT / "config/missions/eelume_alone.yaml"),
                                    "overrides": {"simulation.duration": 20.0},
                                    "grid": {"robots.eelume.controller.beta": betas}}))
    return path


def _paper_loop_time() -> float:
    from uvms.app.mission import load_mission
    from uvms.sim.simulation import Simulation

    sim = Simulation(load_mission(ROOT / "config/missions/paper.yaml"))
    return sim.run().wall_time


def bench_campaign() -> dict:
    from uvms.app.campaign.engine import run_campaign
    from uvms.app.campaign.spec import load_campaign

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        camp = load_campaign(_campaign(Path(tmp)))
        for workers in (1, 2):
            stamps: list[float] = []
            t0 = time.perf_counter()
            res = run_campaign(camp, Path(tmp) / f"w{workers}", workers=workers,
                               progress=lambda row: stamps.append(time.perf_counter()))
            total = time.perf_counter() - t0
            assert res.count("completed") == RUNS, [r["message"] for r in res.rows]
            # steady state: after the first run of each worker (cluster start, kernel load)
            steady = (len(stamps) - workers) / (stamps[-1] - stamps[workers - 1]) * 60.0
            overhead = [r["run_time"] - r["wall_time"] for r in res.rows]
            per_run = 60.0 * workers / steady  # a worker's wall time per run, scheduling included
            out[f"{workers}_workers"] = {"runs_per_minute": steady, "total_s": total,
                                         "end_to_end_overhead_s": per_run - statistics.median(
                                             r["wall_time"] for r in res.rows),
                                         "start_up_s": stamps[workers - 1] - t0,
                                         "overhead_median_s": statistics.median(overhead),
                                         "loop_median_s": statistics.median(r["wall_time"] for r in res.rows)}
    paper = _paper_loop_time()
    one, two = out["1_workers"], out["2_workers"]
    out["speed_up_2_vs_1"] = two["runs_per_minute"] / one["runs_per_minute"]
    out["paper_loop_s"] = paper
    out["overhead_vs_paper_loop"] = two["overhead_median_s"] / paper
    out["end_to_end_overhead_vs_paper_loop"] = two["end_to_end_overhead_s"] / paper
    print(f"{'workers':>8} {'runs/min':>9} {'start-up s':>11} {'total s':>8} {'loop s':>7} "
          f"{'on worker s':>12} {'end to end s':>13}")
    for w in (1, 2):
        r = out[f"{w}_workers"]
        print(f"{w:>8} {r['runs_per_minute']:>9.1f} {r['start_up_s']:>11.1f} {r['total_s']:>8.1f} "
              f"{r['loop_median_s']:>7.2f} {r['overhead_median_s']:>12.3f} {r['end_to_end_overhead_s']:>13.3f}")
    print(f"2 workers vs 1: {out['speed_up_2_vs_1']:.2f}x (goal >= 1.7x); per-run overhead on a warm worker "
          f"{two['overhead_median_s']:.3f} s (load, set-up, summary), {two['end_to_end_overhead_s']:.3f} s "
          f"end to end (with scheduling and the row): {100 * out['end_to_end_overhead_vs_paper_loop']:.1f} % "
          f"of the paper mission's loop ({paper:.2f} s; goal <= 10 %)")
    return out
