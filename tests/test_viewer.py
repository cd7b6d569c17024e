"""3-D view: NED -> meshcat conversion, the self-contained HTML recording, its rendering in a real
browser (headless Chromium), the live view, and the errors of ``uvms view``.

The results folder is made here (log.npz and mission.yaml in the runner's format) from a short,
smooth synthetic trajectory of Phoenix and Eelume, so these tests do not depend on the controller.
The last ones run a short mission of Eelume alone (no cooperation, hence no P/L in the log) through
``uvms run --html`` and ``uvms view``.
"""

from __future__ import annotations

import base64
import html.parser
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
import yaml
from matplotlib.image import imread

from uvms.app import viewer
from uvms.app.cli import main
from uvms.exceptions import ConfigError, OutputExistsError

ROOT = Path(__file__).resolve().parents[1]
DURATION, RATE = 3.0, 100.0  # [s], [Hz] of the synthetic log


def _yaw_quat_xyzw(psi: float) -> np.ndarray:
    return pin.Quaternion(pin.rpy.rpyToMatrix(np.array([0.0, 0.0, psi]))).coeffs()


def make_results(folder: Path, phoenix, eelume, duration: float = DURATION, rate: float = RATE) -> Path:
    """A results folder with a smooth synthetic mission: Eelume's head meets Phoenix's gripper."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    s = t / duration
    q_ph = np.zeros((t.size, phoenix.nq))
    q_ee = np.zeros((t.size, eelume.nq))
    e_ph = np.zeros((t.size, 3))
    e_ee = np.zeros((t.size, 3))
    for k in range(t.size):
        q = phoenix.neutral()
        q[:3] = [0.5 * s[k], 0.2 * np.sin(2 * np.pi * s[k]), 10.0 + 0.3 * np.sin(np.pi * s[k])]
        q[3:7] = _yaw_quat_xyzw(0.1 * s[k])
        q[7:] = [0.3 * np.sin(2 * np.pi * s[k]), 0.5 + 0.3 * np.sin(2 * np.pi * s[k]), -0.2]
        q_ph[k], e_ph[k] = q, phoenix.end_effector_pose(q)[0]
        q = eelume.neutral()  # facing Phoenix (yaw pi), its head 0.4 m ahead of Phoenix's gripper
        q[3:7] = _yaw_quat_xyzw(np.pi + 0.1 * s[k])
        q[7:] = 0.25 * np.sin(2 * np.pi * s[k] + np.arange(eelume.n_joints))
        q[:3] = e_ph[k] + [0.4, 0.0, 0.0] - eelume.end_effector_pose(q)[0]
        q_ee[k], e_ee[k] = q, eelume.end_effector_pose(q)[0]
    P, L = 0.5 * (e_ee + e_ph), e_ph - e_ee
    P_d = P + 0.2 * np.column_stack((np.cos(t), np.sin(t), 0 * t))
    L_d = np.tile([-0.4, 0.0, 0.0], (t.size, 1))
    np.savez(folder / "log.npz", t=t, P=P, L=L, P_d=P_d, L_d=L_d, **{
        "phoenix.q": q_ph, "phoenix.ee_pos": e_ph, "eelume.q": q_ee, "eelume.ee_pos": e_ee})
    (folder / "mission.yaml").write_text(yaml.safe_dump({"name": "synthetic", "robots": {
        "phoenix": {"path": str(ROOT / "robots" / "phoenix")},
        "eelume": {"path": "../../robots/eelume"}}}))  # relative to the results folder: resolved there
    return folder


@pytest.fixture(scope="module")
def results(tmp_path_factory, phoenix, eelume) -> Path:
    base = tmp_path_factory.mktemp("view")
    # the relative robot path in mission.yaml must resolve from base/a/b to ROOT/robots/eelume
    (base / "robots").symlink_to(ROOT / "robots", target_is_directory=True)
    return make_results(base / "a" / "b", phoenix, eelume)


@pytest.fixture(scope="module")
def mission_html(results) -> Path:
    assert main(["view", str(results)]) == 0
    return results / "mission.html"


def page_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a recording, decoded."""
    m = re.search(r"var commands = (\[.*?\]);", page, re.S)
    assert m, "no embedded command list"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(m.group(1))]


def last_visible(cmds: list[dict], path: str) -> bool | None:
    """The node's visibility as the page leaves it before playback (its last 'visible' property)."""
    values = [c["value"] for c in cmds if c["type"] == "set_property" and c["path"] == path
              and c["property"] == "visible"]
    return values[-1] if values else None


def has_object(cmds: list[dict], path: str) -> bool:
    """Whether the page creates an object at the node."""
    return any(c["type"] == "set_object" and c["path"] == path for c in cmds)


def animation(cmds: list[dict]) -> dict:
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1
    return anim[0]


# -- NED -> meshcat -------------------------------------------------------------------------------
def test_ned_to_meshcat_is_a_proper_rotation_with_up_up():
    R = viewer.NED_TO_MESHCAT[:3, :3]
    assert np.linalg.det(R) == pytest.approx(1.0)  # nothing mirrored
    assert np.allclose(viewer.ned_to_meshcat([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0])  # 1 m deep -> z = -1
    assert np.allclose(viewer.ned_to_meshcat([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])  # north stays x
    assert np.allclose(viewer.ned_to_meshcat([0.0, 1.0, 0.0]), [0.0, -1.0, 0.0])  # east -> -y
    # with the scene re-centred, the centre is at the origin and deeper is still lower
    c = np.array([3.0, -2.0, 10.0])
    assert np.allclose(viewer.ned_to_meshcat(c, c), 0.0)
    assert viewer.ned_to_meshcat(c + [0, 0, 1], c)[2] == pytest.approx(-1.0)


def test_vehicles_are_right_side_up(phoenix, eelume):
    for robot in (phoenix, eelume):  # level, at the NED origin: body "up" (-z, FRD) is meshcat +z
        R = viewer.NED_TO_MESHCAT[:3, :3] @ robot.base_rotation(robot.neutral())
        assert np.allclose(R @ [0.0, 0.0, -1.0], [0.0, 0.0, 1.0])
    # Phoenix's arm hangs under its hull: on screen its end effector is below the hull's centre
    q = phoenix.neutral()
    q[2] = 10.0
    ee = viewer.ned_to_meshcat(phoenix.end_effector_pose(q)[0])
    hull = viewer.ned_to_meshcat(q[:3])
    assert ee[2] < hull[2] - 1.0


def test_the_conversion_is_the_scene_root_transform_only(results, mission_html):
    cmds = page_commands(mission_html.read_text())
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds
                  if c["type"] == "set_transform"}
    root = transforms[f"/meshcat/{viewer.ROOT}"]
    assert np.allclose(root[:3, :3], viewer.NED_TO_MESHCAT[:3, :3], atol=1e-6)
    # every robot, trace and marker hangs below the root; nothing else carries a rotation
    objects = [c["path"] for c in cmds if c["type"] == "set_object" and not c["path"].startswith("/Cameras")]
    assert objects and all(p.startswith(f"/meshcat/{viewer.ROOT}/") for p in objects)
    # and a robot body is placed in plain NED below it: Phoenix's base at frame 0
    q0 = np.load(results / "log.npz")["phoenix.q"][0]
    base = transforms[f"/meshcat/{viewer.ROOT}/robots/phoenix/root_joint"]
    assert np.allclose(base[:3, 3], q0[:3], atol=1e-5)


# -- the HTML recording -----------------------------------------------------------------------------
class _Resources(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []
        self.scripts = 0

    def handle_starttag(self, tag, attrs):
        if tag == "script":
            self.scripts += 1
        for key, value in attrs:
            if key in ("src", "href", "data") and value:
                self.urls.append(f"<{tag} {key}={value}>")


def test_html_is_self_contained_and_animated(mission_html):
    page = mission_html.read_text()
    parser = _Resources()
    parser.feed(page)
    assert parser.scripts >= 2  # meshcat/three.js embedded, and the scene
    external = [u for u in parser.urls if re.search(r"(https?:)?//", u)]
    assert not external, f"external resources: {external}"
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", page, re.I)
    assert "new MeshCat.Viewer" in page and "viewer.connect" not in page  # no server behind it
    anim = [c for c in page_commands(page) if c["type"] == "set_animation"]
    assert len(anim) == 1 and anim[0]["options"]["play"] is False
    clips = {a["path"]: a["clip"] for a in anim[0]["animations"]}
    base = clips[f"/meshcat/{viewer.ROOT}/robots/eelume/root_joint"]
    assert base["fps"] == viewer.DEFAULT_FPS
    keys = {t["name"]: t["keys"] for t in base["tracks"]}
    n = int(DURATION * viewer.DEFAULT_FPS) + 1
    assert len(keys[".position"]) == n and len(keys[".quaternion"]) == n
    assert keys[".position"][-1]["time"] == pytest.approx(DURATION * viewer.DEFAULT_FPS)
    # the robots move: Eelume's base is not where it started
    assert np.linalg.norm(np.subtract(keys[".position"][-1]["value"], keys[".position"][0]["value"])) > 0.3
    for marker in ("P", "L", "P_d", "L_d"):  # the log has them: drawn, and animated
        assert f"/meshcat/{viewer.ROOT}/{marker}" in clips
        assert has_object(page_commands(page), f"/meshcat/{viewer.ROOT}/{marker}")
        assert last_visible(page_commands(page), f"/meshcat/{viewer.ROOT}/{marker}") is not False
    assert any("/traces/phoenix/" in p for p in clips)  # traces appear as playback reaches them
    assert "uvms-time" in page  # the simulated-time caption


def test_frame_rate_is_configurable(results, tmp_path):
    out = viewer.write_html(results, out=tmp_path / "slow.html", fps=10.0)
    anim = next(c for c in page_commands(out.read_text()) if c["type"] == "set_animation")
    clip = next(a["clip"] for a in anim["animations"] if a["path"].endswith("/robots/phoenix/root_joint"))
    assert clip["fps"] == 10.0
    assert len(clip["tracks"][0]["keys"]) == int(DURATION * 10) + 1


def test_frame_indices_pick_the_nearest_samples():
    t = np.arange(0.0, 3.0 + 1e-9, 0.01)
    idx = viewer.frame_indices(t, 25.0)
    assert len(idx) == 76 and np.all(np.diff(idx) == 4)
    coarse = np.arange(0.0, 3.0 + 1e-9, 0.5)  # a log coarser than the frame rate: every sample once
    assert np.array_equal(viewer.frame_indices(coarse, 25.0), np.arange(coarse.size))


def test_meshes_of_a_urdf_are_embedded():
    share = viewer.example_robot_data_share()
    assert share is not None, "example-robot-data is a dependency: its share folder must be found"
    urdf = share / "example-robot-data" / "robots" / "so_arm_description" / "urdf" / "so100.urdf"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    geom = viewer.visual_geometry(model, urdf)  # package://example-robot-data/... resolved
    shapes = [viewer.meshcat_shape(go) for go in geom.geometryObjects]
    assert shapes and all(s is not None for s, _ in shapes)
    lowered = shapes[0][0].lower({})
    assert lowered["type"] == "_meshfile" and lowered["format"] == "stl"


# -- a real browser -------------------------------------------------------------------------------
def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


def _headless(exe: str, tmp_path: Path, *args) -> subprocess.CompletedProcess:
    """Headless Chromium at 1024 x 768 with WebGL in software, on a page (the last argument)."""
    *flags, page = args
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           "--use-angle=swiftshader", "--enable-unsafe-swiftshader",  # WebGL in software
           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1024,768", *flags,
           Path(page).resolve().as_uri()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


# Per page, the least fraction of pixels (below the caption) that differ from the background and the
# least that have the robots' colours. Measured with Chromium 150 (swiftshader): the pair 8.7 % and
# 3.6 %; the lone Eelume, one slender robot, 4.1 % and 0.56 %, hence its own, lower bounds (an empty
# scene has no robot-coloured pixel at all).
@pytest.mark.parametrize("page, min_differ, min_coloured", [("mission_html", 0.03, 0.005),
                                                            ("lone_html", 0.02, 0.003)])
def test_browser_renders_the_robots(request, page, min_differ, min_coloured, tmp_path):
    """Both recordings, the cooperating pair's and the lone Eelume's (no P/L markers), render."""
    exe = _chromium()
    if exe is None:
        reason = ("no Chromium on this machine: the rendering test needs Debian's 'chromium' package "
                  "(.ci/run installs it; locally: apt-get install chromium)")
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    mission_html = request.getfixturevalue(page)
    png = tmp_path / "mission.png"
    run = _headless(exe, tmp_path, f"--screenshot={png}", "--virtual-time-budget=5000", mission_html)
    assert png.is_file(), f"no screenshot; chromium said: {run.stderr[-2000:]}"
    img = imread(png)[..., :3] * 255.0
    assert img.shape[:2] == (768, 1024)
    below_caption = img[170:]  # the time caption and legend sit in the top-left corner
    background = np.median(below_caption, axis=1, keepdims=True)  # the page's vertical gradient
    differ = float(np.mean(np.abs(below_caption - background).sum(axis=2) > 60.0))
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    robot_coloured = float(np.mean((r > 120) & (r - b > 80) & (g < r)))  # yellow hull, orange Eelume
    assert differ > min_differ, f"only {differ:.2%} of the pixels differ from the background"
    assert robot_coloured > min_coloured, f"only {robot_coloured:.2%} of the pixels have the robots' colours"


def test_the_camera_frames_a_small_robot(tmp_path):
    """The 0.8-m box ROV alone: the camera starts at 1.3 times the robots' extent (+ 1 m), so the
    hull fills a good part of the view. Measured with Chromium 150: 7.4 % of the pixels have its
    orange (at the distance the camera had before, 1.1 x max(extent, 2 m) + 3 m, about 1.3 %)."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("no Chromium (.ci/run installs it)")
        pytest.skip("no Chromium on this machine")
    from uvms.app.runner import run_mission

    out, _ = run_mission(ROOT / "config/missions/box_rov_alone.yaml", tmp_path / "rov", duration=1.0,
                         plots=False, html=True, quiet=True)
    png = tmp_path / "rov.png"
    _headless(exe, tmp_path, f"--screenshot={png}", "--virtual-time-budget=3000", out / "mission.html")
    img = imread(png)[..., :3] * 255.0
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    assert float(np.mean((r > 120) & (r - b > 80) & (g < r))) > 0.03


def _dump_dom(exe: str, page: Path, tmp_path: Path, budget_ms: int = 4000) -> str:
    """The page's DOM after ``budget_ms`` of virtual time in headless Chromium."""
    return _headless(exe, tmp_path, f"--virtual-time-budget={budget_ms}", "--dump-dom", page).stdout


def test_the_page_plays_by_itself_and_has_its_controls(results, mission_html, tmp_path):
    """A visible play/pause button and time slider; the recording starts playing when the page
    opens (the clock has moved after a few seconds), or stays at t = 0 with --paused."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("no Chromium (.ci/run installs it)")
        pytest.skip("no Chromium on this machine")
    dom = _dump_dom(exe, mission_html, tmp_path)
    # playing, or played to the end of this short recording (then the button offers a replay)
    assert re.search(r'id="uvms-play"[^>]*>(pause|replay)<', dom), "not playing after load"
    assert 'id="uvms-slider"' in dom
    t = float(re.search(r'id="uvms-clock">([0-9.]+) s<', dom).group(1))
    assert t > 0.5
    paused = tmp_path / "paused.html"
    assert main(["view", str(results), "--out", str(paused), "--paused"]) == 0
    dom = _dump_dom(exe, paused, tmp_path)
    assert re.search(r'id="uvms-play"[^>]*>play<', dom)
    assert re.search(r'id="uvms-clock">0\.0 s<', dom)


# -- live view --------------------------------------------------------------------------------------
def _listening(port: int) -> list[str]:
    """Local addresses (hex, /proc/net/tcp*) listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            f = line.split()
            addr, p = f[1].rsplit(":", 1)
            if f[3] == "0A" and int(p, 16) == port:
                out.append(addr)
    return out


def test_live_view_binds_loopback_and_throttles(results, phoenix, eelume):
    log = np.load(results / "log.npz")
    view = viewer.LiveView({"phoenix": phoenix, "eelume": eelume}, fps=20.0)
    try:
        assert view.url.startswith("http://127.0.0.1:")
        web_port = int(view.url.split(":")[2].split("/")[0])
        zmq_port = int(view.vis.window.zmq_url.rsplit(":", 1)[1])
        for port in (web_port, zmq_port):
            addrs = _listening(port)
            assert addrs and all(a in ("0100007F", "00000000000000000000000001000000") for a in addrs), addrs
        calls = 0
        for i in range(0, log["t"].size, 2):  # as fast as the loop goes
            view.update(log["t"][i], {"phoenix": log["phoenix.q"][i], "eelume": log["eelume.q"][i]},
                        {k: log[k][i] for k in ("P", "L", "P_d", "L_d")})
            calls += 1
        assert 1 <= view.frames_drawn < calls
    finally:
        view.close()
    assert view._server.poll() is not None
    assert view.update(0.0, {"phoenix": phoenix.neutral()}) is False  # closed: a no-op


# -- bad input ------------------------------------------------------------------------------------
def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("uvms: error: ")
    return err


def test_view_without_a_log(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    err = _one_line_error(capsys)
    assert "log.npz" in err and "missing" in err
    assert not (tmp_path / "mission.html").exists()


def test_view_with_robots_that_cannot_be_found(results, tmp_path, capsys):
    bad = tmp_path / "bad"
    bad.mkdir()
    shutil.copy(results / "log.npz", bad / "log.npz")
    (bad / "mission.yaml").write_text(yaml.safe_dump({"robots": {
        "phoenix": {"path": str(ROOT / "robots" / "phoenix")}, "eelume": {"path": "nowhere/eelume"}}}))
    assert main(["view", str(bad)]) == 2
    err = _one_line_error(capsys)
    assert "robots.eelume.path" in err and "nowhere" in err
    (bad / "mission.yaml").unlink()
    assert main(["view", str(bad)]) == 2
    assert "mission.yaml" in _one_line_error(capsys)
    # a mission naming a robot the log has no configurations of
    (bad / "mission.yaml").write_text(yaml.safe_dump({"robots": {
        "phoenix": {"path": str(ROOT / "robots" / "phoenix")},
        "other": {"path": str(ROOT / "robots" / "eelume")}}}))
    with pytest.raises(ConfigError, match=r"other\.q"):
        viewer.write_html(bad)


def test_existing_html_is_replaced_only_with_force(results, mission_html, capsys):
    """`uvms view DIR` replaces the folder's own recording (derived from its log: `make run`
    then `uvms view` works); another existing file, and the API, need force."""
    before = mission_html.stat().st_mtime_ns
    with pytest.raises(OutputExistsError):
        viewer.write_html(results)
    assert mission_html.stat().st_mtime_ns == before
    out = results / "elsewhere.html"
    assert main(["view", str(results), "--out", str(out), "--fps", "5"]) == 0
    assert out.is_file() and "wrote" in capsys.readouterr().out
    assert main(["view", str(results), "--out", str(out)]) == 2
    err = _one_line_error(capsys)
    assert "elsewhere.html" in err and "--force" in err
    assert main(["view", str(results)]) == 0
    assert mission_html.stat().st_mtime_ns != before
    assert main(["view", str(results), "--force", "--fps", "0"]) == 2
    assert "--fps" in _one_line_error(capsys)


def test_live_view_gets_each_instant_as_logged(tmp_path, monkeypatch):
    """The live view shows every robot at the logged instant t, not a compiled robot's live state,
    which the step has already moved to t + dt."""
    from uvms.app.runner import run_mission

    shown = []

    class Recorder:
        url = "http://127.0.0.1:0"

        def __init__(self, robots, **kw):
            pass

        def update(self, t, qs, *rho):
            shown.append((t, {n: q.copy() for n, q in qs.items()}))
            return True

    monkeypatch.setattr(viewer, "LiveView", Recorder)
    out, _ = run_mission(ROOT / "config/missions/paper.yaml", out=tmp_path / "r", duration=0.05,
                         plots=False, live=True, quiet=True)
    log = np.load(out / "log.npz")
    assert len(shown) == log["t"].size > 2
    for i, (t, qs) in enumerate(shown):
        assert t == pytest.approx(log["t"][i])
        for name, q in qs.items():
            np.testing.assert_array_equal(q, log[f"{name}.q"][i])


# -- a lone robot: no cooperation, hence no P/L in the log ------------------------------------------
LONE_DURATION = 3.0  # [s]


def lone_mission(folder: Path) -> Path:
    """Eelume alone: its end effector steps 0.3 m north through a reference model, base pitch level;
    AGSTA with the gains of config/missions/paper.yaml's Eelume."""
    paper = yaml.safe_load((ROOT / "config" / "missions" / "paper.yaml").read_text())
    mission = {
        "name": "lone_eelume",
        "simulation": {"dt": 0.001, "duration": LONE_DURATION, "log_every": 10},
        "robots": {"eelume": {
            "path": str(ROOT / "robots" / "eelume"),
            "initial": {"rpy_deg": [0.0, 0.0, 0.0], "joints_deg": [10.0, 10.0, -10.0, -10.0],
                        "end_effector_position": [0.0, 0.0, 5.0]},
            "tasks": [[{"type": "end_effector_configuration", "gain": [0.5, 0.5, 0.5, 0.2, 0.2, 0.2],
                        "position": {"reference_model": {"natural_frequency": 2.0, "damping": 1.0},
                                     "schedule": [{"t": 0.0, "initial": True},
                                                  {"t": 0.1, "target": [0.3, 0.0, 5.0]}]}}],
                      [{"type": "base_attitude", "axes": ["pitch"], "gain": 0.3}]],
            "weight": {"type": "joint_limits", "rule": "sarkar"},
            "controller": paper["robots"]["eelume"]["controller"],
        }},
    }
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "lone.yaml"
    path.write_text(yaml.safe_dump(mission, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def lone_run(tmp_path_factory) -> Path:
    """``uvms run lone.yaml --html``: the results folder (the first run compiles this mission's
    loop, about half a minute; numba caches it)."""
    base = tmp_path_factory.mktemp("lone")
    out = base / "results"
    assert main(["run", str(lone_mission(base)), "--out", str(out), "--html", "--no-plots"]) == 0
    return out


@pytest.fixture(scope="module")
def lone_html(lone_run) -> Path:
    return lone_run / "mission.html"


def test_lone_robot_mission_is_recorded_by_run_html(lone_run, lone_html):
    with np.load(lone_run / "log.npz") as f:
        log = {k: f[k] for k in f.files}
    assert not {"P", "L", "P_d", "L_d"} & set(log)  # what this case is about: no cooperation, no P/L
    assert lone_html.is_file()
    page = lone_html.read_text()
    parser = _Resources()
    parser.feed(page)
    assert not [u for u in parser.urls if re.search(r"(https?:)?//", u)]
    cmds = page_commands(page)
    clips = {a["path"]: a["clip"] for a in animation(cmds)["animations"]}
    base = clips[f"/meshcat/{viewer.ROOT}/robots/eelume/root_joint"]
    keys = {t["name"]: t["keys"] for t in base["tracks"]}
    n = int(LONE_DURATION * viewer.DEFAULT_FPS) + 1
    assert len(keys[".position"]) == n and len(keys[".quaternion"]) == n
    # the recording shows what the log says: first and last frame are the first and last samples
    q = log["eelume.q"]
    assert log["t"][-1] == pytest.approx(LONE_DURATION)
    for key, q_k in ((keys[".position"][0], q[0]), (keys[".position"][-1], q[-1])):
        np.testing.assert_allclose(key["value"], q_k[:3], atol=1e-5)  # NED, below the root node
    quat = np.array(keys[".quaternion"][-1]["value"])  # x y z w, like q[3:7], up to the sign
    np.testing.assert_allclose(quat * np.sign(quat @ q[-1, 3:7]), q[-1, 3:7], atol=1e-6)
    assert np.linalg.norm(q[-1, :3] - q[0, :3]) > 0.05  # it moved, so the animation is not still
    assert any(p.startswith(f"/meshcat/{viewer.ROOT}/traces/eelume/") for p in clips)
    # no cooperation: no P/L markers nor references are drawn or animated
    for marker in ("P", "L", "P_d", "L_d"):
        path = f"/meshcat/{viewer.ROOT}/{marker}"
        assert not has_object(cmds, path) and path not in clips


def test_view_of_a_lone_robot_mission_gives_the_same_recording(lone_run, lone_html, tmp_path, capsys):
    """``uvms view`` on the results folder: the animation ``uvms run --html`` wrote, key for key."""
    capsys.readouterr()
    out = tmp_path / "again.html"
    assert main(["view", str(lone_run), "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert animation(page_commands(out.read_text())) == animation(page_commands(lone_html.read_text()))
    # and in place: the run's own page is replaced, with the same animation
    assert main(["view", str(lone_run)]) == 0
    assert animation(page_commands((lone_run / "mission.html").read_text())) == \
        animation(page_commands(out.read_text()))


def test_lone_robot_legend_does_not_describe_absent_markers(lone_html):
    page = lone_html.read_text()
    assert "eelume: end-effector trace" in page
    assert "P and L" not in page and "P_d and L_d" not in page


def test_live_view_of_a_lone_robot_shows_no_cooperation_markers(lone_run, tmp_path, monkeypatch):
    from uvms.app.runner import run_mission

    shown = []

    class Recorder:
        url = "http://127.0.0.1:0"

        def __init__(self, robots, **kw):
            pass

        def update(self, t, qs, values=None):
            shown.append(values)
            return True

    monkeypatch.setattr(viewer, "LiveView", Recorder)
    run_mission(lone_mission(tmp_path), out=tmp_path / "r", duration=0.05, plots=False, live=True,
                quiet=True)
    assert shown and all(not values for values in shown)  # no marker values: nothing to draw
