"""Eelume's thruster layouts compared: moment authority, conditioning and the paper mission.

    python tools/eelume_layouts.py          # authority and condition numbers of each layout
    python tools/eelume_layouts.py --run    # and the paper mission flown with each (~5 s each)
    python tools/eelume_layouts.py --run base_link_pods --set robots.eelume.controller.K_p=1

The layouts are the ones docs/physics.md ("Eelume") and docs/paper-reproduction.md discuss:
``paper`` is robots/eelume as it stands, the others are what was measured on the way to it. Each is
written as a copy of robots/eelume/robot.yaml with its own ``thrusters`` list into a temporary
folder, loaded with :func:`uvms.load_robot`, and (with ``--run``) flown with
``uvms run config/missions/paper.yaml --set robots.eelume.path=<folder>``.

Authority of an axis: the largest pure generalized force along it (the other five base components
zero) with every thruster within its limit, ``min_i u_max / |(B_E^-1)_ik|`` for the square base
block B_E of the thrusters; at the mission's initial joint angles and, as its minimum, on a 5^4
grid over the joint range. A layout whose B_E is rank deficient at neutral is refused by the
loader, with its message.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from uvms import load_robot  # noqa: E402
from uvms.exceptions import UvmsError  # noqa: E402

AXES = ("X", "Y", "Z", "K", "M", "N")
INITIAL_JOINTS_DEG = (10.0, 10.0, -10.0, -10.0)  # config/missions/paper.yaml


def _t(name: str, link: str, position: tuple, axis: tuple) -> dict:
    return {"name": name, "link": link, "position": list(position), "axis": list(axis), "max_force": 60}


X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)

LAYOUTS: dict[str, tuple[str, list[dict] | None]] = {
    "paper": ("robots/eelume: stern, sway on link2/link4, heave on link1 and a pod pair on link4", None),
    "base_link_pods": ("before December 2026: surge and sway pods on the base link, heave on link2/link4", [
        _t("surge_port", "link1", (-0.2, -0.1, 0), X), _t("surge_stbd", "link1", (-0.2, 0.1, 0), X),
        _t("sway_fwd", "link1", (0.2, 0, 0.12), Y), _t("sway_aft", "link1", (-0.2, 0, -0.12), Y),
        _t("heave_2", "link2", (0.292, 0, 0), Z), _t("heave_4", "link4", (0.292, 0, 0), Z)]),
    "mid_tunnels": ("first layout: surge pods, sway and heave tunnels on link2/link4 (roll from 4 cm)", [
        _t("surge_port", "link1", (-0.2, -0.1, 0), X), _t("surge_stbd", "link1", (-0.2, 0.1, 0), X),
        _t("sway_2", "link2", (0.292, 0, 0.04), Y), _t("heave_2", "link2", (0.292, 0, 0), Z),
        _t("sway_4", "link4", (0.292, 0, 0), Y), _t("heave_4", "link4", (0.292, 0, 0), Z)]),
    "aiauv_six": ("the AIAUV's seven with one sway tunnel dropped", [
        _t("surge_up", "link3", (0.44, 0, -0.15), X), _t("surge_down", "link3", (0.44, 0, 0.15), X),
        _t("sway_2", "link2", (0.24, 0, 0), Y), _t("heave_2", "link2", (0.35, 0, 0), Z),
        _t("heave_4", "link4", (0.24, 0, 0.1), Z), _t("sway_4", "link4", (0.35, 0, 0.1), Y)]),
    "pitch_pair_0.3": ("surge up/down pair (z -+0.15) on link3 for pitch, sway link1/link4, heave pods on link3", [
        _t("surge_up", "link3", (0.48, 0, -0.15), X), _t("surge_down", "link3", (0.48, 0, 0.15), X),
        _t("sway_1", "link1", (-0.2, 0, 0), Y), _t("sway_4", "link4", (0.35, 0, 0), Y),
        _t("heave_port", "link3", (0.36, -0.12, 0), Z), _t("heave_stbd", "link3", (0.36, 0.12, 0), Z)]),
    "pitch_pair_0.4": ("the same with the pair at z -+0.2 on link2 and the pods on link2", [
        _t("surge_up", "link2", (0.35, 0, -0.2), X), _t("surge_down", "link2", (0.35, 0, 0.2), X),
        _t("sway_1", "link1", (-0.2, 0, 0), Y), _t("sway_4", "link4", (0.35, 0, 0), Y),
        _t("heave_port", "link2", (0.29, -0.12, 0), Z), _t("heave_stbd", "link2", (0.29, 0.12, 0), Z)]),
    "tail_sway": ("the paper layout with its link2 sway tunnel at the tail (link1, x -0.2): 2.2 m to link4's", [
        _t("stern", "link1", (-0.25, 0, 0), X),
        _t("sway_1", "link1", (-0.2, 0, 0), Y), _t("sway_4", "link4", (0.35, 0, 0), Y),
        _t("heave_1", "link1", (0.0, 0, 0), Z),
        _t("heave_4_port", "link4", (0.24, -0.12, 0), Z), _t("heave_4_stbd", "link4", (0.24, 0.12, 0), Z)]),
    "heave_on_link2": ("the paper layout with its base-link heave tunnel on link2 (x 0.35)", [
        _t("stern", "link1", (-0.25, 0, 0), X),
        _t("sway_2", "link2", (0.24, 0, 0), Y), _t("sway_4", "link4", (0.35, 0, 0), Y),
        _t("heave_2", "link2", (0.35, 0, 0), Z),
        _t("heave_4_port", "link4", (0.24, -0.12, 0), Z), _t("heave_4_stbd", "link4", (0.24, 0.12, 0), Z)]),
}


def write_layout(folder: Path, thrusters: list[dict] | None) -> Path:
    """robots/eelume with ``thrusters`` instead of its own, in ``folder`` (the paper's if None)."""
    source = ROOT / "robots" / "eelume"
    if thrusters is None:
        return source
    text = (source / "robot.yaml").read_text()
    head = text[: text.index("\nthrusters:")]
    lines = "".join(f"  - {json.dumps(t)}\n" for t in thrusters)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "robot.yaml").write_text(head + "\nthrusters:\n" + lines)
    (folder / "eelume.urdf").write_text((source / "eelume.urdf").read_text())
    return folder


def authority(robot, q: np.ndarray) -> np.ndarray:
    """Per base axis, the largest pure generalized force [N, Nm] with every thruster in limits."""
    return authorities(robot, q[None])[0]


def authorities(robot, qs: np.ndarray) -> np.ndarray:
    """:func:`authority` at each configuration of ``qs`` (one stacked B(theta) evaluation)."""
    cols = slice(robot.actuators.col0, robot.actuators.col0 + robot.n_thrusters)
    B = robot.thrust_matrices(qs)[:, :6, cols] * robot.actuator_limits[cols]
    return 1.0 / np.abs(np.linalg.inv(B)).max(axis=1)


def static_figures(robot) -> dict:
    """At neutral, at the mission's initial joint angles and on a 5^4 grid over the joint limits."""
    q = robot.neutral()
    cond0 = np.linalg.cond(robot.thrust_matrix(q)[:6])
    q[7:] = np.deg2rad(INITIAL_JOINTS_DEG)
    initial = authority(robot, q)
    axes = [np.linspace(lo, hi, 5) for lo, hi in zip(robot.joint_lower, robot.joint_upper, strict=True)]
    qs = np.tile(robot.neutral(), (5 ** len(axes), 1))
    qs[:, 7:] = list(itertools.product(*axes))
    conds = np.linalg.cond(robot.thrust_matrices(qs)[:, :6])
    return {"cond_neutral": cond0, "cond_grid_max": float(conds.max()), "authority_initial": initial,
            "authority_grid_min": authorities(robot, qs).min(axis=0)}


def mission_figures(folder: Path, out: Path, overrides: list[str]) -> dict:
    """The paper mission with this layout (and ``uvms run --set`` overrides): Eelume's actuator
    use, tracking, chattering."""
    cmd = [str(Path(sys.executable).parent / "uvms"), "run", str(ROOT / "config/missions/paper.yaml"),
           "--out", str(out), "--force", "--no-plots", "--set", f"robots.eelume.path={folder}"]
    cmd += [a for o in overrides for a in ("--set", o)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode:
        return {"error": (done.stderr or done.stdout).strip().splitlines()[-1]}
    summary = json.loads((out / "summary.json").read_text())
    with np.load(out / "log.npz") as f:
        t, u, q = f["t"], np.abs(f["eelume.u"]), f["eelume.q"]
        transfer = (t > 15.0) & (t <= 60.0)  # the 5-m transfer of P and L (15-59.5 s)
        err = np.linalg.norm(f["eelume.ee_pos"] - f["eelume.ee_pos_d"], axis=1)[transfer]
    robot = load_robot(folder)
    e = summary["robots"]["eelume"]
    thr = np.array([not name.startswith("joint ") for name in e["actuator_names"]])
    limits = np.array([e["actuator_limits"][name] for name in e["actuator_names"]])
    return {
        "thrust_max": u[:, thr].max(), "thrust_from_1s": u[t >= 1.0][:, thr].max(),
        "thrust_after_10s": u[t > 10.0][:, thr].max(), "torque_from_1s": u[t >= 1.0][:, ~thr].max(),
        "saturated_until": float(t[(u[:, thr] >= limits[thr] - 1e-9).any(axis=1)].max(initial=0.0)),
        "cond_mission_max": e["thrust_condition"]["max"],  # the summary's, uvms.app.results
        "authority_mission_min": authorities(robot, q[::45]).min(axis=0),
        "tv_relative": e["input_total_variation_per_s"]["max_relative_to_limit"],
        "ee_error_mm": e["ee_position_error"]["max"] * 1e3,
        "ee_error_transfer_rms_mm": float(np.sqrt(np.mean(err**2))) * 1e3,
        "L_error_mm": summary["L_error"]["max"] * 1e3,
        "sigma_inside_worst": min(e["sigma_inside_alpha_fraction"]["per_dof"]),
    }


def _fmt(v) -> str:
    if isinstance(v, np.ndarray):
        return " ".join(f"{a} {x:.1f}" for a, x in zip(AXES, v, strict=True))
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="store_true", help="fly the paper mission with each layout")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a mission override for --run, as for uvms run")
    ap.add_argument("names", nargs="*", help=f"layouts (default all): {', '.join(LAYOUTS)}")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.names or LAYOUTS:
            text, thrusters = LAYOUTS[name]
            folder = write_layout(Path(tmp) / name, thrusters)
            print(f"{name}: {text}")
            try:
                robot = load_robot(folder)
            except UvmsError as exc:
                print(f"  refused: {exc}")
                continue
            for key, value in {**static_figures(robot),
                               **(mission_figures(folder, Path(tmp) / f"run_{name}", args.set) if args.run else {})}.items():
                print(f"  {key:22s} {_fmt(value)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
