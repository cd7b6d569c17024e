"""The figures of a results folder (log.npz + summary.json), for any mission.

The six figures of the paper's section 6 when the mission has them: the cooperation scheme's
signals (Fig. 1), end-effector orientation (Fig. 2), base attitude (Fig. 3), joint angles
(Fig. 4), the controller's signals (Fig. 5: AGSTA's sliding surfaces, PID's configuration
error; each controller says what in summary.json) and the actuators (Fig. 6); then each robot's
end-effector position against its reference and the error (Fig. 7, not in the paper). A figure
is drawn only for what the mission has (no cooperation, no joints, no end-effector task: no
figure).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model.actuators import joint_mask
from .results import TRANSIENT, atomic_write, read_log  # noqa: E402

FIGURES = ("fig1_operation_point_virtual_line.png", "fig2_end_effector_orientation.png",
           "fig3_base_attitude.png", "fig4_joint_angles.png", "fig5_controller_signals.png",
           "fig6_actuators.png", "fig7_end_effector_tracking.png")
XYZ = ("x", "y", "z")


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)


def fig_cooperation(log, summary, path: Path) -> bool:
    specs = [c["figure"] for c in summary.get("cooperation", []) if c.get("figure")]
    pairs = [p for spec in specs for p in spec["pairs"] if p[0] in log and p[1] in log]
    if not pairs:
        return False
    t = log["t"]
    fig, axes = plt.subplots(len(pairs), 1, figsize=(8, 3 * len(pairs)), sharex=True, squeeze=False)
    for ax, (key, ref) in zip(axes[:, 0], pairs, strict=True):
        for i, c in enumerate(("C0", "C1", "C2")):
            ax.plot(t, log[key][:, i], c, label=f"{key}_{XYZ[i]}")
            ax.plot(t, log[ref][:, i], c + "--", label=f"{ref},{XYZ[i]}")
        ax.set_ylabel(f"{key} [m] (NED)")
        ax.legend(ncol=3, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(specs[0].get("title", "Cooperation"))
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, path)
    return True


def _per_robot(log, names: list[str], path: Path, title: str, ylabel: str, draw,
               legend_cols: int = 3) -> bool:
    """One row per robot sharing the time axis; ``draw(ax, name, t)`` plots a robot's curves."""
    if not names:
        return False
    t = log["t"]
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 3 * len(names)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        draw(ax, name, t)
        ax.set_ylabel(f"{name}: {ylabel}")
        ax.legend(ncol=legend_cols, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("time [s]")
    _save(fig, path)
    return True


def fig_orientation(log, summary, path: Path) -> bool:
    def draw(ax, name, t):
        for i, c in enumerate(("C0", "C1", "C2")):
            ax.plot(t, log[f"{name}.ee_quat"][:, i + 1], c, label=f"eps_{i + 1}")
            ax.plot(t, log[f"{name}.ee_quat_d"][:, i + 1], c + "--", label=f"eps_d,{i + 1}")

    names = [n for n in summary["robots"] if f"{n}.ee_quat_d" in log]
    return _per_robot(log, names, path, "End-effector orientation, vector part of the quaternion (Fig. 2)",
                      "eps_e [-]", draw)


def fig_base_attitude(log, summary, path: Path) -> bool:
    def draw(ax, name, t):
        rpy = np.rad2deg(log[f"{name}.rpy"])
        for i, lab in enumerate(("roll", "pitch")):
            ax.plot(t, rpy[:, i], label=lab)

    return _per_robot(log, list(summary["robots"]), path, "Base attitude: roll and pitch (Fig. 3)",
                      "angle [deg]", draw)


def fig_joints(log, summary, path: Path) -> bool:
    def draw(ax, name, t):
        theta = np.rad2deg(log[f"{name}.q"][:, 7:])
        for i, (jn, (lo, hi)) in enumerate(summary["robots"][name]["joint_limits_deg"].items()):
            line, = ax.plot(t, theta[:, i], label=jn)
            ax.axhline(lo, color=line.get_color(), ls=":", lw=0.8)
            ax.axhline(hi, color=line.get_color(), ls=":", lw=0.8)

    names = [n for n, r in summary["robots"].items() if r["joint_limits_deg"]]
    return _per_robot(log, names, path, "Joint angles and joint limits (dotted) (Fig. 4)",
                      "joint angle [deg]", draw, legend_cols=4)


def fig_controller(log, summary, path: Path) -> bool:
    """Each robot's controller signal (its summary's ``controller_figure``), base and joint
    degrees of freedom apart, the whole run and a zoom after the transient."""
    robots = [(n, r) for n, r in summary["robots"].items()
              if r.get("controller_figure") and f"{n}.{r['controller_figure']['signal']}" in log]
    if not robots:
        return False
    t = log["t"]
    transient = summary.get("transient", TRANSIENT)
    after = t > transient
    fig, axes = plt.subplots(2 * len(robots), 2, figsize=(11, 6 * len(robots)), squeeze=False)
    for r, (name, info) in enumerate(robots):
        spec = info["controller_figure"]
        s = log[f"{name}.{spec['signal']}"]
        dofs = info["dof_names"]
        bands = np.array(spec["bands"]) if spec.get("bands") else None
        units = spec.get("units", ["", ""])
        for part, (lo, hi) in enumerate(((0, 6), (6, s.shape[1]))):
            for col in range(2):
                ax = axes[2 * r + part, col]
                sel = slice(None) if col == 0 else after
                for i in range(lo, hi):
                    ax.plot(t[sel], s[sel, i], lw=0.8, label=dofs[i].split(" ")[0])
                if col == 1:
                    band = f", dotted: +-{spec.get('band_label', 'band')}" if bands is not None else ""
                    ax.set_title(f"zoom after t = {transient:g} s{band}", fontsize=8)
                    if bands is not None and hi > lo:
                        a = bands[lo:hi].max()
                        ax.axhline(a, color="k", ls=":", lw=0.8)
                        ax.axhline(-a, color="k", ls=":", lw=0.8)
                ax.set_ylabel(f"{name} {spec['signal']} {'base' if part == 0 else 'joints'} [{units[part]}]",
                              fontsize=8)
                ax.grid(alpha=0.3)
                if col == 0 and hi > lo:
                    ax.legend(fontsize=7, ncol=3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    labels = sorted({info["controller_figure"]["label"] for _, info in robots})
    fig.suptitle(f"Controller signals: {'; '.join(labels)} (Fig. 5)")
    _save(fig, path)
    return True


def fig_actuators(log, summary, path: Path) -> bool:
    t = log["t"]
    names = list(summary["robots"])
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 3 * len(names)), squeeze=False, sharex=True)
    for r, name in enumerate(names):
        u = log[f"{name}.u"]
        act = summary["robots"][name]["actuator_names"]
        is_joint = joint_mask(act)
        for col, mask, unit in ((0, ~is_joint, "thrust [N] / base [N, Nm]"), (1, is_joint, "torque [Nm]")):
            ax = axes[r, col]
            for i in np.flatnonzero(mask):
                ax.plot(t, u[:, i], lw=0.8, label=act[i])
            ax.set_ylabel(f"{name}: {unit}", fontsize=8)
            if mask.any():
                ax.legend(fontsize=7, ncol=3)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Applied thruster forces and joint torques (Fig. 6)")
    _save(fig, path)
    return True


def fig_tracking(log, summary, path: Path) -> bool:
    """Per robot with an end-effector task: p_e against p_d (NED), and |p_e - p_d| (log scale)."""
    names = [n for n in summary["robots"] if f"{n}.ee_pos_d" in log]
    if not names:
        return False
    t = log["t"]
    fig, axes = plt.subplots(len(names), 2, figsize=(12, 3 * len(names)), sharex=True, squeeze=False)
    for r, name in enumerate(names):
        p, pd = log[f"{name}.ee_pos"], log[f"{name}.ee_pos_d"]
        for i, c in enumerate(("C0", "C1", "C2")):
            axes[r, 0].plot(t, p[:, i], c, lw=0.9, label=f"p_{XYZ[i]}")
            axes[r, 0].plot(t, pd[:, i], c + "--", lw=0.9, label=f"p_d,{XYZ[i]}")
        axes[r, 0].set_ylabel(f"{name}: end effector [m] (NED)", fontsize=8)
        axes[r, 0].legend(ncol=3, fontsize=7)
        e = np.linalg.norm(p - pd, axis=1) * 1e3
        axes[r, 1].semilogy(t, np.maximum(e, 1e-4), lw=0.8)
        axes[r, 1].axvline(summary.get("transient", TRANSIENT), color="k", ls=":", lw=0.8)
        axes[r, 1].set_ylabel(f"{name}: |p_e - p_d| [mm]", fontsize=8)
        for ax in axes[r]:
            ax.grid(alpha=0.3, which="both")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("End-effector position and its tracking error (dotted: the end of the transient)")
    _save(fig, path)
    return True


def make_figures(folder: Path) -> list[Path]:
    """Draw the figures this mission has into ``folder`` from its log.npz and summary.json."""
    folder = Path(folder)
    log = read_log(folder)
    summary = json.loads((folder / "summary.json").read_text())
    funcs = (fig_cooperation, fig_orientation, fig_base_attitude, fig_joints, fig_controller, fig_actuators,
             fig_tracking)
    paths = []
    for func, name in zip(funcs, FIGURES, strict=True):
        if func(log, summary, folder / name):
            paths.append(folder / name)
    return paths
