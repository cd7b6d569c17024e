"""Mission files: one YAML with the robots, their task stacks and controllers, the cooperation
scheme, the plugins and the simulation settings. :func:`load_mission` validates all of it
before anything runs; see ``config/missions/paper.yaml`` for a complete example.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Section, closest, load_yaml, set_dotted, unshared
from ..control.controllers import DynamicController, build_controller
from ..control.cooperation import CooperationScheme, build_cooperation
from ..control.tasks import build_task
from ..control.weights import SCHEMA as WEIGHT
from ..control.weights import JointLimitWeight
from ..exceptions import ConfigError, MissionError, StateError
from ..model.actuators import Fault
from ..model.conventions import matrix_to_quat, normalize_quat, quat_to_pin, rpy_to_quat
from ..model.description import link_primitive
from ..model.payload import load_payload
from ..model.robot import Mismatch, Robot, load_robot
from ..model.water import CurrentModel
from ..schema import Computed, Key, Schema
from ..sim.integrate import METHODS
from ..sim.robot import ObjectSetup, RobotSetup
from ..sim.sensing import Noise
from .health import HEALTH, HealthLimits
from .plugins import load_plugins

SIMULATION = Schema("Simulation", (
    Key("dt", "number", "The fixed step of the control loop and of the integrator; > 0, at most "
        "`duration`.", "s"),
    Key("duration", "number", "Simulated time; > 0.", "s"),
    Key("integrator", "string", "`euler`: explicit Euler, the paper's ODE1; `rk4`: Runge-Kutta-Munthe-Kaas "
        "(fourth order on the manifold), the controller held over the step.", "", "euler", choices=METHODS),
    Key("log_every", "number", "Log one sample every this many steps (an integer >= 1).", "", 10),
    Key("transient", "number", "The initial transient: the summary's figures, the health checks and the "
        "zoomed figures are taken after it (the paper's 'after the initial transient'); >= 0.", "s", 10.0),
    Key("seed", "number", "Seeds every random process of the run (a varying current, measurement "
        "noise): the same seed, the same run. A whole number >= 0; a campaign gives each run its own.",
        "", 0),
))

CURRENT = Schema("Current", (
    Key("velocity", "numbers", "The mean velocity V_mean in NED (not with `speed`).", "m/s",
        Computed("from speed and direction"), size="3"),
    Key("speed", "number", "The mean's horizontal speed, >= 0 (with `direction`; not with `velocity`).",
        "m/s", 0.0),
    Key("direction", "number", "Where the mean flows to, from north towards east (with `speed`).", "rad",
        0.0),
    Key("std", "numbers", "sigma: the stationary standard deviation of the first-order Gauss-Markov "
        "variation around the mean, per NED axis, >= 0 (Fossen 2021, sec. 8.1; 0: constant).", "m/s",
        [0.0, 0.0, 0.0], size="3"),
    Key("time_constant", "number", "T_c = 1/mu of the Gauss-Markov process, > 0.", "s", 60.0),
    Key("sample_time", "number", "T_s: the process is drawn every T_s (exactly discretised) and linear in "
        "between, so that its acceleration, which added mass feels, is bounded: it steps every T_s by "
        "about std sqrt(2 / (T_c T_s)), so T_s is the bandwidth the current has; > 0.", "s", 1.0),
), "`environment.current` as a mapping: a mean and a seeded Gauss-Markov variation "
   "(`simulation.seed`); every robot feels the same current, logged as `current`.")


ENVIRONMENT = Schema("Environment", (
    Key("water_density", "number", "rho of the water every robot is in: their buoyancy, and added mass "
        "and damping derived from rho, are computed with it (a robot description's own "
        "`environment.water_density` is for the robot alone, `uvms info`); > 0.", "kg/m^3", 1025.0),
    Key("current", "any", "The water's velocity in NED: three numbers for a constant current, or a "
        "mapping for a mean with Gauss-Markov variations.", "m/s", [0.0, 0.0, 0.0], size="3",
        schema=CURRENT),
))

PLANT = Schema("Plant mismatch", (
    Key("added_mass", "number", "Scales every link's added mass M_A (and its Coriolis term); > 0.", "", 1.0),
    Key("damping", "number", "Scales the linear, quadratic and cross-flow damping; >= 0.", "", 1.0),
    Key("mass", "number", "Scales every link's mass and rotational inertia (M_RB, C_RB, gravity; not the "
        "joints' armature); > 0.", "", 1.0),
    Key("buoyancy", "number", "Scales every link's buoyancy (displaced volume); >= 0.", "", 1.0),
), "A robot's `plant`: the simulated robot differs from its description by these factors, while "
   "the controllers and the gain checks keep the nominal one (robustness studies).")

NOISE = Schema("Measurement noise", (
    Key("position", "number", "Base position in NED, per axis; >= 0.", "m", 0.0),
    Key("attitude", "number", "Base attitude, per axis of a rotation vector in the base frame; >= 0.", "rad",
        0.0),
    Key("joints", "number", "Joint angles; >= 0.", "rad", 0.0),
    Key("linear_velocity", "number", "v in the base frame, per axis; >= 0.", "m/s", 0.0),
    Key("angular_velocity", "number", "omega in the base frame, per axis; >= 0.", "rad/s", 0.0),
    Key("joint_velocity", "number", "theta_dot; >= 0.", "rad/s", 0.0),
), "A robot's `measurement_noise`: standard deviations of the zero-mean white Gaussian noise on the "
   "state the controllers see (tasks, tracking errors, controller, B(theta) of the allocation, "
   "cooperation), drawn every step, seeded by `simulation.seed`; the plant moves with the true state. "
   "Logged as `<robot>.q_measured`, `<robot>.v_measured`.")

FAULT = Schema("Actuator fault", (
    Key("actuator", "string", "The actuator's name (`uvms info` of the robot lists them: thrusters and "
        "joints)."),
    Key("time", "number", "When the fault occurs, >= 0.", "s"),
    Key("fraction", "number", "The actuator's limit drops to this fraction of the nominal, in [0, 1] "
        "(0: dead).", ""),
), "An entry of a robot's `faults`: from `time` on, the actuator delivers at most `fraction` of its "
   "limit (what the allocation saturates at).")


INITIAL = Schema("Initial state", (
    Key("rpy", "numbers", "The base attitude, roll, pitch, yaw (ZYX) in NED (not with `quaternion`).",
        "rad", [0.0, 0.0, 0.0], size="3"),
    Key("quaternion", "numbers", "The base attitude [eta, eps1, eps2, eps3], scalar first "
        "(normalised; not with `rpy`).", "", Computed("from rpy"), size="4"),
    Key("joints", "numbers", "The joint angles, within the limits.", "rad", Computed("0 for every joint"),
        size="n"),
    Key("base_position", "numbers", "The base origin in NED (not with `end_effector_position`).", "m",
        [0.0, 0.0, 0.0], size="3"),
    Key("end_effector_position", "numbers", "Where the end effector starts, in NED: the base is placed "
        "so that it is there, given the attitude and joints (not with `base_position`).", "m",
        Computed("from base_position"), size="3"),
    Key("velocity", "numbers", "zeta(0) = [v, omega, theta_dot], v and omega in the base frame.",
        "m/s, rad/s", Computed("0"), size="6 + n"),
), "A robot's `initial` state.")

OBJECT_INITIAL = Schema("Object initial pose", (
    Key("position", "numbers", "The object frame's origin in NED.", "m", [0.0, 0.0, 0.0], size="3"),
    Key("rpy", "numbers", "Its attitude, roll, pitch, yaw (ZYX) in NED (not with `quaternion`).", "rad",
        [0.0, 0.0, 0.0], size="3"),
    Key("quaternion", "numbers", "Its attitude [eta, eps1, eps2, eps3], scalar first (not with `rpy`).", "",
        Computed("from rpy"), size="4"),
), "The object's `initial` pose (it starts at rest, held).")

OBJECT = Schema("Object", (
    Key("path", "string", "The object's directory (robot.yaml + URDF: one rigid body with its grasp "
        "frames, no actuators; docs/transport.md), relative to the mission file."),
    Key("initial", "mapping", "The initial pose.", "", Computed("at the origin, level"),
        schema=OBJECT_INITIAL),
    Key("grasps", "mapping", "Robot name -> the object's link (URDF) whose frame that robot's end "
        "effector holds rigidly from t = 0; at least one. The base pose of a robot that holds the "
        "object follows from its grasp and its initial joints."),
    Key("stabilisation_time", "number", "T_c of the constraint stabilisation (the relative velocity "
        "of a grasp after a step is -violation / T_c); > 4 dt.", "s", Computed("10 dt")),
), "The `object` robots carry (closed-chain dynamics, docs/transport.md).")

ROBOT = Schema("Robot", (
    Key("path", "string", "The robot's directory (robot.yaml + URDF), relative to the mission file "
        "(docs/vehicles.md)."),
    Key("initial", "mapping", "The initial state.", "",
        Computed("at the origin, level, joints at 0, at rest"), schema=INITIAL),
    Key("tasks", "list", "The task-priority stack (eq. 10-13, 25): a list of priority levels, highest "
        "first, each a non-empty list of task entries (a mapping with a `type`, see the task types).",
        registry="task", items="list"),
    Key("weight", "mapping", "W of the weighted pseudoinverse (eq. 25).", "", Computed("none (W = I)"),
        schema=WEIGHT),
    Key("controller", "mapping", "The dynamic controller (a mapping with a `type`, see the controller "
        "types).", registry="controller"),
    Key("plant", "mapping", "Plant-model mismatch.", "", Computed("the nominal plant"), schema=PLANT),
    Key("faults", "list", "Actuator faults.", "", Computed("none"), schema=FAULT),
    Key("measurement_noise", "mapping", "Noise on the state the controllers see.", "", Computed("none"),
        schema=NOISE),
), "An entry of `robots`.")

MISSION = Schema("Mission", (
    Key("name", "string", "Names the mission in the summary and the figures (the results folder is "
        "results/<file name without .yaml>, or `--out`).", "", Computed("the file name without .yaml")),
    Key("description", "any", "Free text.", "", ""),
    Key("plugins", "list", "Python files (relative to the mission file) or module names imported before "
        "the rest is read: they register task, controller and cooperation types (docs/extending.md).",
        "", Computed("none"), items="string"),
    Key("simulation", "mapping", "Step, duration, integrator and logging.", schema=SIMULATION),
    Key("environment", "mapping", "The water.", "", Computed("the defaults of its keys"),
        schema=ENVIRONMENT),
    Key("robots", "mapping", "The robots by name (at least one); each name prefixes its log keys.",
        schema=Schema("Robots", (Key("<robot name>", "mapping", "One robot.", schema=ROBOT),))),
    Key("object", "mapping", "A rigid object held by robots (closed chain).", "", Computed("none"),
        schema=OBJECT),
    Key("cooperation", "mapping", "A cooperation scheme over some of the robots (a mapping with a "
        "`type`, see the cooperation types).", "", Computed("none: every robot on its own"),
        registry="cooperation"),
    Key("health", "mapping", "The limits of the health verdict.", "", Computed("the defaults of its keys"),
        schema=HEALTH),
    Key("x-*", "any", "Ignored by uvms: room for YAML anchors (`x-agsta: &agsta ...`) and notes.", "",
        Computed("none")),
), "The top level of a mission file.")


@dataclass
class Mission:
    name: str
    file: Path
    data: dict  # the resolved YAML (anchors expanded, robot paths absolute)
    dt: float
    duration: float
    integrator: str
    log_every: int
    current: CurrentModel
    robots: dict[str, RobotSetup]
    schemes: list[CooperationScheme] = field(default_factory=list)
    plugins: list[str] = field(default_factory=list)
    seed: int = 0
    transient: float = 10.0
    health: HealthLimits = field(default_factory=lambda: HealthLimits())
    object: ObjectSetup | None = None
    # what the load resolved between two settings that disagree, one line each (printed as warnings)
    warnings: list[str] = field(default_factory=list)


def _held_state(s: Section, robot: Robot,
                pose: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The state of a robot whose end effector holds the object: at rest, its joints from
    ``initial.joints``, its base placed so that the end effector has the pose (R, p) in NED."""
    for key in ("rpy", "quaternion", "base_position", "end_effector_position", "velocity"):
        if key in s.data or f"{key}_deg" in s.data:
            raise s.fail(key, "the base pose of a robot that holds the object follows from its grasp "
                         "(object.grasps), and it starts at rest: give only 'joints'")
    q = _joints(s, robot)
    R_be, p_be = robot.end_effector_pose(q)[1], robot.end_effector_pose(q)[0]
    R_t, p_t = pose
    R_b = R_t @ R_be.T
    q[3:7] = quat_to_pin(matrix_to_quat(R_b))
    q[:3] = p_t - R_b @ p_be
    s.finish()
    return q, np.zeros(robot.nv)


def _joints(s: Section, robot: Robot) -> np.ndarray:
    """The neutral configuration with ``joints`` (within the limits)."""
    joints = s.vector("joints", robot.n_joints, [0.0] * robot.n_joints)
    bad = (joints < robot.joint_lower) | (joints > robot.joint_upper)
    if np.any(bad):
        raise s.fail("joints", f"initial joint angles outside the limits of {robot.name} for "
                     f"{[robot.joint_names[i] for i in np.flatnonzero(bad)]}")
    q = robot.neutral()
    q[7:] = joints
    return q


def _attitude(s: Section) -> np.ndarray:
    """The scalar-first attitude of an ``initial`` section: ``rpy`` / ``rpy_deg`` or
    ``quaternion`` (normalised), level by default."""
    if "quaternion" in s and "rpy" in s:
        raise s.fail("quaternion", "give the attitude either as 'rpy' / 'rpy_deg' or as 'quaternion', "
                     "not both")
    if "quaternion" in s:
        q_raw = s.vector("quaternion", 4)
        try:
            quat = normalize_quat(q_raw)
        except StateError:
            raise s.fail("quaternion", f"a zero quaternion is not an attitude ({q_raw.tolist()})") from None
    else:
        quat = rpy_to_quat(s.vector("rpy", 3, [0.0, 0.0, 0.0]))
    return quat


def _initial_state(sec: Section, robot: Robot, held: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    s = sec.section("initial", {})
    if held is not None:
        return _held_state(s, robot, held)
    quat = _attitude(s)
    q = _joints(s, robot)
    q[3:7] = quat_to_pin(quat)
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


def _current(env: Section) -> CurrentModel:
    if not isinstance(env.data.get("current", []), dict):
        return CurrentModel(tuple(env.vector("current", 3, [0.0, 0.0, 0.0])))
    s = env.section("current")
    if "velocity" in s and ("speed" in s or "direction" in s):
        raise s.fail("velocity", "give the mean either as 'velocity' or as 'speed' and 'direction', not both")
    if "velocity" in s:
        mean = s.vector("velocity", 3)
    else:
        speed = s.number("speed", 0.0, min=0.0)
        heading = s.number("direction", 0.0)
        mean = np.array([speed * np.cos(heading), speed * np.sin(heading), 0.0])
    std = s.vector("std", 3, [0.0, 0.0, 0.0], min=0.0)
    model = CurrentModel(tuple(mean), tuple(std), s.number("time_constant", 60.0, min=0.0, strict_min=True),
                         s.number("sample_time", 1.0, min=0.0, strict_min=True))
    s.finish()
    return model


def _mismatch(sec: Section) -> Mismatch:
    if "plant" not in sec:
        return Mismatch()
    s = sec.section("plant")
    m = Mismatch(s.number("added_mass", 1.0, min=0.0, strict_min=True), s.number("damping", 1.0, min=0.0),
                 s.number("mass", 1.0, min=0.0, strict_min=True), s.number("buoyancy", 1.0, min=0.0))
    s.finish()
    return m


def _noise(sec: Section) -> Noise:
    if "measurement_noise" not in sec:
        return Noise()
    s = sec.section("measurement_noise")
    noise = Noise(**{k: s.number(k, 0.0, min=0.0) for k in Noise.__dataclass_fields__})
    s.finish()
    return noise


def _faults(sec: Section, robot: Robot) -> list[Fault]:
    faults = []
    for s in sec.items("faults", []):
        name = s.string("actuator", choices=robot.actuator_names)
        faults.append(Fault(robot.actuator_names.index(name), s.number("time", min=0.0),
                            s.number("fraction", min=0.0, max=1.0)))
        s.finish()
    return faults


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


def _object(top: Section, mission_dir: Path, rho: float, dt: float) -> ObjectSetup | None:
    """The mission's carried object, or None."""
    if "object" not in top:
        return None
    sec = top.section("object")
    path = (mission_dir / sec.string("path")).resolve()
    try:
        payload = load_payload(path, water_density=rho)
    except ConfigError as exc:
        if not path.exists():
            raise sec.fail("path", f"object directory '{path}' does not exist") from None
        raise exc
    s = sec.section("initial", {})
    quat = _attitude(s)
    q0 = payload.configuration(s.vector("position", 3, [0.0, 0.0, 0.0]), quat)
    s.finish()
    gs = sec.section("grasps")
    if not gs.keys():
        raise gs.fail("", "expected at least one 'robot: link' entry")
    grasps, frames = {}, {}
    for robot in gs.keys():
        link = gs.string(str(robot))
        try:
            frames[str(robot)] = payload.frame(link)
        except KeyError:
            raise gs.fail(str(robot), f"link '{link}' is not a link of the object's URDF"
                          f"{closest(link, payload.links())}; its links: {payload.links()}") from None
        for other, (_, p_other) in list(frames.items())[:-1]:
            if np.linalg.norm(frames[str(robot)][1] - p_other) < 1e-6:  # one point cannot be held twice
                raise gs.fail(str(robot), f"link '{link}' is at the same point of the object as the grasp of "
                              f"'{other}' ({grasps[other]}): each robot holds its own point")
        grasps[str(robot)] = link
    gs.finish(extra_valid=gs.keys())
    T_c = sec.number("stabilisation_time", min=0.0, strict_min=True) if "stabilisation_time" in sec else None
    sec.finish()
    carried = ObjectSetup(payload, q0, grasps, frames, T_c)
    carried.time_constant(dt, sec.file)
    return carried


def _robot_setup(sec: Section, name: str, mission_dir: Path, rho: float,
                 held: tuple | None = None, checks: bool = True) -> tuple[RobotSetup, str]:
    raw_path = sec.string("path")
    path = (mission_dir / raw_path).resolve()
    try:
        # the mission's water, not the description's
        robot = load_robot(path, water_density=rho, checks=checks)
    except ConfigError as exc:
        if not path.exists():
            raise sec.fail("path", f"robot directory '{path}' does not exist") from None
        raise exc
    if "ee_orientation" in sec.data:  # the key of uvms 0.1, not in the schema
        raise sec.fail("ee_orientation", "the end-effector attitude reference is now the 'orientation' "
                       "section of the end_effector_configuration task (same keys)")
    q0, v0 = _initial_state(sec, robot, held)
    levels = _levels(sec, robot, q0, v0)
    weight = JointLimitWeight.from_yaml(sec.section("weight"), robot) if "weight" in sec \
        else JointLimitWeight.none(robot)
    controller = build_controller(sec.section("controller"), robot)
    mismatch, faults, noise = _mismatch(sec), _faults(sec, robot), _noise(sec)
    if not controller.compiled and type(controller).control is DynamicController.control:
        raise sec.fail("controller.type", f"controller type '{controller.type_name}' has neither a compiled "
                       "state nor a control(signals, dt) method (docs/extending.md)")
    sec.finish()
    return RobotSetup(name, robot, q0, v0, levels, weight, controller, mismatch, faults, noise), str(path)


def load_mission(path: str | Path, overrides: Mapping[str, Any] | None = None,
                 checks: bool = True) -> Mission:
    """Read and validate a mission YAML (see ``config/missions/paper.yaml``).

    Args:
        path: the mission file.
        overrides: dotted key -> value (``robots.phoenix.controller.beta: 60``), set in the file's
            data before it is read (``uvms run --set``, campaigns); a misspelt key is then an
            unknown key of the mission, named with its dotted path.
        checks: the robots' checks of M(theta) and B(theta) (:class:`~uvms.model.robot.Robot`);
            only the first run's compile helper, whose parent makes them, leaves them out.
    """
    path = Path(path)
    data = load_yaml(path, MissionError)
    if overrides:
        data = unshared(data)
        for key, value in overrides.items():
            try:
                set_dotted(data, key, value)
            except ValueError as exc:
                raise MissionError(path, str(key), f"cannot set this key: {exc}") from None
    return mission_from_data(data, path, checks)


def mission_from_data(data: dict, path: Path, checks: bool = True) -> Mission:
    """A mission from its YAML data, validated as :func:`load_mission` does; ``path`` names it in
    messages and anchors its relative paths (``Mission.data`` of an earlier load, whose paths are
    absolute, gives the same mission); ``checks``: see :func:`load_mission`."""
    top = Section(data, path, "", MissionError, MISSION)
    plugins = load_plugins(top)
    name = top.string("name", path.stem)
    top.raw("description", "")
    sim = top.section("simulation")
    dt = sim.number("dt", min=0.0, strict_min=True)
    duration = sim.number("duration", min=0.0, strict_min=True)
    integrator = sim.string("integrator", "euler", choices=METHODS)
    log_every = sim.number("log_every", 10, min=1)
    if log_every != int(log_every):
        raise sim.fail("log_every", f"expected a whole number of steps, found {log_every}")
    log_every = int(log_every)
    transient = sim.number("transient", 10.0, min=0.0)
    seed = sim.number("seed", 0, min=0)
    if seed != int(seed):
        raise sim.fail("seed", f"expected a whole number, found {seed}")
    sim.finish()
    if dt > duration:
        raise top.fail("simulation.dt", f"dt = {dt} s exceeds the duration {duration} s")

    env = top.section("environment", {})
    rho = env.number("water_density", 1025.0, min=0.0, strict_min=True)
    current = _current(env)
    env.finish()

    carried = _object(top, path.parent, rho, dt)
    rsec = top.section("robots")
    if not rsec.keys():
        raise rsec.fail("", "expected at least one robot")
    robots, resolved_paths = {}, {}
    if "object" in rsec.keys():
        raise rsec.fail("object", "'object' names the carried object (its log keys object.*): give the "
                        "robot another name")
    for rname in rsec.keys():
        held = carried.end_effector_pose(str(rname)) if carried and str(rname) in carried.grasps else None
        setup, rpath = _robot_setup(rsec.section(str(rname)), str(rname), path.parent, rho, held, checks)
        robots[str(rname)] = setup
        resolved_paths[str(rname)] = rpath
    rsec.finish(extra_valid=rsec.keys())
    if carried is not None:
        _check_carried(top, carried, robots, integrator)

    health = HealthLimits.from_yaml(top)
    schemes = []
    if "cooperation" in top:
        tasks = {n: s.cooperative_task for n, s in robots.items()}
        schemes.append(build_cooperation(top.section("cooperation"), tasks, carried))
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
    if carried is not None:
        resolved["object"] = dict(data["object"], path=str(carried.payload.description.yaml_path.parent))
    described = [(f"robots.{n}", s.robot.description) for n, s in robots.items()]
    if carried is not None:
        described.append(("object", carried.payload.description))
    warnings = [w for key, desc in described if (w := density_note(path, key, desc, rho))]
    if carried is not None:
        warnings += grasp_notes(path, carried)
    return Mission(name, path, resolved, dt, duration, integrator, log_every, current, robots, schemes,
                   plugins, int(seed), transient, health, carried, warnings)


def density_note(path: Path, key: str, desc, rho: float) -> str | None:
    """A description whose robot.yaml states a water density other than the mission's: a line
    naming both (the mission's wins: the robot is in the mission's water)."""
    own = desc.environment.stated_water_density
    if own is None or own == rho:
        return None
    return (f"{path}: {key}: {desc.yaml_path} states environment.water_density = {own:g} kg/m^3, the "
            f"mission's environment.water_density is {rho:g} kg/m^3: the mission's is used (buoyancy, "
            "added mass and damping)")


GRASP_TOLERANCE = (0.05, 0.1)  # [m] and share of the object's largest dimension: a grasp this far out warns


def grasp_notes(path: Path, carried: ObjectSetup) -> list[str]:
    """A grasp frame outside the object's geometry (its links' URDF primitives) by more than
    :data:`GRASP_TOLERANCE`: a line naming the distance and the object's size (a typo in the
    frame's origin, most likely: the robot would hold the object at a point in the water)."""
    payload = carried.payload
    solids = []
    for link in payload.links():
        prim = link_primitive(payload.description.urdf, link)
        if prim is not None:
            solids.append((prim, *payload.frame(link)))
    if not solids:
        return []
    size = max(prim.extent for prim, _, _ in solids)
    limit = max(GRASP_TOLERANCE[0], GRASP_TOLERANCE[1] * size)
    out = []
    for robot, link in carried.grasps.items():
        p = carried.frames[robot][1]
        d = min(prim.distance(R.T @ (p - p_l)) for prim, R, p_l in solids)
        if d > limit:
            out.append(f"{path}: object.grasps.{robot}: the frame of link '{link}' is {d:.3g} m outside the "
                       f"object's geometry (its largest dimension {size:.3g} m; more than {limit:.3g} m "
                       "warns): the robot holds the object at a point in the water")
    return out


def steps_note(mission: Mission, n: int) -> str | None:
    """A duration that is not a whole number ``n`` of steps (the run's,
    :attr:`uvms.sim.simulation.Simulation.n_steps`): a line naming both and where the run ends."""
    if abs(n * mission.dt - mission.duration) <= 1e-9 * mission.duration:
        return None
    return (f"{mission.file}: simulation.duration = {mission.duration:g} s is not a whole number of steps "
            f"of dt = {mission.dt:g} s: the run makes {n} steps and ends at t = {n * mission.dt:.6g} s")


def _check_carried(top: Section, carried: ObjectSetup, robots: dict, integrator: str) -> None:
    """Every grasp names a robot; the closed chain runs with the Euler step."""
    for r in carried.grasps:
        if r not in robots:
            raise top.fail(f"object.grasps.{r}", f"'{r}' is not a robot of the mission{closest(r, robots)}; "
                           f"robots: {sorted(robots)}")
    if integrator != "euler":
        raise top.fail("simulation.integrator", "a mission with an object runs the closed chain with the "
                       "'euler' step only (rk4 would need the constrained accelerations at every stage)")
