"""docs/missions.md and the schemas it is generated from (uvms.schema, uvms.app.reference).

The schemas are the only description of the mission keys: a reader may take only what its
section's schema declares (type and default included), so every key a mission can hold is in a
schema, and docs/missions.md is the rendering of all of them.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import ROOT

from uvms.app import mission as mission_module
from uvms.app.mission import load_mission
from uvms.app.reference import REGISTRIES, built_in, render
from uvms.config import Section
from uvms.exceptions import MissionError
from uvms.schema import Key, Schema, SchemaDrift, declared_schema

DOC = ROOT / "docs" / "missions.md"
MISSIONS = sorted((ROOT / "config" / "missions").glob("*.yaml")) + sorted((ROOT / "examples").glob("*.yaml"))


def test_the_reference_is_the_rendering_of_the_code():
    """docs/missions.md is what tools/mission_reference.py writes from the schemas now."""
    assert DOC.read_text() == render(), "docs/missions.md is stale: run python tools/mission_reference.py"
    rc = subprocess.run([sys.executable, str(ROOT / "tools" / "mission_reference.py"), "--check"],
                        capture_output=True, text=True)
    assert rc.returncode == 0, rc.stdout + rc.stderr


def test_every_built_in_type_is_documented():
    """Every task, controller and cooperation type defined in uvms has a schema and a table."""
    text = DOC.read_text()
    for what, (_, registry) in REGISTRIES.items():
        types = built_in(registry)
        assert types, what
        for name, cls in types:
            schema = declared_schema(cls)
            assert isinstance(schema, Schema), (what, name)
            assert f"### {schema.title}" in text
            assert schema.find("type") is not None


def _undeclared(data: dict, schema: Schema | None, where: str) -> list[str]:
    """The keys of ``data`` (and of everything nested) that ``schema`` does not declare, walking
    the YAML along the schemas (a registry key by its entry's ``type``); a plugin type without a
    schema is not walked."""
    if schema is None:
        return []
    out = []
    for name, value in data.items():
        base = name[:-4] if name.endswith("_deg") else name
        key = schema.find(name) or schema.find(base)
        path = f"{where}.{name}" if where else name
        if key is None or (key.name == base != name and not key.angle):
            out.append(path)
            continue
        if key.registry:
            entries = value if key.type != "list" else [e for level in value for e in level]
            for i, e in enumerate(entries if isinstance(entries, list) else [entries]):
                cls = REGISTRIES[key.registry][1][e["type"]]
                out += _undeclared(e, declared_schema(cls), f"{path}[{i}]")
        elif isinstance(value, dict):
            out += _undeclared(value, key.schema, path)
        elif isinstance(value, list) and key.schema is not None and key.type == "list":
            for i, e in enumerate(value):
                out += _undeclared(e, key.schema, f"{path}[{i}]")
    return out


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.name)
def test_every_key_of_the_example_missions_is_declared(path):
    """Walking each example mission along the schemas finds every key declared (and therefore in
    docs/missions.md); each example also loads, its readers having taken every key."""
    mission = load_mission(path)  # imports its plugins, registering their types
    data = yaml.safe_load(path.read_text())
    assert _undeclared(data, mission_module.MISSION, "") == []
    assert mission.robots


def test_the_walk_finds_an_undeclared_key():
    """The walker of the test above is not blind: a typo at three depths is reported."""
    data = yaml.safe_load((ROOT / "config" / "missions" / "paper.yaml").read_text())
    data["simulation"]["log_evry"] = 5
    data["robots"]["phoenix"]["tasks"][0][0]["orientation"]["schedule"][1]["rpy_dg"] = [0, 0, 0]
    data["cooperation"]["gain_p"] = 1.0
    data["robots"]["eelume"]["initial"]["base_position_deg"] = [0, 0, 0]
    assert sorted(_undeclared(data, mission_module.MISSION, "")) == sorted([
        "simulation.log_evry", "robots.phoenix.tasks[0].orientation.schedule[1].rpy_dg",
        "cooperation[0].gain_p", "robots.eelume.initial.base_position_deg"])


def _without(schema: Schema, name: str, replace: Key | None = None) -> Schema:
    keys = tuple(replace if k.name == name and replace else k for k in schema.keys
                 if k.name != name or replace)
    return Schema(schema.title, keys, schema.intro)


def _mission_with_simulation(simulation: Schema) -> Schema:
    m = mission_module.MISSION
    keys = tuple(dataclasses.replace(k, schema=simulation) if k.name == "simulation" else k for k in m.keys)
    return Schema(m.title, keys, m.intro)


@pytest.mark.parametrize("change, fragment", [
    (lambda s: _without(s, "log_every"), "simulation.log_every (schema 'Simulation'): read by the code but "
     "not declared"),
    (lambda s: _without(s, "log_every", Key("log_every", "number", "x", "", 20)), "declared default 20, read "
     "with 10"),
    (lambda s: _without(s, "dt", Key("dt", "string", "x")),
     "simulation.dt (schema 'Simulation'): declared as string, read as number"),
    (lambda s: _without(s, "integrator", Key("integrator", "string", "x")),
     "declared required, read with the default 'euler'"),
])
def test_a_schema_that_drifts_from_its_reader_fails(monkeypatch, change, fragment):
    """A key the reader takes but the schema lacks, or declares with another default or type:
    loading the paper mission raises SchemaDrift (so any test that loads a mission fails)."""
    drifted = _mission_with_simulation(change(mission_module.SIMULATION))
    monkeypatch.setattr(mission_module, "MISSION", drifted)
    with pytest.raises(SchemaDrift) as info:
        load_mission(ROOT / "config" / "missions" / "paper.yaml")
    assert fragment in str(info.value)


def test_a_schema_default_is_the_readers_and_deg_only_on_angles(tmp_path):
    """A reader that omits a default gets the schema's; `<key>_deg` is taken for a key declared
    in rad (converted) and refused otherwise; an unknown key's error lists the declared keys."""
    schema = Schema("S", (Key("angle", "number", "an angle", "rad", 0.5),
                          Key("length", "number", "a length", "m", 2.0)))
    s = Section({"angle_deg": 90.0}, tmp_path / "f.yaml", "top", MissionError, schema)
    assert s.number("angle") == pytest.approx(3.141592653589793 / 2)
    assert s.number("length") == 2.0
    s.finish()
    bad = Section({"length_deg": 1.0}, tmp_path / "f.yaml", "top", MissionError, schema)
    assert bad.number("length") == 2.0
    with pytest.raises(MissionError) as info:
        bad.finish()
    msg = str(info.value)
    assert "top.length_deg: unknown key" in msg and "['angle', 'angle_deg', 'length']" in msg
    with pytest.raises(SchemaDrift):
        Section({}, tmp_path / "f.yaml", "top", MissionError, schema).number("width", 1.0)


def test_the_reference_names_units_defaults_and_links(tmp_path):
    """A reader's view of the file: the simulation table gives dt's unit and that it is
    required, log_every's default, the integrator's choices; every link points at a heading."""
    text = DOC.read_text()
    assert "| `dt` | number | s | required |" in text
    assert "| `log_every` | number |  | `10` |" in text
    assert "string: `euler` or `rk4`" in text
    assert "| `rpy`, `rpy_deg` | list of 3 numbers | rad |" in text
    anchors = {line[4:].strip() for line in text.splitlines() if line.startswith("### ")}
    from uvms.schema import anchor

    targets = {anchor(a) for a in anchors} | {"task-types", "controller-types", "cooperation-types"}
    import re

    for link in re.findall(r"\]\(#([^)]+)\)", text):
        assert link in targets, link


def test_the_tool_writes_the_file(tmp_path, monkeypatch):
    """tools/mission_reference.py without --check writes what render() gives."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import mission_reference
    finally:
        sys.path.pop(0)
    out = tmp_path / "missions.md"
    monkeypatch.setattr(mission_reference, "DOC", out)
    assert mission_reference.main([]) == 0
    assert out.read_text() == render()
    out.write_text("stale")
    assert mission_reference.main(["--check"]) == 1
    assert Path(out).read_text() == "stale"


def test_the_write_a_mission_walk_through_is_the_example_mission():
    """docs/vehicles.md, section 11, quotes config/missions/box_rov_alone.yaml: its YAML blocks,
    read together, are that mission's simulation, environment, robot and stack."""
    import re

    text = (ROOT / "docs" / "vehicles.md").read_text()
    section = text[text.index("## 11. Write a mission"):text.index("## 12. ")]
    blocks = re.findall(r"```yaml\n(.*?)```", section, re.S)
    assert len(blocks) == 2
    quoted = yaml.safe_load(blocks[0] + blocks[1])
    mission = yaml.safe_load((ROOT / "config" / "missions" / "box_rov_alone.yaml").read_text())
    rov = dict(mission["robots"]["rov"])
    rov.pop("controller")
    assert quoted["robots"]["rov"] == rov
    for key in ("name", "simulation", "environment"):
        assert quoted[key] == mission[key], key


@pytest.mark.parametrize("change, key, fragment", [
    (lambda d: d["robots"]["eelume"]["initial"].update(quaternion=[1.0, 0.0, 0.0, 0.0]),
     "robots.eelume.initial.quaternion", "either as 'rpy' / 'rpy_deg' or as 'quaternion', not both"),
    (lambda d: d["robots"]["eelume"].update(weight={"type": "none", "rule": "smooth"}),
     "robots.eelume.weight.rule", "'type: none' (W = I) takes no other key"),
])
def test_declared_keys_that_conflict_are_named_as_such(tmp_path, change, key, fragment):
    """A declared key given beside one it excludes is refused as a conflict, not as an unknown
    key with itself as the suggestion."""
    text = (ROOT / "config" / "missions" / "paper.yaml").read_text()
    data = yaml.safe_load(text.replace("../../", f"{ROOT}/"))
    change(data)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}: {key}: ") and fragment in str(info.value), str(info.value)


def test_a_plugin_that_subclasses_a_built_in_type_reads_its_own_keys(tmp_path):
    """The schema is not inherited: a plugin controller deriving from Pid may read a key that Pid
    does not declare (and gets the one-line unknown-key check on the rest)."""
    plugin = tmp_path / "pid_ff.py"
    plugin.write_text(
        "from uvms.control.controllers import register_controller\n"
        "from uvms.control.controllers.pid import Pid\n\n\n"
        "@register_controller('pid_ff_test')\n"
        "class PidFF(Pid):\n"
        "    @classmethod\n"
        "    def from_yaml(cls, sec, robot):\n"
        "        sec.number('feedforward')\n"
        "        return Pid.from_yaml.__func__(cls, sec, robot)\n")
    data = yaml.safe_load((ROOT / "config" / "missions" / "paper_pid.yaml").read_text()
                          .replace("../../", f"{ROOT}/"))
    data["plugins"] = [str(plugin)]
    data["robots"]["eelume"]["controller"].update(type="pid_ff_test", feedforward=0.0)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    assert type(load_mission(path).robots["eelume"].controller).__name__ == "PidFF"
    data["robots"]["eelume"]["controller"]["feedfoward"] = 1.0
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(MissionError, match="feedfoward: unknown key"):
        load_mission(path)
