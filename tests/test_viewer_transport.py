"""3-D view of a transport mission: the carried object and the grasp forces.

One short run of config/missions/transport.yaml (2 s, its set-points brought forward to t = 0.1 s
and its reference models made faster, so that the pipe moves and turns within the run) through
``uvms run --html``; the recording must draw the pipe from its URDF where the log says it is, and
each robot's grasp force as an arrow from its end effector, :data:`~uvms.app.viewer.FORCE_SCALE`
m per N. The live view is fed the same log rows.
"""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack
import yaml

from uvms.app import viewer
from uvms.app.cli import main
from uvms.model.conventions import quat_to_pin
from uvms.model.payload import load_payload

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config" / "missions" / "transport.yaml"
DURATION = 2.0  # [s]
SETS = ["cooperation.position.schedule[1].t=0.1", "cooperation.orientation.schedule[1].t=0.1",
        "cooperation.position.reference_model.natural_frequency=0.6",
        "cooperation.orientation.reference_model.natural_frequency=0.6"]
GRASPS = ("phoenix", "eelume")
BODY = f"/meshcat/{viewer.ROOT}/object/root_joint"  # the pipe's one body (its free-flyer joint)


@pytest.fixture(scope="module")
def transport_run(tmp_path_factory) -> Path:
    """The results folder of the short transport run, with its mission.html."""
    out = tmp_path_factory.mktemp("transport") / "results"
    args = ["run", str(MISSION), "--out", str(out), "--duration", str(DURATION), "--html", "--no-plots"]
    assert main(args + [a for s in SETS for a in ("--set", s)]) == 0
    return out


@pytest.fixture(scope="module")
def log(transport_run) -> dict:
    with np.load(transport_run / "log.npz") as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def cmds(transport_run) -> list[dict]:
    page = (transport_run / "mission.html").read_text()
    m = re.search(r"var commands = (\[.*?\]);", page, re.S)
    assert m, "no embedded command list"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(m.group(1))]


def clips(cmds: list[dict]) -> dict:
    """Node path -> track name (``.position``, ...) -> (frames, values) of the recording."""
    anim = next(c for c in cmds if c["type"] == "set_animation")
    return {a["path"]: {t["name"]: (np.array([k["time"] for k in t["keys"]]),
                                    np.array([k["value"] for k in t["keys"]], dtype=float))
                        for t in a["clip"]["tracks"]} for a in anim["animations"]}


def objects(cmds: list[dict], path: str) -> list[dict]:
    """The geometries the page creates at a node."""
    return [g for c in cmds if c["type"] == "set_object" and c["path"] == path
            for g in c["object"]["geometries"]]


def transform(cmds: list[dict], path: str) -> np.ndarray:
    """A node's static 4 x 4 transform as the page sets it (meshcat sends column-major)."""
    return np.array(next(c["matrix"] for c in cmds if c["type"] == "set_transform"
                         and c["path"] == path)).reshape(4, 4).T


def samples(log: dict) -> np.ndarray:
    """The log rows the recording's frames show."""
    return viewer.frame_indices(log["t"], viewer.DEFAULT_FPS)


def rotation(quat_xyzw: np.ndarray) -> np.ndarray:
    """The rotation of a meshcat (three.js) quaternion, x y z w."""
    x, y, z, w = (float(c) for c in quat_xyzw)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def test_the_object_is_drawn_from_its_urdf(transport_run, cmds):
    obj = yaml.safe_load((transport_run / "mission.yaml").read_text())["object"]
    payload = load_payload(obj["path"])
    geom = viewer.visual_geometry(payload.model, payload.description.urdf_path)
    assert geom.geometryObjects, "the pipe's URDF has a visual"
    for go in geom.geometryObjects:  # the pipe: a 2-m cylinder, 0.1 m in radius
        (shape,) = objects(cmds, f"{BODY}/{go.name}")
        assert shape["type"] == "CylinderGeometry"
        assert shape["height"] == pytest.approx(2.0) and shape["radiusTop"] == pytest.approx(0.1)
    assert "grasp forces on the object (phoenix, eelume)" in (transport_run / "mission.html").read_text()
    assert f"{viewer.FORCE_SCALE:g} m per N" in (transport_run / "mission.html").read_text()


def test_the_object_is_where_the_log_says_in_every_frame(log, cmds):
    idx = samples(log)
    body = clips(cmds)[BODY]
    frames, pos = body[".position"]
    np.testing.assert_allclose(frames, (log["t"][idx] - log["t"][0]) * viewer.DEFAULT_FPS, atol=1e-6)
    np.testing.assert_allclose(pos, log["object.pos"][idx], atol=1e-5)  # NED, below the root node
    _, quat = body[".quaternion"]  # x y z w; the log's is scalar first
    want = np.array([quat_to_pin(q) for q in log["object.quat"][idx]])
    np.testing.assert_allclose(quat * np.sign(np.sum(quat * want, axis=1))[:, None], want, atol=1e-6)
    # the pipe moved and turned in this run, so a frame shown at the wrong instant would differ
    assert np.linalg.norm(pos[-1] - pos[0]) > 0.1
    assert abs(np.sum(quat[0] * quat[-1])) < np.cos(np.deg2rad(1.0) / 2)
    # before playback the page shows the first frame
    np.testing.assert_allclose(transform(cmds, BODY)[:3, 3], log["object.pos"][idx[0]], atol=1e-5)


def test_the_robots_hold_the_drawn_pipe(log, cmds):
    """The end effectors (where the arrows start) lie on the drawn pipe's axis, at its grasps
    0.8 m from its centre, in every frame: the pipe is drawn in the robots' grasp, not beside it."""
    idx = samples(log)
    body = clips(cmds)[BODY]
    (name,) = {c["path"].rsplit("/", 1)[1] for c in cmds if c["type"] == "set_object"
               and c["path"].startswith(f"{BODY}/")}
    visual = transform(cmds, f"{BODY}/{name}")  # the URDF visual's placement, meshcat cylinder: y
    for k, i in enumerate(idx):
        axis = rotation(body[".quaternion"][1][k]) @ visual[:3, :3] @ [0.0, 1.0, 0.0]
        centre = body[".position"][1][k] + rotation(body[".quaternion"][1][k]) @ visual[:3, 3]
        for r in GRASPS:
            d = log[f"{r}.ee_pos"][i] - centre
            assert np.linalg.norm(d - (d @ axis) * axis) < 0.01  # on the axis
            assert abs(d @ axis) == pytest.approx(0.8, abs=0.01)  # at a grasp, inside the 2-m pipe


def test_grasp_forces_are_arrows_from_the_end_effectors(log, cmds):
    """Each arrow starts at the robot's end effector and its tip is FORCE_SCALE m per N along the
    logged force, in every frame; the forces of this run are large enough to be seen."""
    idx = samples(log)
    anim = clips(cmds)
    longest = 0.0
    for r in GRASPS:
        path = f"/meshcat/{viewer.ROOT}/grasp_forces/{r}"
        (shaft,) = objects(cmds, f"{path}/shaft")
        (head,) = objects(cmds, f"{path}/head")
        assert shaft["type"] == head["type"] == "CylinderGeometry" and head["radiusTop"] == 0.0  # a cone
        s, h = anim[f"{path}/shaft"], anim[f"{path}/head"]
        for k, i in enumerate(idx):
            along = rotation(s[".quaternion"][1][k]) @ [0.0, 1.0, 0.0]  # the cylinders' axis
            base = s[".position"][1][k] - 0.5 * s[".scale"][1][k][1] * shaft["height"] * along
            tip = h[".position"][1][k] + 0.5 * h[".scale"][1][k][1] * head["height"] * along
            np.testing.assert_allclose(base, log[f"{r}.ee_pos"][i], atol=1e-4)
            force = log[f"{r}.grasp_wrench"][i, :3]
            np.testing.assert_allclose(tip - base, viewer.FORCE_SCALE * force, atol=1e-4)
            longest = max(longest, float(np.linalg.norm(tip - base)))
    assert longest > 0.3  # [m]: at least a 3-N force in the run


def test_live_view_poses_the_object_and_the_arrows(log, transport_run, monkeypatch):
    """The live view, fed a logged row with the values it asks for (``keys``), places the pipe
    at the logged pose and the arrows at the logged forces (what it sends is recorded here)."""
    from meshcat.servers.tree import find_node

    from uvms.app.results import mission_object, mission_robots

    window = viewer._RecordingWindow()
    real = meshcat.Visualizer
    monkeypatch.setattr(meshcat, "Visualizer", lambda *a, **kw: real(window=window))
    payload, grasps = mission_object(transport_run)
    view = viewer.LiveView(mission_robots(transport_run), payload=payload, grasps=grasps)
    try:
        assert {"object.pos", "object.quat", "phoenix.grasp_wrench", "eelume.ee_pos"} <= set(view.keys)
        i = len(log["t"]) - 1
        assert view.update(log["t"][i], {r: log[f"{r}.q"][i] for r in GRASPS},
                           {k: log[k][i] for k in view.keys})
    finally:
        view.close()

    def placed(path: str) -> np.ndarray:
        node = find_node(window.tree, [p for p in f"/meshcat/{path}".split("/") if p])
        return np.array(umsgpack.unpackb(node.transform)["matrix"]).reshape(4, 4).T

    body = placed(BODY.removeprefix("/meshcat/"))
    np.testing.assert_allclose(body[:3, 3], log["object.pos"][i], atol=1e-5)
    np.testing.assert_allclose(body[:3, :3], rotation(quat_to_pin(log["object.quat"][i])), atol=1e-5)
    for r in GRASPS:
        shaft = placed(f"{viewer.ROOT}/grasp_forces/{r}/shaft")  # unit length along y, scaled
        force = log[f"{r}.grasp_wrench"][i, :3]
        direction = shaft[:3, 1] / np.linalg.norm(shaft[:3, 1])
        np.testing.assert_allclose(direction, force / np.linalg.norm(force), atol=1e-5)
        np.testing.assert_allclose(shaft[:3, 3] - 0.5 * shaft[:3, 1], log[f"{r}.ee_pos"][i], atol=1e-5)
