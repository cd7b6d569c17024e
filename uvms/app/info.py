"""Human-readable summary of a robot (``uvms info ROBOT``)."""

from __future__ import annotations

import itertools

import numpy as np

from ..model.robot import Robot


def thrust_condition_sweep(robot: Robot, points: int = 5) -> tuple[float, float, float]:
    """Min, median and max condition number of B(theta) over a grid of joint angles.

    The grid spans each joint's limits with ``points`` values (capped at 4096 configurations).
    """
    if robot.n_joints == 0:
        c = float(np.linalg.cond(robot.thrust_matrix(robot.neutral())))
        return c, c, c
    n = points
    while n > 2 and n**robot.n_joints > 4096:
        n -= 1
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(robot.joint_lower, robot.joint_upper,
                                                     strict=True)]
    conds = []
    q = robot.neutral()
    for theta in itertools.product(*axes):
        q[7:] = theta
        conds.append(np.linalg.cond(robot.thrust_matrix(q)))
    conds = np.array(conds)
    return float(conds.min()), float(np.median(conds)), float(conds.max())


def summary(robot: Robot) -> str:
    d = robot.description
    lines = [f"robot {robot.name}: {d.yaml_path}", f"  URDF {d.urdf_path}",
             f"  water density {robot.rho} kg/m^3, gravity {robot.g} m/s^2",
             f"  dimensions: nq = {robot.nq}, nv = {robot.nv} (6 base + {robot.n_joints} joints)",
             "  links (mass from the URDF, displaced volume from robot.yaml):"]
    vols = {lh.link: lh.volume for lh in d.links}
    for name, link in d.urdf.link_map.items():
        m = link.inertial.mass if link.inertial is not None and link.inertial.mass else 0.0
        v = vols.get(name, 0.0)
        lines.append(f"    {name:<14} mass {m:10.3f} kg   volume {v * 1e3:10.3f} L   "
                     f"buoyancy/weight {robot.rho * v / m if m else 0.0:6.3f}")
    lines.append(f"  total mass {robot.mass:.3f} kg, displaced volume {robot.volume:.5f} m^3 "
                 f"(buoyancy {robot.rho * robot.volume:.3f} kg)")
    lines.append(f"  joints ({robot.n_joints}):")
    for j, name in enumerate(robot.joint_names):
        lines.append(f"    {name:<14} [{np.rad2deg(robot.joint_lower[j]):8.2f}, "
                     f"{np.rad2deg(robot.joint_upper[j]):8.2f}] deg   effort {robot.joint_effort[j]:g} Nm")
    lines.append(f"  end effector: {d.end_effector}")
    lines.append(f"  actuators ({robot.n_actuators}):")
    for name, lim in zip(robot.actuator_names, robot.actuator_limits, strict=True):
        unit = "Nm" if name.startswith("joint ") or (name.startswith("base ") and name[-1] in "KMN") else "N"
        lines.append(f"    {name:<20} max {lim:g} {unit}")
    B = robot.thrust_matrix(robot.neutral())
    s = np.linalg.svd(B, compute_uv=False)
    lines.append(f"  thrust configuration matrix B: {B.shape[0]} x {B.shape[1]}, rank "
                 f"{int(np.sum(s > 1e-9 * s[0]))}, condition number at neutral {s[0] / s[-1]:.2f}")
    if robot.n_thrusters:
        lo, med, hi = thrust_condition_sweep(robot)
        lines.append(f"  condition number over the joint range (grid): min {lo:.2f}, "
                     f"median {med:.2f}, max {hi:.2f}")
    return "\n".join(lines)
