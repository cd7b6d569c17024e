#!/usr/bin/env python3
"""uvms benchmarks: speed goals live here, never in unit tests.

    python tools/bench.py dynamics   # us per forward_dynamics call vs Pinocchio's own calls
    python tools/bench.py floor      # per robot: Pinocchio's crba + nonLinearEffects (the floor)
    python tools/bench.py step       # per robot: one closed-loop step, with its breakdown
    python tools/bench.py mission    # the paper mission's wall time and real-time factor
    python tools/bench.py scaling    # step cost vs number of Eelume joints and of robots
    python tools/bench.py plugin     # the plugin examples (staged path) against built-in twins
    python tools/bench.py campaign   # campaign throughput, 1 vs 2 workers; per-run overhead
    python tools/bench.py startup    # the whole `uvms run --no-plots` process against its loop
    python tools/bench.py plant      # Eelume's plant alone against MuJoCo's mj_step (needs .[bench])

Each prints a table and writes bench.json (merged with earlier subcommands' results).
Timings are medians of repeated batches on one core; the machine's other load adds noise.
uvms' compiled code counts references inline (uvms.compiled._refcounts.inline_reference_counts);
UVMS_ATOMIC_REFCOUNTS=1 measures with numba's own (atomic, called) counts.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uvms.compiled._refcounts import INLINE_COUNTS  # noqa: E402
from uvms.model.robot import load_robot  # noqa: E402

ROBOTS = {"phoenix": ROOT / "robots/phoenix", "eelume": ROOT / "robots/eelume",
          "box_rov_so100": ROOT / "robots/examples/box_rov_so100"}


def timeit_us(fn: Callable[[], object], n: int = 2000, repeat: int = 7, best: bool = False) -> float:
    """Median (or with ``best``, minimum) over ``repeat`` batches of the mean time of one call [us].

    The minimum is what the code costs when the machine lets it run; on this virtual machine,
    whose speed drifts by up to a factor of 2 over minutes, it is the figure that compares
    measurements taken at different moments (a ratio of two medians mixes two machine states).
    """
    fn()
    batches = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        batches.append((time.perf_counter() - t0) / n * 1e6)
    return min(batches) if best else statistics.median(batches)


def random_state(robot, rng):
    q = pin.integrate(robot.model, robot.neutral(), rng.normal(scale=0.3, size=robot.nv))
    q[7:] = np.clip(q[7:], robot.joint_lower, robot.joint_upper)
    return q, rng.normal(scale=0.3, size=robot.nv)


def bench_dynamics() -> dict:
    rng = np.random.default_rng(0)
    rows = {}
    for name, path in ROBOTS.items():
        if not (path / "robot.yaml").exists():
            continue
        r = load_robot(path)
        m, d = r.model, r.model.createData()
        q, v = random_state(r, rng)
        tau = rng.normal(size=r.nv)
        vc = np.array([0.2, 0.1, 0.0])
        rows[name] = {
            "nv": r.nv,
            "forward_dynamics_us": timeit_us(lambda: r.forward_dynamics(q, v, tau, current=vc)),
            "pin_computeAllTerms_us": timeit_us(lambda: pin.computeAllTerms(m, d, q, v)),
            "pin_aba_us": timeit_us(lambda: pin.aba(m, d, q, v, tau)),
            "pin_crba_us": timeit_us(lambda: pin.crba(m, d, q)),
            "pin_nle_us": timeit_us(lambda: pin.nonLinearEffects(m, d, q, v)),
        }
    print(f"{'robot':<15}{'nv':>4}{'fwd dyn [us]':>14}{'computeAllTerms':>17}{'aba':>8}{'crba':>8}{'nle':>8}")
    for name, row in rows.items():
        print(f"{name:<15}{row['nv']:>4}{row['forward_dynamics_us']:>14.1f}{row['pin_computeAllTerms_us']:>17.2f}"
              f"{row['pin_aba_us']:>8.2f}{row['pin_crba_us']:>8.2f}{row['pin_nle_us']:>8.2f}")
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["dynamics", "floor", "step", "mission", "scaling", "plugin", "campaign",
                                       "startup", "plant"])
    p.add_argument("--out", type=Path, default=Path("bench.json"))
    args = p.parse_args(argv)
    print(f"reference counts in uvms' code: {'inline' if INLINE_COUNTS else 'numba' + chr(39) + 's own'}")
    if args.what == "dynamics":
        result = bench_dynamics()
    elif args.what == "campaign":
        from bench_campaign import bench_campaign

        result = bench_campaign()
    elif args.what == "startup":
        from bench_startup import bench_startup

        result = bench_startup()
    elif args.what == "plant":
        from bench_plant import bench_plant

        result = bench_plant()
    else:
        from bench_loop import BENCHES  # the closed-loop benchmarks (issue: performance)

        result = BENCHES[args.what]()
    old = json.loads(args.out.read_text()) if args.out.is_file() else {}
    old[args.what] = result
    args.out.write_text(json.dumps(old, indent=2))
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
