"""``tools/bench.py startup``: the whole ``uvms run --no-plots`` process against its loop.

Issue "Speed II" asks that the whole process of the paper mission take at most 1.3 times the
loop's own wall time. This runs the command as a user does (a new interpreter each time, the
kernel cache warm), five times, and reads the loop's wall time from each run's summary.json;
the rest is start-up (imports, models, the compiled step from numba's cache) and writing the
results. It also times the interpreter importing the command's module alone.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config/missions/paper.yaml"
RUNS = 5


def _run(out: Path) -> tuple[float, float]:
    """(process wall time, loop wall time) of one run [s]."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "uvms.app.cli", "run", str(PAPER), "--out", str(out), "--force",
                    "--no-plots"], check=True, capture_output=True, cwd=ROOT)
    total = time.perf_counter() - t0
    return total, json.loads((out / "summary.json").read_text())["wall_time"]


def bench_startup() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        _run(Path(tmp) / "warm")  # the kernel cache, and the files' pages, warm
        runs = [_run(Path(tmp) / f"r{i}") for i in range(RUNS)]
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import uvms.app.cli"], check=True, cwd=ROOT)
    import_cli = time.perf_counter() - t0
    total = statistics.median(r[0] for r in runs)
    loop = statistics.median(r[1] for r in runs)
    print(f"uvms run paper.yaml --no-plots, median of {RUNS}: process {total:.2f} s, loop {loop:.2f} s, "
          f"ratio {total / loop:.2f} (goal <= 1.3); outside the loop {total - loop:.2f} s")
    print(f"python -c 'import uvms.app.cli': {import_cli:.2f} s")
    return {"process_s": total, "loop_s": loop, "ratio": total / loop, "import_cli_s": import_cli,
            "runs": [list(r) for r in runs]}
