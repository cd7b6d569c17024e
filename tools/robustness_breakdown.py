"""The breakdowns of docs/robustness.md, from a campaign's table.

    uvms campaign config/campaigns/paper_robustness.yaml
    python tools/robustness_breakdown.py [results/campaigns/paper_robustness]

A run counts as noisy for a robot when any of its ``robots.<robot>.measurement_noise.*`` columns
is non-zero. Per robot: the 6-mm claim and the saturated fraction in its noisy and quiet runs,
the quiet runs by mean current speed, how the error correlates with the varied parameters, and
the worst runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uvms.app.campaign.table import read_table  # noqa: E402

FOLDER = ROOT / "results/campaigns/paper_robustness"
CLAIM = 6e-3  # [m] section 6.4
SPEED_BINS = ((0.0, 0.1), (0.1, 0.15), (0.15, 0.3), (0.3, 0.5))


def columns(folder: Path) -> dict[str, np.ndarray]:
    """The campaign table's columns: numbers as float arrays (missing as NaN), the rest as objects."""
    rows = read_table(folder)
    out = {}
    for key in rows[0] if rows else ():
        values = [r.get(key) for r in rows]
        try:
            out[key] = np.array([np.nan if v is None else v for v in values], dtype=float)
        except (TypeError, ValueError):
            out[key] = np.array(values, dtype=object)
    return out


def noisy(c: dict[str, np.ndarray], robot: str) -> np.ndarray:
    keys = [k for k in c if k.startswith(f"robots.{robot}.measurement_noise.")]
    return np.any([np.nan_to_num(c[k]) > 0 for k in keys], axis=0)


def robot_report(c: dict[str, np.ndarray], robot: str) -> list[str]:
    err, sat = c[f"{robot}.ee_position_error.max"], c[f"{robot}.saturated_fraction"]
    speed, direction, runs = c["environment.current.speed"], c["environment.current.direction_deg"], c["run"]
    nz = noisy(c, robot)
    lines = [f"{robot}: {nz.sum()} noisy runs, {(~nz).sum()} quiet"]
    for label, m in (("noisy", nz), ("quiet", ~nz)):
        lines.append(f"  {label}: {np.sum(err[m] <= CLAIM)} of {m.sum()} within 6 mm, median "
                     f"{np.median(err[m]) * 1e3:.1f} mm, worst {err[m].max() * 1e3:.1f} mm "
                     f"({runs[m][np.argmax(err[m])]}); saturated {sat[m].min():.4f}-{sat[m].max():.4f}")
    q = ~nz
    for lo, hi in SPEED_BINS:
        m = q & (speed > lo) & (speed <= hi)
        if m.any():
            lines.append(f"  quiet, current {lo}-{hi} m/s: {np.sum(err[m] <= CLAIM)} of {m.sum()} within "
                         f"6 mm, {err[m].min() * 1e3:.1f}-{err[m].max() * 1e3:.1f} mm")
    for key in ("environment.current.speed", f"robots.{robot}.plant.added_mass", f"robots.{robot}.plant.damping"):
        r = np.corrcoef(err[q], c[key][q])[0, 1]
        slope = np.polyfit(c[key][q], err[q], 1)[0] * 1e3
        lines.append(f"  quiet: correlation of the error with {key} {r:.2f}, slope {slope:.1f} mm per unit")
    worst = np.argsort(-err[q])[:6]
    lines.append("  worst quiet runs: " + ", ".join(
        f"{runs[q][i]} {err[q][i] * 1e3:.1f} mm ({speed[q][i]:.2f} m/s towards {direction[q][i]:.0f} deg)"
        for i in worst))
    peak = c.get(f"{robot}.peak_thrust_after_transient")
    if peak is not None and np.isfinite(peak[q]).any():
        lines.append(f"  quiet: peak thrust after the transient, median {np.nanmedian(peak[q]):.1f}, "
                     f"largest {np.nanmax(peak[q]):.1f}")
    return lines


def main(argv: list[str]) -> int:
    folder = Path(argv[0]) if argv else FOLDER
    if not (folder / "runs.parquet").exists():
        print(f"{folder}: no runs.parquet (run: uvms campaign config/campaigns/paper_robustness.yaml)",
              file=sys.stderr)
        return 2
    c = columns(folder)
    robots = sorted({k.split(".")[1] for k in c if k.startswith("robots.") and ".measurement_noise." in k})
    for robot in robots:
        print("\n".join(robot_report(c, robot)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
