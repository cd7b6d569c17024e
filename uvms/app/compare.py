"""``uvms compare DIR DIR ...``: results folders side by side, a table and a figure.

The table has a column per run and, for every run after the first, its difference from the
first (absolute and in per cent).

For every robot the runs share: the end-effector position and attitude errors after the initial
transient (max, RMS), the peak and RMS actuator commands after the transient (thrusters and
joints apart, also as a fraction of the limits), the input total variation per second relative
to the limits (a chattering figure) and the fraction of samples with a saturated command. The
figure shows, per robot, the end-effector position error and the largest thrust and torque
over time, one line per run. Both are written into ``--out`` (``comparison.md``,
``comparison.png``) and the table is printed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..exceptions import ConfigError, OutputExistsError, UvmsError
from ..model.actuators import joint_mask
from .results import TRANSIENT, check_writable, make_folder, read_results, write_output


def _load(folder: Path) -> tuple[str, dict, dict]:
    folder = Path(folder)
    log, summary = read_results(folder)
    return folder.name, log, summary


def _row(name: str, log: dict, info: dict, transient: float) -> dict:
    t = log["t"]
    after = t > transient
    u = np.abs(log[f"{name}.u"][after])
    is_joint = joint_mask(info["actuator_names"])
    lim = np.array([info["actuator_limits"][a] for a in info["actuator_names"]])

    def part(mask):
        if not mask.any() or not u.size:
            return None, None, None
        peak = u[:, mask].max()
        rms = float(np.sqrt(np.mean(u[:, mask] ** 2, axis=0)).max())
        return float(peak), rms, float((u[:, mask] / lim[mask]).max())

    thr, tq = part(~is_joint), part(is_joint)
    e = info.get("ee_position_error", {})
    o = info.get("ee_orientation_error_deg", {})
    return {"ee max [mm]": 1e3 * e["max"] if e.get("max") is not None else None,
            "ee RMS [mm]": 1e3 * e["rms"] if e.get("rms") is not None else None,
            "attitude max [deg]": o.get("max"),
            "peak thrust [N]": thr[0], "RMS thrust [N]": thr[1], "peak thrust / limit": thr[2],
            "peak torque [Nm]": tq[0], "RMS torque [Nm]": tq[1], "peak torque / limit": tq[2],
            "input TV / limit [1/s]": info["input_total_variation_per_s"]["max_relative_to_limit"],
            "saturated fraction (whole run)": info["saturated_fraction"]}


def _fmt(x) -> str:
    if x is None:
        return "-"
    return f"{x:.3g}" if abs(x) < 1e4 else f"{x:.0f}"


def _diff(x, ref) -> str:
    """x - ref, and relative to ref when ref is not zero."""
    if x is None or ref is None:
        return "-"
    d = x - ref
    rel = f" ({100 * d / abs(ref):+.0f} %)" if ref else ""
    return f"{d:+.3g}{rel}"


def shared_robots(runs: list[tuple[str, dict, dict]]) -> list[str]:
    """The robots every run has, in the first run's order."""
    return [r for r in runs[0][2]["robots"] if all(r in s["robots"] for _, _, s in runs)]


def table(runs: list[tuple[str, dict, dict]]) -> str:
    """Markdown: one block per robot the runs share, one column per run."""
    robots = shared_robots(runs)
    transients = sorted({s.get("transient", TRANSIENT) for _, _, s in runs})
    lines = [f"Figures after the initial transient (t > {' / '.join(f'{x:g}' for x in transients)} s) "
             "unless marked 'whole run'."]
    for name in robots:
        rows = [_row(name, log, s["robots"][name], s.get("transient", TRANSIENT)) for _, log, s in runs]
        ctrl = [s["robots"][name].get("controller", "?") for _, _, s in runs]
        heads = [f"{label} ({c})" for (label, _, _), c in zip(runs, ctrl, strict=True)]
        # each later run against the first: the difference, and as a percentage of the first
        heads += [f"{label} - {runs[0][0]}" for label, _, _ in runs[1:]]
        cols = len(heads) + 1
        lines += ["", f"**{name}**", "", "| | " + " | ".join(heads) + " |", "|---" * cols + "|"]
        for key in rows[0]:
            diffs = [_diff(r[key], rows[0][key]) for r in rows[1:]]
            lines.append(f"| {key} | " + " | ".join([_fmt(r[key]) for r in rows] + diffs) + " |")
    return "\n".join(lines) + "\n"


def figure(runs: list[tuple[str, dict, dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robots = shared_robots(runs)
    fig, axes = plt.subplots(len(robots), 3, figsize=(14, 3.2 * len(robots)), squeeze=False)
    for i, name in enumerate(robots):
        for label, log, s in runs:
            info = s["robots"][name]
            t = log["t"]
            ctrl = info.get("controller", "?")
            if f"{name}.ee_pos_d" in log:
                e = np.linalg.norm(log[f"{name}.ee_pos"] - log[f"{name}.ee_pos_d"], axis=1)
                axes[i, 0].semilogy(t, np.maximum(e * 1e3, 1e-4), lw=0.8, label=f"{label} ({ctrl})")
            is_joint = joint_mask(info["actuator_names"])
            u = np.abs(log[f"{name}.u"])
            if (~is_joint).any():
                axes[i, 1].semilogy(t, np.maximum(u[:, ~is_joint].max(axis=1), 1e-6), lw=0.8, label=label)
            if is_joint.any():
                axes[i, 2].semilogy(t, np.maximum(u[:, is_joint].max(axis=1), 1e-6), lw=0.8, label=label)
        axes[i, 0].set_ylabel(f"{name}\nend-effector error [mm]")
        axes[i, 1].set_ylabel("largest |thrust| [N]")
        axes[i, 2].set_ylabel("largest |torque| [Nm]")
        for ax in axes[i]:
            ax.axvline(runs[0][2].get("transient", TRANSIENT), color="k", ls=":", lw=0.8)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(" vs ".join(label for label, _, _ in runs))
    fig.tight_layout()
    try:
        write_output(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    finally:
        plt.close(fig)


def compare(folders: list[Path], out: Path) -> str:
    """Write ``comparison.md`` and ``comparison.png`` into ``out``; returns the table."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder (the comparison goes into a folder)")
    check_writable(out, folder=True, what="the comparison folder")
    runs = [_load(f) for f in folders]
    labels = [r[0] for r in runs]
    if len(set(labels)) != len(labels):  # two folders of the same name: their parents tell them apart
        runs = [(f"{Path(f).parent.name}/{r[0]}", r[1], r[2]) for f, r in zip(folders, runs, strict=True)]
    if not shared_robots(runs):  # the comparison is per robot: nothing to compare, nothing written
        names = "; ".join(f"{f}: {', '.join(r[2]['robots'])}" for f, r in zip(folders, runs, strict=True))
        raise UvmsError(f"compare: the results folders have no robot in common ({names}); the comparison "
                        "is per robot")
    text = table(runs)
    make_folder(out)
    write_output(out / "comparison.md", lambda p: p.write_text(
        "# uvms compare " + " ".join(str(f) for f in folders) + "\n\n" + text))
    figure(runs, out / "comparison.png")
    return text


def _cmd(args: argparse.Namespace) -> int:
    if len(args.dirs) < 2:
        raise ConfigError(None, "compare", f"expected two or more results folders, found {len(args.dirs)}")
    print(compare([Path(d) for d in args.dirs], Path(args.out)), end="")
    return 0


def register_cli(sub) -> None:
    p = sub.add_parser("compare", help="compare results folders: a table and a figure")
    p.add_argument("dirs", nargs="+", help="results folders (uvms run writes them)")
    p.add_argument("--out", default="results/comparison", help="folder for comparison.md and .png")
    p.set_defaults(func=_cmd)
