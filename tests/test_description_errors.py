"""Bad robot descriptions fail early, with their specific exception and a one-line message.

Every error a user can cause through a file must name the file and the offending key (dotted
path) and say what was expected, in one line; the CLI prints that line as ``uvms: error: ...``
and exits with status 2, without a traceback.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from conftest import FULL_BASE_ACTUATION, ROOT, urdf_joint, urdf_link, urdf_robot

from uvms import load_robot
from uvms.app.cli import main
from uvms.exceptions import (
    ConfigError,
    RobotDescriptionError,
    StateError,
    ThrusterLayoutError,
    UrdfError,
    UvmsError,
)

BOX = '<box size="0.6 0.4 0.3"/>'
GOOD_URDF = urdf_robot(
    "good",
    urdf_link("base", 10.0, inertia=(0.2, 0.4, 0.4), geometry=BOX),
    urdf_joint("arm_joint", "base", "arm", xyz=(0.3, 0.0, 0.15), axis=(0, 1, 0)),
    urdf_link("arm", 1.0, com=(0, 0, 0.2), inertia=(0.01, 0.01, 0.001),
              geometry='<cylinder radius="0.03" length="0.4"/>'),
)
GOOD_YAML = {
    "base_link": "base",
    "end_effector": "arm",
    "links": {
        "base": {"volume": 0.0098, "added_mass": {"matrix": np.diag([1.0, 2, 3, 0.1, 0.2, 0.3]).tolist()}},
        "arm": {"volume": "geometry", "added_mass": "slender_cylinder",
                "damping": {"cross_flow": {"cd": 1.0, "strips": 4}, "axial": {"cd": 0.2}}},
    },
    "base_actuation": FULL_BASE_ACTUATION,
}


def _yaml(**changes) -> dict:
    data = copy.deepcopy(GOOD_YAML)
    data.update(changes)
    return data


def _with_link(link: str, **fields) -> dict:
    data = copy.deepcopy(GOOD_YAML)
    data["links"][link] = {**data["links"][link], **fields}
    return data


def _raises(exc_type: type[Exception], path: Path, *substrings: str) -> str:
    """load_robot(path) raises exactly ``exc_type``; its one-line message holds every substring."""
    with pytest.raises(UvmsError) as info:
        load_robot(path)
    assert type(info.value) is exc_type, f"expected {exc_type.__name__}, got {info.value!r}"
    msg = str(info.value)
    assert "\n" not in msg, f"message is not one line: {msg!r}"
    for s in substrings:
        assert s in msg, f"{s!r} not in {msg!r}"
    return msg


def test_good_description_loads(write_robot):
    """The reference robot of this module is valid: every failure below is due to its one change."""
    robot = load_robot(write_robot(GOOD_URDF, GOOD_YAML))
    assert robot.nv == 7 and robot.n_actuators == 7
    assert [lh.link for lh in robot.description.links] == ["base", "arm"]


# -- URDF ---------------------------------------------------------------------------------------
def test_urdf_missing(write_robot):
    d = write_robot(None, _yaml(urdf="nowhere.urdf"))
    _raises(UrdfError, d, str(d / "robot.yaml"), ": urdf:", "nowhere.urdf", "does not exist")


@pytest.mark.parametrize("text", [GOOD_URDF[:-30],  # truncated file
                                  GOOD_URDF.replace("</link>", "", 1),  # unclosed element
                                  "not xml at all <"])
def test_urdf_malformed(write_robot, text):
    """Broken XML is rejected as such (yourdfpy alone would silently 'recover' part of the file)."""
    d = write_robot(text, GOOD_YAML)
    _raises(UrdfError, d, str((d / "robot.urdf").resolve()), "malformed URDF")


def test_urdf_negative_mass(write_robot):
    d = write_robot(GOOD_URDF.replace('<mass value="1.0"/>', '<mass value="-1.0"/>'), GOOD_YAML)
    _raises(UrdfError, d, str((d / "robot.urdf").resolve()), "link 'arm'.inertial.mass", ">= 0", "-1.0")


def test_urdf_joint_without_effort(write_robot):
    """An actuated joint needs a positive effort limit (the joint torque limit of B)."""
    d = write_robot(GOOD_URDF.replace('effort="10.0"', 'effort="0"'), GOOD_YAML)
    _raises(UrdfError, d, "robot.urdf", "effort", "arm_joint")


def test_urdf_continuous_joint_rejected(write_robot):
    """A continuous joint has nq = 2 (cos, sin) for nv = 1: q[7:] would no longer hold one angle per
    joint, so uvms must refuse it like any other unsupported joint type."""
    urdf = GOOD_URDF.replace('type="revolute"', 'type="continuous"')
    d = write_robot(urdf, GOOD_YAML)
    _raises(UrdfError, d, "robot.urdf", "joint 'arm_joint'", "only revolute and prismatic")


# -- robot.yaml: keys and names -----------------------------------------------------------------
def test_unknown_link_key_suggests_closest(write_robot):
    data = copy.deepcopy(GOOD_YAML)
    data["links"]["base"]["volum"] = data["links"]["base"].pop("volume")
    d = write_robot(GOOD_URDF, data)
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.base.volum", "unknown key",
            "did you mean 'volume'")


def test_unknown_top_level_key_suggests_closest(write_robot):
    data = copy.deepcopy(GOOD_YAML)
    data["thruster"] = []
    d = write_robot(GOOD_URDF, data)
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "thruster", "unknown key",
            "did you mean 'thrusters'")


def test_link_not_in_urdf_lists_valid_names(write_robot):
    data = copy.deepcopy(GOOD_YAML)
    data["links"]["forearm"] = {"volume": 0.001}
    d = write_robot(GOOD_URDF, data)
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.forearm", "not in the URDF",
            "valid links: ['arm', 'base']")


def test_end_effector_not_in_urdf(write_robot):
    d = write_robot(GOOD_URDF, _yaml(end_effector="gripper"))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "end_effector", "'gripper'", "arm")


def test_base_link_must_be_root(write_robot):
    d = write_robot(GOOD_URDF, _yaml(base_link="arm"))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "base_link", "root link")


# -- thrusters ----------------------------------------------------------------------------------
def _thruster(**fields) -> dict:
    t = {"name": "t0", "link": "base", "position": [0.0, 0.0, 0.0], "axis": [1.0, 0.0, 0.0],
         "max_force": 10.0}
    t.update(fields)
    return t


def test_thruster_on_unknown_link(write_robot):
    d = write_robot(GOOD_URDF, _yaml(thrusters=[_thruster(link="bsae")]))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "thrusters[0].link", "'bsae'",
            "did you mean 'base'", "valid links")


def test_thruster_with_zero_axis(write_robot):
    d = write_robot(GOOD_URDF, _yaml(thrusters=[_thruster(axis=[0.0, 0.0, 0.0])]))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "thrusters[0].axis", "non-zero")


def test_rank_deficient_thruster_layout(write_robot):
    """Five thrusters on a single body, none giving a roll moment: rank 5 of 6, roll uncontrolled.

    B columns [a; p x a]: surge pair at y = -+0.2 (X, N), heave pair at x = +-0.3 (Z, M), and a sway
    thruster at the origin (Y). No column has a K component.
    """
    urdf = urdf_robot("body", urdf_link("base", 10.0, geometry=BOX))
    th = [_thruster(name="surge_p", position=[0, -0.2, 0], axis=[1, 0, 0]),
          _thruster(name="surge_s", position=[0, 0.2, 0], axis=[1, 0, 0]),
          _thruster(name="heave_f", position=[0.3, 0, 0], axis=[0, 0, 1]),
          _thruster(name="heave_a", position=[-0.3, 0, 0], axis=[0, 0, 1]),
          _thruster(name="sway", position=[0, 0, 0], axis=[0, 1, 0])]
    d = write_robot(urdf, {"base_link": "base", "end_effector": "base", "thrusters": th})
    _raises(ThrusterLayoutError, d, str(d / "robot.yaml"), "thrusters", "rank 5 < 6", "p (roll)")
    # one more thruster, off the centre line and pushing sideways, restores full rank
    th.append(_thruster(name="roll", position=[0, 0, 0.1], axis=[0, 1, 0]))
    d2 = write_robot(urdf, {"base_link": "base", "end_effector": "base", "thrusters": th}, name="ok")
    assert np.linalg.matrix_rank(load_robot(d2).thrust_matrix(load_robot(d2).neutral())) == 6


def test_no_actuation_at_all(write_robot):
    """Without base actuation and thrusters the base is uncontrolled: all six base directions."""
    d = write_robot(GOOD_URDF, {k: v for k, v in GOOD_YAML.items() if k != "base_actuation"})
    msg = _raises(ThrusterLayoutError, d, "thrusters", "rank 1 < 7")
    for dof in ("u (surge)", "v (sway)", "w (heave)", "p (roll)", "q (pitch)", "r (yaw)"):
        assert dof in msg


# -- added mass and damping values --------------------------------------------------------------
def test_added_mass_not_6x6(write_robot):
    d = write_robot(GOOD_URDF, _with_link("base", added_mass={"matrix": np.eye(5).tolist()}))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.base.added_mass.matrix", "6x6",
            "(5, 5)")


def test_added_mass_not_symmetric(write_robot):
    M = np.eye(6)
    M[0, 4] = 0.5
    d = write_robot(GOOD_URDF, _with_link("base", added_mass={"matrix": M.tolist()}))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.base.added_mass.matrix",
            "not symmetric")


def test_added_mass_not_psd(write_robot):
    M = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -0.5])
    d = write_robot(GOOD_URDF, _with_link("base", added_mass={"matrix": M.tolist()}))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.base.added_mass.matrix",
            "not positive semi-definite", "-0.5")


def test_added_mass_symmetric_but_indefinite_off_diagonal(write_robot):
    """Positive diagonal is not enough: [[1, 2], [2, 1]] has the eigenvalue -1."""
    M = np.eye(6)
    M[1, 5] = M[5, 1] = 2.0
    d = write_robot(GOOD_URDF, _with_link("base", added_mass={"matrix": M.tolist()}))
    _raises(RobotDescriptionError, d, "links.base.added_mass.matrix", "not positive semi-definite")


def test_negative_volume(write_robot):
    d = write_robot(GOOD_URDF, _with_link("base", volume=-0.01))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.base.volume", ">= 0", "-0.01")


def test_negative_drag_coefficient(write_robot):
    d = write_robot(GOOD_URDF, _with_link("arm", damping={"cross_flow": {"cd": -1.0}}))
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"), "links.arm.damping.cross_flow.cd", ">= 0")


def test_negative_quadratic_damping(write_robot):
    d = write_robot(GOOD_URDF, _with_link("arm", damping={"quadratic": {"diagonal": [1, 1, -1, 0, 0, 0]}}))
    _raises(RobotDescriptionError, d, "links.arm.damping.quadratic.diagonal", ">= 0")


def test_negative_radius(write_robot):
    data = _with_link("arm", added_mass={"slender_cylinder": {"radius": -0.03, "length": 0.4}})
    d = write_robot(GOOD_URDF, data)
    _raises(RobotDescriptionError, d, str(d / "robot.yaml"),
            "links.arm.added_mass.slender_cylinder.radius", ">= 0", "-0.03")


def test_energy_creating_linear_damping(write_robot):
    D = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])
    d = write_robot(GOOD_URDF, _with_link("arm", damping={"linear": {"matrix": D.tolist()}}))
    _raises(RobotDescriptionError, d, "links.arm.damping.linear", "negative eigenvalue")


# -- states -------------------------------------------------------------------------------------
def test_zero_quaternion_is_a_state_error(eelume):
    with pytest.raises(StateError, match="zero or non-finite quaternion"):
        eelume.configuration(quaternion=[0.0, 0.0, 0.0, 0.0])
    with pytest.raises(StateError):
        eelume.configuration(quaternion=[np.nan, 0.0, 0.0, 1.0])
    # a non-unit quaternion is normalized, not rejected
    q = eelume.configuration(quaternion=[2.0, 0.0, 0.0, 0.0])
    assert np.allclose(q[3:7], [0.0, 0.0, 0.0, 1.0])


def test_wrong_joint_count_is_a_state_error(eelume):
    with pytest.raises(StateError, match="expected 4 joint values"):
        eelume.configuration(joints=[0.0, 0.0])


def test_invalid_configuration_handed_to_the_kinematics_is_a_state_error(eelume):
    """A configuration of the wrong size or with a zero (or NaN) base quaternion is refused by every
    public kinematics function, with a message naming the robot, instead of giving NaN or a
    meaningless pose."""
    zero = eelume.neutral()
    zero[3:7] = 0.0
    nan = eelume.neutral()
    nan[6] = np.nan
    calls = (eelume.end_effector_pose, eelume.end_effector_jacobian, eelume.kinematics)
    for call in calls:
        for q in (zero, nan):
            with pytest.raises(StateError, match="eelume: base quaternion: a zero or non-finite quaternion"):
                call(q)
        with pytest.raises(StateError, match=r"eelume: expected a configuration of size 11, found \(10,\)"):
            call(eelume.neutral()[:10])


def test_error_hierarchy():
    """Callers catching ValueError or ConfigError see the description errors too."""
    for cls in (UrdfError, RobotDescriptionError, ThrusterLayoutError):
        assert issubclass(cls, ConfigError) and issubclass(cls, ValueError)
    assert issubclass(ThrusterLayoutError, RobotDescriptionError)
    assert issubclass(StateError, ValueError) and not issubclass(StateError, ConfigError)


# -- CLI ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["missing_urdf", "unknown_key", "rank_deficient", "no_directory"])
def test_cli_reports_one_line_error(write_robot, tmp_path, capsys, case):
    if case == "missing_urdf":
        bad = write_robot(None, _yaml(urdf="nowhere.urdf"))
    elif case == "unknown_key":
        bad = write_robot(GOOD_URDF, _yaml(environment={"gravty": 9.81}))
    elif case == "rank_deficient":
        bad = write_robot(GOOD_URDF, {k: v for k, v in GOOD_YAML.items() if k != "base_actuation"})
    else:
        bad = tmp_path / "does_not_exist"
    assert main(["info", str(bad)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("uvms: error: ")
    assert str(bad) in lines[0]
    assert "Traceback" not in err


def test_cli_info_eelume(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["info", "robots/eelume"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "robot eelume" in out
    assert "nq = 11, nv = 10 (6 base + 4 joints)" in out
    assert "thrust configuration matrix B: 10 x 10, rank 10" in out


@pytest.mark.parametrize("argv", [
    ["info"], ["info", "robots/eelume", "--mission", "config/missions/paper.yaml"],
    ["info", "robots/eelume", "--dt", "0"], ["info", "robots/eelume", "--beta", "-1"]])
def test_cli_info_bad_arguments_are_one_line(argv, capsys, monkeypatch):
    """Neither or both of a robot and --mission, or a non-positive --dt or --beta: one line, exit 2."""
    monkeypatch.chdir(ROOT)
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and err.startswith("uvms: error: info: ")
