"""The figures of a results folder (log.npz + summary.json), for any mission.

The six figures of the paper's section 6 when the mission has them: the cooperation scheme's
signals (Fig. 1), end-effector orientation (Fig. 2), base attitude (Fig. 3), joint angles
(Fig. 4), the controller's signals (Fig. 5: AGSTA's sliding surfaces, PID's configuration
error; each controller says what in summary.json) and the actuators (Fig. 6, with a row zoomed
after the transient); then, not in the paper, each robot's end-effector position against its
reference (Fig. 7), every tracking error on a log scale (Fig. 8), the base position and yaw
(Fig. 9), the adaptive gains (Fig. 10) and, with a carried object, its pose errors, the grasp
wrenches, the internal forces and the constraint violation (Fig. 11). Components of a vector
are drawn from wide to thin
lines, so that two that coincide both stay visible. A figure
is drawn only for what the mission has (no cooperation, no joints, no end-effector task: no
figure).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model.actuators import joint_mask
from .results import TRANSIENT, read_results, write_output  # noqa: E402

FIGURES = ("fig1_operation_point_virtual_line.png", "fig2_end_effector_orientation.png",
           "fig3_base_attitude.png", "fig4_joint_angles.png", "fig5_controller_signals.png",
           "fig6_actuators.png", "fig7_end_effector_tracking.png", "fig8_tracking_errors.png",
           "fig9_base_position_yaw.png", "fig10_adaptive_gains.png", "fig11_transport.png")
XYZ = ("x", "y", "z")
# the components of a vector drawn from wide to thin, so that curves that coincide (L_x and L_z
# of the paper's line direction (1, 0, 1)) stay visible, one inside the other
LINE_WIDTHS = (2.6, 1.6, 0.8)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    try:
        write_output(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    finally:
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
            ax.plot(t, log[key][:, i], c, lw=LINE_WIDTHS[i], label=f"{key}_{XYZ[i]}")
            ax.plot(t, log[ref][:, i], c + "--", lw=LINE_WIDTHS[i] * 0.6, label=f"{ref},{XYZ[i]}")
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
            ax.plot(t, log[f"{name}.ee_quat"][:, i + 1], c, lw=LINE_WIDTHS[i], label=f"eps_{i + 1}")
            ax.plot(t, log[f"{name}.ee_quat_d"][:, i + 1], c + "--", lw=LINE_WIDTHS[i] * 0.6,
                    label=f"eps_d,{i + 1}")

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
    """Per robot, thrusters (or base forces) and joint torques: the whole run, and a second row
    zoomed after the transient, scaled to what the actuators do there (the first second's
    peaks, kN on Phoenix, would hide the tenths of a newton-metre that follow)."""
    t = log["t"]
    names = list(summary["robots"])
    transient = summary.get("transient", TRANSIENT)
    after = t > transient
    fig, axes = plt.subplots(2 * len(names), 2, figsize=(11, 5.2 * len(names)), squeeze=False)
    for r, name in enumerate(names):
        u = log[f"{name}.u"]
        act = summary["robots"][name]["actuator_names"]
        is_joint = joint_mask(act)
        for col, mask, unit in ((0, ~is_joint, "thrust [N] / base [N, Nm]"), (1, is_joint, "torque [Nm]")):
            for row, sel in ((2 * r, slice(None)), (2 * r + 1, after)):
                ax = axes[row, col]
                for k, i in enumerate(np.flatnonzero(mask)):
                    ax.plot(t[sel], u[sel, i], lw=LINE_WIDTHS[k % 3], label=act[i])
                zoom = row == 2 * r + 1
                ax.set_ylabel(f"{name}: {unit}" + ("\nafter the transient" if zoom else ""), fontsize=8)
                if zoom:
                    ax.set_title(f"zoom after t = {transient:g} s", fontsize=8)
                if mask.any() and not zoom:
                    ax.legend(fontsize=7, ncol=3)
                ax.grid(alpha=0.3)
                ax.set_xlabel("time [s]", fontsize=8)
    fig.suptitle("Applied thruster forces and joint torques (Fig. 6)")
    _save(fig, path)
    return True


def fig_errors(log, summary, path: Path) -> bool:
    """Every tracking error on a log scale: per robot the end-effector position [mm] and attitude
    [deg] errors; the cooperation scheme's errors (|P - P_d|, |L - L_d|) [mm]."""
    robots = [n for n in summary["robots"] if f"{n}.ee_pos_d" in log]
    pairs = [p for c in summary.get("cooperation", []) if c.get("figure")
             for p in c["figure"]["pairs"] if p[0] in log and p[1] in log]
    if not robots and not pairs:
        return False
    t = log["t"]
    panels = len(robots) + (1 if pairs else 0)
    fig, axes = plt.subplots(panels, 1, figsize=(9, 2.8 * panels), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], robots, strict=False):
        e = 1e3 * np.linalg.norm(log[f"{name}.ee_pos"] - log[f"{name}.ee_pos_d"], axis=1)
        ax.semilogy(t, np.maximum(e, 1e-4), lw=0.9, label="position [mm]")
        if f"{name}.ee_quat_d" in log:
            from ..sim.simulation import ee_attitude_error_deg

            a = ee_attitude_error_deg(log[f"{name}.ee_quat"], log[f"{name}.ee_quat_d"])
            ax.semilogy(t, np.maximum(a, 1e-6), lw=0.9, label="attitude [deg]")
        ax.set_ylabel(f"{name}: end effector", fontsize=8)
    if pairs:
        ax = axes[len(robots), 0]
        for key, ref in pairs:
            e = 1e3 * np.linalg.norm(log[key] - log[ref], axis=1)
            ax.semilogy(t, np.maximum(e, 1e-4), lw=0.9, label=f"|{key} - {ref}| [mm]")
        ax.set_ylabel("cooperation", fontsize=8)
    for ax in axes[:, 0]:
        ax.axvline(summary.get("transient", TRANSIENT), color="k", ls=":", lw=0.8)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Tracking errors (dotted: the end of the transient)")
    _save(fig, path)
    return True


def fig_base(log, summary, path: Path) -> bool:
    """Per robot the base position (NED) and yaw."""
    names = list(summary["robots"])
    t = log["t"]
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 2.8 * len(names)), sharex=True, squeeze=False)
    for r, name in enumerate(names):
        p = log[f"{name}.q"][:, :3]
        for i in range(3):
            axes[r, 0].plot(t, p[:, i], lw=LINE_WIDTHS[i], label=f"{'NED'[i]}")
        axes[r, 0].set_ylabel(f"{name}: base position [m]", fontsize=8)
        axes[r, 0].legend(fontsize=7, ncol=3)
        axes[r, 1].plot(t, np.rad2deg(np.unwrap(log[f"{name}.rpy"][:, 2])), lw=0.9)
        axes[r, 1].set_ylabel(f"{name}: yaw [deg]", fontsize=8)
        for ax in axes[r]:
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle("Base position (NED) and yaw")
    _save(fig, path)
    return True


def fig_adaptive(log, summary, path: Path) -> bool:
    """The adaptive gains a controller logs (its figure's ``adaptive`` signal: AGSTA's k1,
    eq. 34a) per degree of freedom, log scale."""
    robots = [(n, r["controller_figure"]["adaptive"]) for n, r in summary["robots"].items()
              if (r.get("controller_figure") or {}).get("adaptive")
              and f"{n}.{r['controller_figure']['adaptive']}" in log]
    if not robots:
        return False
    t = log["t"]
    fig, axes = plt.subplots(len(robots), 1, figsize=(9, 3 * len(robots)), sharex=True, squeeze=False)
    for ax, (name, key) in zip(axes[:, 0], robots, strict=True):
        k = log[f"{name}.{key}"]
        dofs = summary["robots"][name]["dof_names"]
        for i in range(k.shape[1]):
            ax.semilogy(t, np.maximum(k[:, i], 1e-12), lw=LINE_WIDTHS[i % 3], label=dofs[i].split(" ")[0])
        ax.set_ylabel(f"{name}: {key} [-]", fontsize=8)
        ax.legend(fontsize=7, ncol=5)
        ax.grid(alpha=0.3, which="both")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Adaptive gains (AGSTA's k1, eq. 34a)")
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


def fig_transport(log, summary, path: Path) -> bool:
    """A carried object: its position [mm] and attitude [deg] errors, every grasp's force and
    moment on the object (NED), the internal (squeeze) forces and the constraint violation."""
    if "object.pos" not in log or "object.pos_d" not in log:
        return False
    from ..sim.simulation import ee_attitude_error_deg

    t = log["t"]
    grasps = [n for n in summary["robots"] if f"{n}.grasp_wrench" in log]
    fig, axes = plt.subplots(2 + len(grasps), 1, figsize=(9, 2.6 * (2 + len(grasps))), sharex=True,
                             squeeze=False)
    ax = axes[0, 0]
    ax.plot(t, 1e3 * np.linalg.norm(log["object.pos"] - log["object.pos_d"], axis=1), lw=1.0,
            label="position error [mm]")
    ax.plot(t, ee_attitude_error_deg(log["object.quat"], log["object.quat_d"]), lw=1.0,
            label="attitude error [deg]")
    ax.set_ylabel("object", fontsize=8)
    for ax, name in zip(axes[1:-1, 0], grasps, strict=True):
        w = log[f"{name}.grasp_wrench"]
        for i in range(3):
            ax.plot(t, w[:, i], f"C{i}", lw=LINE_WIDTHS[i], label=f"F_{XYZ[i]} [N]")
            ax.plot(t, w[:, 3 + i], f"C{i}--", lw=LINE_WIDTHS[i] * 0.6, label=f"M_{XYZ[i]} [N m]")
        ax.set_ylabel(f"{name} on the object", fontsize=8)
    ax = axes[-1, 0]
    f = log["internal_force"]
    for j in range(f.shape[1]):
        label = "internal force [N]" if f.shape[1] == 1 else f"internal force {j} [N]"
        ax.plot(t, f[:, j], lw=1.0, label=label)
    ax.set_ylabel("squeeze (> 0)", fontsize=8)
    viol = ax.twinx()
    viol.semilogy(t, np.maximum(1e3 * np.nanmax(log["constraint_error"], axis=1), 1e-9), "k:", lw=0.8,
                  label="constraint violation [mm]")
    viol.set_ylabel("violation [mm]", fontsize=8)
    viol.legend(fontsize=7, loc="lower right")
    for ax in axes[:, 0]:
        ax.axvline(summary.get("transient", TRANSIENT), color="k", ls=":", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Carried object: pose errors, grasp wrenches (NED), internal force")
    _save(fig, path)
    return True


def make_figures(folder: Path) -> list[Path]:
    """Draw the figures this mission has into ``folder`` from its log.npz and summary.json."""
    folder = Path(folder)
    log, summary = read_results(folder)
    funcs = (fig_cooperation, fig_orientation, fig_base_attitude, fig_joints, fig_controller, fig_actuators,
             fig_tracking, fig_errors, fig_base, fig_adaptive, fig_transport)
    paths = []
    for func, name in zip(funcs, FIGURES, strict=True):
        if func(log, summary, folder / name):
            paths.append(folder / name)
    return paths
