"""Mission files: one YAML with the robots, their task stacks and controllers, the cooperation
scheme, the plugins and the simulation settings. :func:`load_mission` validates all of it
before anything runs; see ``config/missions/paper.yaml`` for a complete example.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Section, load_yaml
from ..control.controllers import DynamicController, build_controller
from ..control.cooperation import CooperationScheme, build_cooperation
from ..control.tasks import build_task
from ..control.weights import JointLimitWeight
from ..exceptions import ConfigError, MissionError, StateError
from ..model.conventions import normalize_quat, quat_to_pin, rpy_to_quat
from ..model.robot import Robot, load_robot
from ..sim.integrate import METHODS
from ..sim.robot import RobotSetup
from .plugins import load_plugins


@dataclass
class Mission:
    name: str
    file: Path
    data: dict  # the resolved YAML (anchors expanded, robot paths absolute)
    dt: float
    duration: float
    integrator: str
    log_every: int
    current: np.ndarray
    robots: dict[str, RobotSetup]
    schemes: list[CooperationScheme] = field(default_factory=list)
    plugins: list[str] = field(default_factory=list)


def _initial_state(sec: Section, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    s = sec.section("initial", {})
    if "quaternion" in s:
        q_raw = s.vector("quaternion", 4)
        try:
            quat = normalize_quat(q_raw)
        except StateError:
            raise s.fail("quaternion", f"a zero quaternion is not an attitude ({q_raw.tolist()})") from None
    else:
        quat = rpy_to_quat(s.vector("rpy", 3, [0.0, 0.0, 0.0]))
    joints = s.vector("joints", robot.n_joints, [0.0] * robot.n_joints)
    bad = (joints < robot.joint_lower) | (joints > robot.joint_upper)
    if np.any(bad):
        raise s.fail("joints", f"initial joint angles outside the limits of {robot.name} for "
                     f"{[robot.joint_names[i] for i in np.flatnonzero(bad)]}")
    q = robot.neutral()
    q[3:7] = quat_to_pin(quat)
    q[7:] = joints
    if "end_effector_position" in s and "base_position" in s:
        raise s.fail("", "give either 'base_position' or 'end_effector_position', not both")
    if "end_effector_position" in s:
        target = s.vector("end_effector_position", 3)
        q[:3] = target - robot.end_effector_pose(q)[0]
    else:
        q[:3] = s.vector("base_position", 3, [0.0, 0.0, 0.0])
    v = s.vector("velocity", robot.nv, [0.0] * robot.nv)
    s.finish()
    return q, v


def _levels(sec: Section, robot: Robot, q0: np.ndarray, v0: np.ndarray) -> list[list]:
    kin = robot.kinematics(q0, v0).copy()  # the initial kinematics, for references that hold it
    levels_raw = sec.list("tasks")
    if not levels_raw:
        raise sec.fail("tasks", "expected at least one priority level")
    levels, names = [], set()
    for i, level in enumerate(levels_raw):
        if not isinstance(level, list) or not level:
            raise sec.fail(f"tasks[{i}]", "each priority level is a non-empty list of tasks")
        tasks = []
        for j, entry in enumerate(level):
            entry_sec = Section(entry, sec.file, sec.path(f"tasks[{i}][{j}]"), MissionError)
            task = build_task(entry_sec, robot, kin)
            if task.cooperative and any(t.cooperative for lv in levels + [tasks] for t in lv):
                raise sec.fail(f"tasks[{i}][{j}].type", "a robot has one end effector: one "
                               "end_effector_configuration task at the most")
            if task.name in names:
                raise sec.fail(f"tasks[{i}][{j}].name", f"duplicate task name '{task.name}'")
            names.add(task.name)
            tasks.append(task)
        levels.append(tasks)
    return levels


def _robot_setup(sec: Section, name: str, mission_dir: Path, rho: float) -> tuple[RobotSetup, str]:
    raw_path = sec.string("path")
    path = (mission_dir / raw_path).resolve()
    try:
        robot = load_robot(path)
    except ConfigError as exc:
        if not path.exists():
            raise sec.fail("path", f"robot directory '{path}' does not exist") from None
        raise exc
    if abs(robot.rho - rho) > 1e-9:
        raise sec.fail("path", f"{name} was described for water density {robot.rho} kg/m^3 but the "
                       f"mission's environment.water_density is {rho}")
    if "ee_orientation" in sec.data:
        raise sec.fail("ee_orientation", "the end-effector attitude reference is now the 'orientation' "
                       "section of the end_effector_configuration task (same keys)")
    q0, v0 = _initial_state(sec, robot)
    levels = _levels(sec, robot, q0, v0)
    weight = JointLimitWeight.from_yaml(sec.section("weight"), robot) if "weight" in sec \
        else JointLimitWeight.none(robot)
    controller = build_controller(sec.section("controller"), robot)
    if not controller.compiled and type(controller).control is DynamicController.control:
        raise sec.fail("controller.type", f"controller type '{controller.type_name}' has neither a compiled "
                       "state nor a control(signals, dt) method (docs/extending.md)")
    sec.finish()
    return RobotSetup(name, robot, q0, v0, levels, weight, controller), str(path)


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission YAML (see ``config/missions/paper.yaml``)."""
    path = Path(path)
    data = load_yaml(path, MissionError)
    top = Section(data, path, "", MissionError)
    plugins = load_plugins(top)
    name = top.string("name", path.stem)
    top.raw("description", "")
    sim = top.section("simulation")
    dt = sim.number("dt", min=0.0, strict_min=True)
    duration = sim.number("duration", min=0.0, strict_min=True)
    integrator = sim.string("integrator", "euler", choices=METHODS)
    log_every = int(sim.number("log_every", 10, min=1))
    sim.finish()
    if dt > duration:
        raise top.fail("simulation.dt", f"dt = {dt} s exceeds the duration {duration} s")

    env = top.section("environment", {})
    rho = env.number("water_density", 1025.0, min=0.0, strict_min=True)
    current = env.vector("current", 3, [0.0, 0.0, 0.0])
    env.finish()

    rsec = top.section("robots")
    if not rsec.keys():
        raise rsec.fail("", "expected at least one robot")
    robots, resolved_paths = {}, {}
    for rname in rsec.keys():
        setup, rpath = _robot_setup(rsec.section(str(rname)), str(rname), path.parent, rho)
        robots[str(rname)] = setup
        resolved_paths[str(rname)] = rpath
    rsec.finish(extra_valid=rsec.keys())

    schemes = []
    if "cooperation" in top:
        tasks = {n: s.cooperative_task for n, s in robots.items()}
        schemes.append(build_cooperation(top.section("cooperation"), tasks))
    for key in data:
        if str(key).startswith("x-"):
            top.raw(str(key))
    top.finish()

    resolved = dict(data)
    resolved["robots"] = {k: dict(v, path=resolved_paths[k]) for k, v in data["robots"].items()}
    if plugins:
        resolved["plugins"] = [str((path.parent / p).resolve()) if p.endswith(".py") or "/" in p else p
                               for p in plugins]
    resolved = {k: v for k, v in resolved.items() if not str(k).startswith("x-")}
    return Mission(name, path, resolved, dt, duration, integrator, log_every, current, robots, schemes,
                   plugins)
