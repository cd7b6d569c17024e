"""Shared fixtures of the physics tests.

* ``phoenix``, ``eelume``, ``box_rov`` (robots/examples/box_rov_so100): the shipped robots, loaded
  once per session; a missing one is an error of every test that uses it, never a skip;
* ``robot``: parametrized over all of them;
* ``gravity_free(name, damping=...)``: the same robot re-described with ``environment: {gravity: 0}``
  (so no weight and no buoyancy) and, on request, without any damping: the conservative system of
  the energy tests. The URDF is the original one; only a temporary robot.yaml is written;
* ``random_configuration`` / ``random_velocity``: random states on the configuration manifold,
  joints inside their limits;
* ``write_robot``: a small robot directory (URDF + robot.yaml) in ``tmp_path``, plus ``urdf_link``
  and ``urdf_joint`` to write the URDF text.
"""

from __future__ import annotations

import copy
import zlib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from uvms import load_robot
from uvms.model.robot import Robot

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "robots"
BOX_ROV = ROBOTS / "examples" / "box_rov_so100"
ROBOT_NAMES = ("phoenix", "eelume", "box_rov_so100")


ROBOT_DIRS = {"phoenix": ROBOTS / "phoenix", "eelume": ROBOTS / "eelume", "box_rov_so100": BOX_ROV}


def _robot_dir(name: str) -> Path:
    """A shipped robot's directory; it must hold a robot.yaml (the robot ships with uvms)."""
    path = ROBOT_DIRS[name]
    assert (path / "robot.yaml").is_file(), f"shipped robot missing: {path.relative_to(ROOT)}/robot.yaml"
    return path


# -- the shipped robots -------------------------------------------------------------------------
@pytest.fixture(scope="session")
def phoenix() -> Robot:
    return load_robot(_robot_dir("phoenix"))


@pytest.fixture(scope="session")
def eelume() -> Robot:
    return load_robot(_robot_dir("eelume"))


@pytest.fixture(scope="session")
def box_rov() -> Robot:
    return load_robot(_robot_dir("box_rov_so100"))


_FIXTURE = {"phoenix": "phoenix", "eelume": "eelume", "box_rov_so100": "box_rov"}


@pytest.fixture(params=ROBOT_NAMES)
def robot(request) -> Robot:
    """Every shipped robot in turn."""
    return request.getfixturevalue(_FIXTURE[request.param])


# -- gravity-free (and optionally damping-free) copies -----------------------------------------
@pytest.fixture(scope="session")
def gravity_free(tmp_path_factory):
    """``gravity_free(name, damping=True)``: the robot with gravity 0 (hence no buoyancy either).

    A temporary robot.yaml holds the original data with ``environment.gravity: 0`` and, for
    ``damping=False``, every link's ``damping`` section removed; it points at the original URDF.
    """
    cache: dict[tuple[str, bool], Robot] = {}

    def make(name: str, damping: bool = True) -> Robot:
        key = (name, damping)
        if key not in cache:
            src = _robot_dir(name) / "robot.yaml"
            data = copy.deepcopy(yaml.safe_load(src.read_text()))  # resolves YAML anchors/merges
            data["urdf"] = str((src.parent / data["urdf"]).resolve())
            data.setdefault("environment", {})["gravity"] = 0.0
            if not damping:
                for link in (data.get("links") or {}).values():
                    link.pop("damping", None)
            d = tmp_path_factory.mktemp(f"{name}_g0_{'damped' if damping else 'conservative'}")
            (d / "robot.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
            cache[key] = load_robot(d)
        return cache[key]

    return make


# -- random states ------------------------------------------------------------------------------
def random_joint_angles(robot: Robot, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
    """Joint values drawn uniformly inside [lower, upper], ``margin`` (fraction) away from the ends."""
    lo, hi = robot.joint_lower.copy(), robot.joint_upper.copy()
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    span = hi - lo
    return rng.uniform(lo + margin * span, hi - margin * span)


def random_configuration(robot: Robot, rng: np.random.Generator, position_scale: float = 2.0,
                         rotation_scale: float = np.pi) -> np.ndarray:
    """``pin.integrate(model, neutral, random_v)`` with the joints landing inside their limits.

    Every joint is 1-DOF (uvms rejects others), so the joint part of the tangent step is simply the
    wanted angle minus the neutral one.
    """
    q0 = robot.neutral()
    dv = np.zeros(robot.nv)
    dv[:3] = rng.normal(scale=position_scale, size=3)
    dv[3:6] = rng.uniform(-rotation_scale, rotation_scale, size=3) / np.sqrt(3.0)
    dv[6:] = random_joint_angles(robot, rng) - q0[7:]
    q = pin.integrate(robot.model, q0, dv)
    assert np.all(q[7:] >= robot.joint_lower) and np.all(q[7:] <= robot.joint_upper)
    return q


def random_velocity(robot: Robot, rng: np.random.Generator, linear: float = 0.5, angular: float = 0.3,
                    joints: float = 0.5) -> np.ndarray:
    """zeta = [v_body, omega_body, theta_dot] with the given component scales [m/s, rad/s]."""
    return np.concatenate((rng.normal(scale=linear, size=3), rng.normal(scale=angular, size=3),
                           rng.normal(scale=joints, size=robot.n_joints)))


@pytest.fixture
def rng(request) -> np.random.Generator:
    """A generator seeded from the test's name: reproducible, different per test."""
    return np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))


# -- small temporary robots ---------------------------------------------------------------------
def _xyz(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def urdf_link(name: str, mass: float | None = 1.0, com=(0.0, 0.0, 0.0), inertia=(0.1, 0.1, 0.1),
              com_rpy=(0.0, 0.0, 0.0), off_diagonal=(0.0, 0.0, 0.0), geometry: str = "") -> str:
    """A URDF <link>; ``mass=None`` gives a link without <inertial>; ``geometry`` is put both as
    visual and collision (e.g. ``'<cylinder radius="0.1" length="1"/>'``)."""
    parts = [f'<link name="{name}">']
    if mass is not None:
        ixx, iyy, izz = inertia
        ixy, ixz, iyz = off_diagonal
        parts.append(f'<inertial><origin xyz="{_xyz(com)}" rpy="{_xyz(com_rpy)}"/><mass value="{mass}"/>'
                     f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>'
                     "</inertial>")
    if geometry:
        parts.append(f"<visual><geometry>{geometry}</geometry></visual>")
        parts.append(f"<collision><geometry>{geometry}</geometry></collision>")
    parts.append("</link>")
    return "".join(parts)


def urdf_joint(name: str, parent: str, child: str, kind: str = "revolute", xyz=(0.0, 0.0, 0.0),
               rpy=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0), lower: float = -2.0, upper: float = 2.0,
               effort: float = 10.0) -> str:
    s = (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
         f'<origin xyz="{_xyz(xyz)}" rpy="{_xyz(rpy)}"/>')
    if kind != "fixed":
        s += (f'<axis xyz="{_xyz(axis)}"/>'
              f'<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="1.0"/>')
    return s + "</joint>"


def urdf_robot(name: str, *elements: str) -> str:
    return '<?xml version="1.0"?>\n<robot name="' + name + '">\n' + "\n".join(elements) + "\n</robot>\n"


FULL_BASE_ACTUATION = {"max_force": [1.0, 1.0, 1.0], "max_moment": [1.0, 1.0, 1.0]}


@pytest.fixture
def write_robot(tmp_path):
    """``write_robot(urdf_text, yaml_data, name='robot')`` -> the new robot directory.

    ``yaml_data`` is a mapping (dumped as YAML, ``urdf`` defaulting to ``robot.urdf``) or raw text
    (written verbatim, to test broken files). ``urdf_text=None`` writes no URDF.
    """

    def write(urdf_text: str | None, yaml_data: dict | str, name: str = "robot") -> Path:
        d = tmp_path / name
        d.mkdir(parents=True, exist_ok=True)
        if urdf_text is not None:
            (d / "robot.urdf").write_text(urdf_text)
        if isinstance(yaml_data, str):
            text = yaml_data
        else:
            data = {"name": name, "urdf": "robot.urdf"}
            data.update(yaml_data)
            text = yaml.safe_dump(data, sort_keys=False)
        (d / "robot.yaml").write_text(text)
        return d

    return write
