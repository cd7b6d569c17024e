"""Every declared key of every schema, given a value of the wrong shape, is one line naming the file
and the key (issue 34, class 1); a key takes ``_deg`` only where its schema declares it in rad
(class 4).

The sweep walks each shipped file (config/missions, config/campaigns, robots/*/robot.yaml,
objects/*/robot.yaml) along its schemas, as the readers follow them, and picks for every key of
every schema one place to change (where the key is given, if a file gives it). There it
substitutes the shapes the key's declared type excludes: a mapping where a list, a number or a
string is expected, a list where a mapping or a number is, a list of mappings where numbers are,
nested lists, a string where a number is, null, and a list whose entries have another type than
the declared one (a mapping among robot names). The load must raise the ConfigError of the file
(MissionError, CampaignError, RobotDescriptionError) with the key, never another exception, and
never accept the value.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import ROOT

from uvms.app.campaign.spec import CAMPAIGN, load_campaign
from uvms.app.mission import MISSION, mission_from_data
from uvms.app.reference import REGISTRIES, built_in
from uvms.config import load_yaml, unshared
from uvms.exceptions import ConfigError, MissionError
from uvms.model.description import OBJECT_DESCRIPTION, ROBOT_DESCRIPTION, read_description
from uvms.schema import Key, Schema, declared_schema

MISSIONS = sorted((ROOT / "config" / "missions").glob("*.yaml"))
CAMPAIGNS = sorted((ROOT / "config" / "campaigns").glob("*.yaml"))
ROBOTS = sorted(p for p in (ROOT / "robots").rglob("robot.yaml"))
OBJECTS = sorted((ROOT / "objects").glob("*/robot.yaml"))
UVMS = [sys.executable, "-m", "uvms.app.cli"]

# the wrong shapes of each declared type
MAPPING, MAPPINGS, NESTED, STRINGS = {"x": 1.0}, [{"x": 1.0}], [[1.0, 2.0, 3.0]], ["x", "y", "z"]
WRONG: dict[str, list] = {
    "number": [MAPPING, [1.0], MAPPINGS, "x", None, True],
    "numbers": [MAPPING, MAPPINGS, NESTED, STRINGS, "x", None, 1.0],
    "number or numbers": [MAPPING, MAPPINGS, NESTED, STRINGS, "x", None],
    "string": [MAPPING, ["x"], 1.0, None, True],
    "boolean": [MAPPING, [True], "true", 1, None],
    "mapping": [MAPPINGS, ["x"], "x", 1.0, None],
    "matrix": [MAPPING, MAPPINGS, "x", None, 1.0, [1.0] * 6, [["1"] * 6] * 6, [[True] * 6] * 6],
    "list": [MAPPING, "x", 1.0, None],
}
# a list's entries of the wrong shape, by the declared entry type (uvms.schema.Key.entry)
WRONG_ENTRIES: dict[str, list] = {
    "string": [MAPPING, ["x"], 1.0, None],
    "mapping": ["x", [MAPPING], 1.0, None],
    "numbers": [MAPPING, 1.0, STRINGS, None],
    "list": [MAPPING, "x", None],
}
# keys of type "any": what each takes, so what is wrong for it (None: anything is right)
WRONG_ANY: dict[tuple[str, str], list | None] = {
    ("Mission", "description"): None,
    ("Mission", "x-*"): None,
    ("Campaign", "description"): None,
    ("robot.yaml", "description"): None,
    ("Object robot.yaml", "description"): None,
    ("Environment", "current"): ["x", None, True, 1.0, MAPPINGS, NESTED, STRINGS],  # 3 numbers or a mapping
    ("Cooperation operation_point_virtual_lines", "gain_L"): [MAPPING, MAPPINGS, [STRINGS], "x", None],
    ("robot.yaml link", "volume"): [MAPPING, [1.0], "x", None, True],  # a number or 'geometry'
    ("robot.yaml link", "added_mass"): [[1.0], MAPPINGS, 1.0, None, "x"],  # a mapping or a form's name
}


def wrong_shapes(schema: Schema, key: Key, given: Any) -> list:
    """The wrong values of ``key``; for a list, also the list ``given`` (or two entries) with its
    first or its last entry of a wrong shape, so that the length is right."""
    if key.type == "any":
        return list(WRONG_ANY[(schema.title, key.name)] or [])
    out = list(WRONG[key.type])
    if key.type == "list":
        given = given if isinstance(given, list) and len(given) >= 2 else [None, None]
        for entry in WRONG_ENTRIES[key.entry]:
            out += [[entry, *given[1:]], [*given[:-1], entry]]
    return out


# -- the files, walked along their schemas ------------------------------------------------------
def every_option(data: dict) -> None:
    """eelume_alone.yaml with what no shipped mission gives: a Gauss-Markov current, the health
    limits, a plant mismatch, a fault, measurement noise, and scheduled base and joint tasks."""
    data["environment"]["current"] = {"speed": 0.1, "direction": 0.5, "std": [0.01, 0.01, 0.0],
                                      "time_constant": 60.0, "sample_time": 1.0}
    data["health"] = {"ee_position_error": 0.05, "ee_orientation_error": 0.1, "saturated_fraction": 0.1,
                      "allocation_condition": 1000.0}
    eelume = data["robots"]["eelume"]
    eelume["plant"] = {"added_mass": 1.1, "damping": 0.9, "mass": 1.0, "buoyancy": 1.0}
    eelume["faults"] = [{"actuator": "stern", "time": 10.0, "fraction": 0.5}]
    eelume["measurement_noise"] = {"position": 1e-3, "attitude": 1e-4, "joints": 1e-4,
                                   "linear_velocity": 1e-3, "angular_velocity": 1e-4, "joint_velocity": 1e-3}
    model = {"natural_frequency": 0.2, "damping": 1.0}
    eelume["tasks"][1] = [{"type": "base_attitude", "axes": ["pitch"], "gain": 0.3, "reference_model": model,
                           "schedule": [{"t": 0.0, "initial": True}, {"t": 10.0, "target": [0.1]}]}]
    eelume["tasks"].append([{"type": "base_position", "axes": ["down"], "gain": 0.1, "reference_model": model,
                             "schedule": [{"t": 0.0, "initial": True}, {"t": 10.0, "target": [0.5]}]}])
    eelume["tasks"].append([{"type": "joint_posture", "joints": ["joint1"], "gain": 0.1,
                             "reference_model": model,
                             "schedule": [{"t": 0.0, "initial": True}, {"t": 10.0, "target": [0.1]}]}])


# (kind, the file, its schema, a change that makes it the valid file the sweep starts from)
BASES = ([("mission", p, MISSION, None) for p in MISSIONS]
         + [("mission", ROOT / "config/missions/eelume_alone.yaml", MISSION, every_option)]
         + [("campaign", p, CAMPAIGN, None) for p in CAMPAIGNS]
         + [("robot", p, ROBOT_DESCRIPTION, None) for p in ROBOTS]
         + [("object", p, OBJECT_DESCRIPTION, None) for p in OBJECTS])


def document(base: Path, edit) -> dict:
    """The data of a base file, unshared (a YAML alias must not carry a change elsewhere)."""
    data = unshared(load_yaml(base))
    if edit is not None:
        edit(data)
    return data


@dataclass(frozen=True)
class Place:
    """A mapping of a base file that follows ``schema``, at ``path`` (keys and indices)."""

    kind: str  # mission, campaign, robot or object
    base: Path
    edit: Any  # the change of BASES
    path: tuple
    schema: Schema
    data: Any

    @property
    def label(self) -> str:
        return str(self.base.relative_to(ROOT)) + ("+" + self.edit.__name__ if self.edit else "")


def places(kind: str, base: Path, edit, data: dict, schema: Schema, path: tuple = ()) -> list[Place]:
    """``data`` and every mapping nested in it that follows a schema, as the readers take them
    (a registry's entries by their ``type``)."""
    out = [Place(kind, base, edit, path, schema, data)]
    for name, value in data.items():
        key = schema.find(str(name))
        if key is None:
            continue
        here = (*path, name)
        if key.registry:
            entries = ([((*here, i, j), e) for i, level in enumerate(value) for j, e in enumerate(level)]
                       if key.type == "list" else [(here, value)])
            for where, entry in entries:
                sub = declared_schema(REGISTRIES[key.registry][1][entry["type"]])
                out += places(kind, base, edit, entry, sub, where)
        elif key.schema is not None and isinstance(value, dict):
            out += places(kind, base, edit, value, key.schema, here)
        elif key.schema is not None and key.type == "list" and isinstance(value, list):
            for i, entry in enumerate(value):
                out += places(kind, base, edit, entry, key.schema, (*here, i))
    return out


def all_places() -> list[Place]:
    out = []
    for kind, base, schema, edit in BASES:
        out += places(kind, base, edit, document(base, edit), schema)
    return out


def chosen_places() -> dict[tuple[str, str], tuple[Place, str]]:
    """For every (schema, key) some file has: one place and the key's name there, a place that
    gives the key if a file does (a ``<name>`` key: the first name given)."""
    chosen: dict[tuple[str, str], tuple[Place, str, bool]] = {}
    for place in all_places():
        for key in place.schema.keys:
            if key.name.startswith("<"):
                if not place.data:
                    continue
                name, given = str(next(iter(place.data))), True
            else:
                name, given = key.name, key.name in place.data
            ident = (place.schema.title, key.name)
            if ident not in chosen or given and not chosen[ident][2]:
                chosen[ident] = (place, name, given)
    return {ident: (place, name) for ident, (place, name, _) in chosen.items()}


def dotted(path: tuple) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def changed(place: Place, edit) -> dict:
    """The base file's data with ``edit(mapping)`` applied to the mapping at the place."""
    data = document(place.base, place.edit)
    node = data
    for part in place.path:
        node = node[part]
    edit(node)
    return data


def target(place: Place, tmp_path: Path) -> Path:
    """The file a changed copy of ``place.base`` is read from (the one its errors must name): a
    mission's data is read as the file's (its relative paths stay right), a campaign and a
    robot.yaml are written to ``tmp_path``."""
    if place.kind == "mission":
        return place.base
    if place.kind == "campaign":
        return tmp_path / place.base.name
    return tmp_path / place.base.parent.name / "robot.yaml"


def load(place: Place, data: dict, tmp_path: Path) -> None:
    """Load the changed file as uvms does."""
    path = target(place, tmp_path)
    if place.kind == "mission":
        mission_from_data(data, path)
        return
    if place.kind == "campaign" and isinstance(data.get("mission"), str):
        data["mission"] = str((place.base.parent / data["mission"]).resolve())
    if place.kind in ("robot", "object") and isinstance(data.get("urdf"), str):
        data["urdf"] = str(place.base.parent / data["urdf"])
    path.parent.mkdir(exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    if place.kind == "campaign":
        load_campaign(path)
    else:
        read_description(path, payload=place.kind == "object")


def sweep_cases() -> list:
    cases = []
    for _, (place, name) in sorted(chosen_places().items(), key=lambda kv: kv[0]):
        key = place.schema.find(name)
        for i, value in enumerate(wrong_shapes(place.schema, key, place.data.get(name))):
            where = f"{place.label}:{dotted((*place.path, name))}"
            cases.append(pytest.param(place, name, value, id=f"{where}#{i}"))
    return cases


CASES = sweep_cases()


def refused(place: Place, data: dict, tmp_path: Path) -> ConfigError:
    """The ConfigError the load raises; a test failure if it raises another or accepts."""
    try:
        load(place, data, tmp_path)
    except ConfigError as exc:
        return exc
    except Exception as exc:  # noqa: BLE001 - what the sweep is looking for
        pytest.fail(f"{type(exc).__name__} instead of a ConfigError: {exc}")
    pytest.fail("accepted")


@pytest.mark.parametrize("kind, base, schema, edit", BASES, ids=lambda x: getattr(x, "__name__", None))
def test_the_sweep_starts_from_valid_files(tmp_path, kind, base, schema, edit):
    """Each file the sweep changes loads as it is: a refusal in the sweep is the change's."""
    load(Place(kind, base, edit, (), schema, {}), document(base, edit), tmp_path)


@pytest.mark.parametrize("place, name, value", CASES)
def test_a_wrong_shape_is_one_line_naming_the_key(tmp_path, place, name, value):
    data = changed(place, lambda node: node.__setitem__(name, value))
    exc = refused(place, data, tmp_path)
    key = dotted((*place.path, name))
    msg = str(exc)
    assert "\n" not in msg and exc.file == str(target(place, tmp_path)), msg
    # the key itself, or (a key given beside one it excludes) the mapping, quoting the key
    assert exc.key == key or exc.key.startswith((f"{key}.", f"{key}[")) or (
        exc.key == dotted(place.path) and f"'{name}'" in exc.expected and name not in place.data), msg


def test_the_sweep_covers_every_key_of_every_schema():
    """Every schema a mission, a campaign, a robot.yaml or an object's robot.yaml follows (the
    built-in task, controller and cooperation types' included) has each of its keys in the sweep
    with at least one wrong shape, unless the key takes anything; every list key declares the
    type of its entries."""
    seen: list[Schema] = []

    def walk(schema: Schema) -> None:
        if any(s is schema for s in seen):
            return
        seen.append(schema)
        for k in schema.keys:
            if k.schema is not None:
                walk(k.schema)

    for top in (MISSION, CAMPAIGN, ROBOT_DESCRIPTION, OBJECT_DESCRIPTION):
        walk(top)
    for _, registry in REGISTRIES.values():
        for _, cls in built_in(registry):
            walk(declared_schema(cls))
    chosen = chosen_places()
    missing, untyped, swept = [], [], 0
    for schema in seen:
        for key in schema.keys:
            if key.type == "list" and key.entry == "any":
                untyped.append((schema.title, key.name))
            if key.type == "any" and WRONG_ANY[(schema.title, key.name)] is None:
                continue
            if (schema.title, key.name) not in chosen:
                missing.append((schema.title, key.name))
            swept += 1
    assert not untyped, f"list keys without a declared entry type: {untyped}"
    assert not missing, f"keys no shipped file lets the sweep reach: {missing}"
    assert swept == len(chosen) - sum(1 for k, v in WRONG_ANY.items() if v is None and k in chosen)


# -- class 4: `<key>_deg` only where the schema declares the key in rad -------------------------
def deg_cases() -> list:
    cases = []
    for (_, key_name), (place, name) in sorted(chosen_places().items(), key=lambda kv: kv[0]):
        if key_name.startswith("<") or key_name.endswith("*"):
            continue  # a name of the file's choosing (a robot called `a_deg`), or any key
        key = place.schema.find(name)
        if key.angle and name not in place.data:
            continue  # nothing to give in degrees
        where = f"{place.label}:{dotted((*place.path, name))}_deg"
        cases.append(pytest.param(place, name, key.angle, id=where))
    return cases


DEG_CASES = deg_cases()


@pytest.mark.parametrize("place, name, angle", DEG_CASES)
def test_deg_is_taken_only_where_the_schema_declares_rad(tmp_path, place, name, angle):
    """Every declared key as `<key>_deg`: a key in rad, renamed so with its value in degrees,
    loads; any other, given as `<key>_deg` beside the file's keys (the value the key has, or 1),
    is refused as an unknown key, `<key>_deg` named (it is neither read as the key nor ignored)."""
    def add(node: dict) -> None:
        if angle:
            node[f"{name}_deg"] = np.degrees(node.pop(name)).tolist()
        else:
            node[f"{name}_deg"] = node.get(name, 1.0)

    data = changed(place, add)
    if angle:
        load(place, data, tmp_path)
        return
    exc = refused(place, data, tmp_path)
    assert exc.key == f"{dotted((*place.path, name))}_deg", str(exc)
    assert "\n" not in str(exc) and exc.file == str(target(place, tmp_path)), str(exc)


def test_robot_yaml_joints_deg_is_not_joints(tmp_path):
    """The issue's case, in a real process: robot.yaml's `joints` (armatures, not angles) given as
    `joints_deg` is an unknown key of robot.yaml (it was read as `joints`)."""
    robot = tmp_path / "eelume"
    robot.mkdir()
    text = (ROOT / "robots/eelume/robot.yaml").read_text()
    assert "\njoints:\n" in text
    (robot / "robot.yaml").write_text(text.replace("\njoints:\n", "\njoints_deg:\n"))
    (robot / "eelume.urdf").write_bytes((ROOT / "robots/eelume/eelume.urdf").read_bytes())
    rc = subprocess.run([*UVMS, "info", str(robot)], capture_output=True, text=True, timeout=300)
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1, rc.stderr
    assert lines[0].startswith(f"uvms: error: {robot / 'robot.yaml'}: joints_deg: unknown key"), lines[0]


def test_a_section_without_a_schema_takes_no_deg():
    """A plugin without a schema (examples/plugins/leader_follower.py reads `target`, a position
    [m]) does not get `target_deg` as `target` in radians: `target` is missing, and the line says
    why."""
    path = ROOT / "examples/plugin_cooperation.yaml"
    data = load_yaml(path)
    data["cooperation"]["target_deg"] = data["cooperation"].pop("target")
    with pytest.raises(MissionError) as info:
        mission_from_data(data, path)
    assert str(info.value) == (f"{path}: cooperation.target: required key is missing ('target_deg' does not "
                               "stand for it: only a key declared in rad takes _deg)")


# -- the command line: real processes -----------------------------------------------------------
def _mission(tmp_path: Path, name: str, old: str, new: str) -> Path:
    text = (ROOT / "config/missions" / name).read_text().replace("../../", f"{ROOT}/")
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def _robot(tmp_path: Path, old: str, new: str) -> Path:
    robot = tmp_path / "eelume"
    robot.mkdir()
    text = (ROOT / "robots/eelume/robot.yaml").read_text()
    assert old in text
    (robot / "robot.yaml").write_text(text.replace(old, new))
    (robot / "eelume.urdf").write_bytes((ROOT / "robots/eelume/eelume.urdf").read_bytes())
    return robot


def _campaign(tmp_path: Path, old: str, new: str) -> Path:
    text = (ROOT / "config/campaigns/paper_robustness.yaml").read_text()
    text = text.replace("mission: ../missions/paper.yaml", f"mission: {ROOT / 'config/missions/paper.yaml'}")
    assert old in text
    path = tmp_path / "c.yaml"
    path.write_text(text.replace(old, new))
    return path


CLI_CASES = [
    # the case: mappings where the cooperation expects robot names (was TypeError, exit 1)
    ("run", lambda t: _mission(t, "paper.yaml", "  robots: [phoenix, eelume]",
                               "  robots: [{name: phoenix}, {name: eelume}]"), "paper.yaml",
     "cooperation.robots[0]: expected a string, found a mapping ({'name': 'phoenix'})"),
    ("run", lambda t: _mission(t, "three_robots.yaml", "  robots: [phoenix, eelume, rov]",
                               "  robots: [phoenix, eelume, {rov: 1}]"), "three_robots.yaml",
     "cooperation.robots[2]: expected a string, found a mapping"),
    ("run", lambda t: _mission(t, "eelume_alone.yaml", "  current: [0.0, 0.0, 0.0]", "  current: null"),
     "eelume_alone.yaml", "environment.current: expected a list of 3 numbers, found null"),
    ("run", lambda t: _mission(t, "eelume_alone.yaml", "weight: {type: joint_limits, rule: sarkar}",
                               "weight: [joint_limits, sarkar]"), "eelume_alone.yaml",
     "robots.eelume.weight: expected a mapping, found a list (['joint_limits', 'sarkar'])"),
    ("info", lambda t: _robot(t, "thrusters:\n", "thrusters:\n  - stern\n"), "robot.yaml",
     "thrusters[0]: expected a mapping, found a string ('stern')"),
    ("info", lambda t: _robot(t, "joint1: {armature: 1.0}", "joint1: [1.0]"), "robot.yaml",
     "joints.joint1: expected a mapping, found a list ([1.0])"),
    ("info", lambda t: _robot(t, "axial: {cd: 0.15}", "axial: {cd: [0.15]}"), "robot.yaml",
     "links.link1.damping.axial.cd: expected a number, found [0.15]"),
    # an empty key was read as an empty mapping: the defaults replaced what the file meant
    ("run", lambda t: _mission(t, "eelume_alone.yaml", "\nenvironment:\n", "\nenvironment:\nx-notes:\n"),
     "eelume_alone.yaml", "environment: expected a mapping, found null (an empty key: give its keys"),
    ("info", lambda t: _robot(t, "    added_mass: slender_cylinder\n",
                              "    added_mass: slender_cylinder\n    origin:\n"),
     "robot.yaml", "links.link1.origin: expected a mapping, found null"),
    ("campaign", lambda t: _campaign(t, "samples: 100", "samples: [100]"), "c.yaml",
     "samples: expected a number, found [100]"),
]


@pytest.mark.parametrize("command, make, file, words", CLI_CASES, ids=[c[3].split(":")[0] for c in CLI_CASES])
def test_a_wrong_shape_on_the_command_line_is_one_line(tmp_path, command, make, file, words):
    """`uvms run`, `uvms info` and `uvms campaign` on a file with a wrong shape: one line naming the
    file and the key, exit 2, no traceback, no results folder."""
    path = make(tmp_path)
    out = tmp_path / "out"
    args = {"run": ["run", path, "--out", out, "--no-plots"], "info": ["info", path],
            "campaign": ["campaign", path, "--out", out]}[command]
    rc = subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=300)
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1, rc.stderr
    shown = path / "robot.yaml" if command == "info" else path
    assert shown.name == file and lines[0].startswith(f"uvms: error: {shown}: "), lines[0]
    assert words in lines[0], lines[0]
    assert not out.exists()
