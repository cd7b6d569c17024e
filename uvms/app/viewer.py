"""3-D view of a mission: a meshcat live view and a self-contained HTML recording.

The scene (every robot from its URDF visual geometry, end-effector traces, the cooperation
schemes' markers such as the operation point P and the virtual lines with their references, a
carried object from its own URDF with the grasp forces as arrows, a sea-floor grid and a time
caption) is built by one class, :class:`_Scene`, and drawn either into a live meshcat server
(:class:`LiveView`) or into a recording that becomes one HTML page (:func:`write_html`).

Frames: everything uvms draws sits under one meshcat node, ``/meshcat/uvms``, whose transform
(:func:`scene_root_transform`) is the rotation :data:`NED_TO_MESHCAT` (pi about the north axis:
north stays, east -> -y, down -> -z) that turns uvms' NED world into meshcat's z-up world, followed
by a shift that puts the mission's centre at meshcat's origin (meshcat 0.3.2's orbit camera can
only turn about the origin). That node is the only place where the conversion happens: below it
every position, rotation and URDF placement is plain NED/FRD, as everywhere else in uvms.

The HTML page embeds meshcat's viewer (three.js included) and the scene as msgpack commands that
are decoded in the page itself: no network, no server. Playback uses meshcat's own animation
controls ("Open Controls" -> Animations -> play / pause / time slider); one second of animation is
one second of simulated time, and a small overlay reads meshcat's animation clock to show the
simulated time.
"""

from __future__ import annotations

import argparse
import atexit
import base64
import importlib.metadata
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation, AnimationClip
from meshcat.servers.tree import SceneTree, find_node, walk

from ..exceptions import ConfigError, OutputExistsError, UrdfError
from ..model.conventions import matrix_to_quat, quat_to_pin
from .results import (
    CORRUPT,
    check_log,
    check_writable,
    log_headers,
    log_member,
    make_folder,
    mission_object,
    mission_robots,
    summary_markers,
    write_output,
)

if TYPE_CHECKING:
    from ..model.payload import Payload

# The one NED -> meshcat (z-up) conversion: rotation of pi about x (north stays north, east -> -y,
# down -> -z, i.e. up is +z). Proper rotation, so nothing is mirrored.
NED_TO_MESHCAT = np.diag([1.0, -1.0, -1.0, 1.0])
ROOT = "uvms"  # meshcat node that carries NED_TO_MESHCAT; the whole scene lives below it

DEFAULT_FPS = 25.0
BACKGROUND_TOP = [58, 110, 165]  # the HTML page's background gradient, RGB 0-255 (water)
BACKGROUND_BOTTOM = [8, 22, 45]
# one per robot, in mission order: none of them the references' green, nor the sea's blue
TRACE_COLORS = [0x40E0FF, 0xE040FB, 0xFFB020, 0xFFFFFF, 0xFF5050, 0xB090FF, 0xFFFF60, 0x60FFD0]
P_COLOR = 0xFFFFFF
REF_COLOR = 0x5CFF5C
FLOOR_COLOR = 0x7D9BB3
FORCE_COLOR = 0xFF3030  # grasp-force arrows: red, unlike the yellow pipe and the robots' hulls
# Grasp-force arrows: 0.1 m per N. The transport mission's grasps carry a few N (up to about 7 N,
# ~10 N in a hard turn), i.e. arrows of 0.3 to 1 m next to its 2-m pipe: seen from the camera's
# distance, yet shorter than the pipe.
FORCE_SCALE = 0.1  # [m/N]
_ARROW_RADIUS, _HEAD_RADIUS, _HEAD_LENGTH = 0.03, 0.07, 0.15  # [m]
OBJECT = "object"  # the carried object's entry among the scene's bodies (log keys object.pos, ...)
_MAX_TRACE_PIECES = 300  # per robot in the HTML: pieces last 1 frame to 1 s of simulated time
_LIVE_TRACE_CHUNK = 100  # points per live trace segment (older segments are never resent)
_LIVE_CAPTION_PERIOD = 0.25  # [s wall] between live time-caption updates
_CYL_Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0],
                        [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])  # meshcat cylinder y -> URDF z
_E_Y = np.array([0.0, 1.0, 0.0])


def scene_root_transform(centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Transform of the scene's root node: NED -> meshcat z-up, with ``centre`` (NED) at the origin."""
    T = NED_TO_MESHCAT.copy()
    T[:3, 3] = -T[:3, :3] @ np.asarray(centre, dtype=float)
    return T


def ned_to_meshcat(p: np.ndarray, centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Points (..., 3) from NED to meshcat's world, as the root node places them on screen."""
    T = scene_root_transform(centre)
    return np.asarray(p, dtype=float) @ T[:3, :3].T + T[:3, 3]


# -- robot geometry ---------------------------------------------------------------------------------
def example_robot_data_share() -> Path | None:
    """The ``share`` folder that holds ``example-robot-data/`` (for ``package://`` URIs), if any."""
    candidates = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share"))))
    except importlib.metadata.PackageNotFoundError:
        pass
    # pinocchio lives in <prefix>/lib/pythonX.Y/site-packages/pinocchio with cmeel wheels
    candidates.append(Path(pin.__file__).resolve().parents[4] / "share")
    for c in candidates:
        if (c / "example-robot-data").is_dir():
            return c
    return None


def package_dirs(urdf_path: str | Path) -> list[str]:
    """Folders in which ``package://NAME/...`` mesh URIs of a URDF are looked up."""
    urdf = Path(urdf_path).resolve()
    dirs = [urdf.parent, urdf.parent.parent]
    share = example_robot_data_share()
    if share is not None:
        dirs.append(share)
    return [str(d) for d in dirs]


def visual_geometry(model: pin.Model, urdf_path: str | Path) -> pin.GeometryModel:
    """The URDF's visual geometry for ``model`` (built from the same URDF).

    Raises:
        UrdfError: Pinocchio cannot build it (e.g. a mesh file that cannot be found).
    """
    try:
        return pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL,
                                     package_dirs=package_dirs(urdf_path))
    except (ValueError, RuntimeError) as exc:
        raise UrdfError(urdf_path, "visual", "cannot load the visual geometry: "
                        f"{str(exc).strip().splitlines()[0] if str(exc).strip() else exc}") from None


def _rgb_int(rgba) -> int:
    r, g, b = (int(round(255 * float(np.clip(c, 0.0, 1.0)))) for c in rgba[:3])
    return (r << 16) + (g << 8) + b


def meshcat_shape(go: pin.GeometryObject):
    """Meshcat geometry for one pinocchio visual and the matrix from its frame to the shape's.

    Primitives map to meshcat primitives (a URDF cylinder runs along z, meshcat's along y);
    STL, OBJ and DAE files are embedded as they are, once per visual. Returns ``(None, None)``
    for what meshcat cannot show.
    """
    import coal

    g = go.geometry
    fix = np.eye(4)
    if go.meshPath and Path(go.meshPath).suffix.lower() in (".stl", ".obj", ".dae") \
            and Path(go.meshPath).is_file():
        ext = Path(go.meshPath).suffix.lower()
        loader = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}[ext]
        shape = loader.from_file(go.meshPath)
        fix = np.diag(np.append(np.asarray(go.meshScale, dtype=float), 1.0))
    elif isinstance(g, coal.Cylinder):
        shape, fix = mg.Cylinder(2.0 * g.halfLength, g.radius), _CYL_Y_TO_Z
    elif isinstance(g, coal.Capsule):
        shape, fix = mg.Cylinder(2.0 * (g.halfLength + g.radius), g.radius), _CYL_Y_TO_Z
    elif isinstance(g, coal.Box):
        shape = mg.Box([float(v) for v in 2.0 * g.halfSide])
    elif isinstance(g, coal.Sphere):
        shape = mg.Sphere(g.radius)
    elif isinstance(g, coal.Ellipsoid):
        shape = mg.Ellipsoid([float(v) for v in g.radii])
    else:
        return None, None
    return shape, fix


def _material(go: pin.GeometryObject) -> mg.MeshPhongMaterial:
    rgba = np.asarray(go.meshColor, dtype=float)
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return mg.MeshPhongMaterial(color=_rgb_int(rgba), opacity=opacity, transparent=opacity < 1.0)


class _Text(mg.Texture):
    """meshcat's ``_text`` canvas texture (drawn by the viewer itself)."""

    def __init__(self, text: str, font_size: int = 48, font_face: str = "sans-serif") -> None:
        super().__init__()
        self.text, self.font_size, self.font_face = text, font_size, font_face

    def lower(self, object_data):
        return {"uuid": self.uuid, "type": "_text", "text": self.text,
                "font_size": self.font_size, "font_face": self.font_face}


class _SpriteMaterial(mg.GenericMaterial):
    _type = "SpriteMaterial"


class _Sprite(mg.Object):
    _type = "Sprite"


# -- drawing targets --------------------------------------------------------------------------------
def _quat_xyzw(R: np.ndarray) -> list[float]:
    """meshcat's (three.js') quaternion order, x y z w, of a rotation matrix."""
    return [float(c) for c in quat_to_pin(matrix_to_quat(R))]


class _LiveTarget:
    """Pose writer that sends transforms to a meshcat visualizer now."""

    def __init__(self, vis: meshcat.Visualizer) -> None:
        self.vis = vis

    def put(self, path: str, R: np.ndarray, p: np.ndarray, scale=None) -> None:
        T = np.eye(4)
        T[:3, :3] = R if scale is None else R @ np.diag(scale)
        T[:3, 3] = p
        self.vis[path].set_transform(T)


class _AnimationTarget:
    """Pose writer that records keys of one animation frame (time in frames, may be fractional)."""

    def __init__(self, anim: Animation, fps: float) -> None:
        self.anim, self.fps, self.frame = anim, fps, 0.0
        self.base = meshcat.path.Path(("meshcat",))

    def clip(self, path: str) -> AnimationClip:
        key = self.base.append(path)
        if key not in self.anim.clips:
            self.anim.clips[key] = AnimationClip(fps=self.fps)
        return self.anim.clips[key]

    def put(self, path: str, R: np.ndarray, p: np.ndarray, scale=None) -> None:
        clip = self.clip(path)
        clip.set_property(self.frame, "position", "vector3", [float(v) for v in p])
        clip.set_property(self.frame, "quaternion", "quaternion", _quat_xyzw(R))
        if scale is not None:
            clip.set_property(self.frame, "scale", "vector3", [float(v) for v in scale])


# -- the scene --------------------------------------------------------------------------------------
def default_markers(keys) -> dict:
    """The markers of a log without a cooperation scheme's own list: the paper's P and L (an old
    results folder, or one written by hand), if the log has them."""
    m: dict = {"points": [], "lines": []}
    if "P" in keys:
        m["points"].append(["P", "P_d"])
        if "L" in keys:
            m["lines"].append({"key": "L", "key_d": "L_d", "at": "P", "at_d": "P_d"})
    return m


def marker_keys(markers: dict) -> list[str]:
    """Every log key the markers read (their values and anchors; robots' end effectors as
    ``R.ee_pos``, ``R.ee_pos_d``)."""
    keys = [k for pair in markers["points"] for k in pair]
    for line in markers["lines"]:
        keys += [line["key"], line["key_d"]]
        if "between" in line:
            keys += [f"{r}.{k}" for r in line["between"] for k in ("ee_pos", "ee_pos_d")]
        else:
            keys += [line["at"], line["at_d"]]
    return list(dict.fromkeys(keys))


def object_configuration(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """The carried object's free-flyer configuration(s) [p, quaternion x y z w] (Pinocchio
    layout) from its logged ``object.pos`` (..., 3) and scalar-first ``object.quat`` (..., 4)."""
    quat = np.asarray(quat, dtype=float)
    # quat_to_pin reorders the first axis: rows of a log go through it transposed
    return np.concatenate((np.asarray(pos, dtype=float), quat_to_pin(quat.T).T), axis=-1)


def grasp_keys(grasps: Iterable[str]) -> list[str]:
    """The log keys the grasp-force arrows of robots ``grasps`` read: where each starts (the end
    effector, which holds the grasp point) and the wrench on the object."""
    return [f"{r}.{k}" for r in grasps for k in ("ee_pos", "grasp_wrench")]


def view_keys(markers: dict, carried: bool, grasps: Iterable[str]) -> list[str]:
    """Every log key the 3-D view reads besides the robots' q: the markers', the carried
    object's pose (if ``carried``) and the grasp forces'."""
    obj = ["object.pos", "object.quat"] if carried else []
    return list(dict.fromkeys(marker_keys(markers) + obj + grasp_keys(grasps)))


def _along_y(vec: np.ndarray) -> tuple[np.ndarray, float]:
    """The rotation that turns meshcat's cylinder axis (y) along ``vec``, and its length."""
    vec = np.asarray(vec, dtype=float)
    length = float(np.linalg.norm(vec))
    R = (pin.Quaternion.FromTwoVectors(_E_Y, vec / length).toRotationMatrix()
         if length > 1e-9 else np.eye(3))
    return R, length


class _Scene:
    """Objects and per-frame poses of a mission scene, the same for the live view and the HTML.

    Args:
        robots: Name -> robot (anything with ``.model`` and ``.description.urdf_path``), in the
            mission's order (which picks the trace colours).
        markers: the cooperation schemes' markers (:meth:`CooperationScheme.markers
            <uvms.control.cooperation.base.CooperationScheme.markers>`): ``points``, pairs of
            log keys (actual, desired) drawn as spheres; ``lines``, each a log key of a vector and
            its reference, drawn as a cylinder centred at an anchor (``at``/``at_d`` log keys, or
            ``between`` two robots: the midpoint of their end effectors, actual or desired).
        payload: The carried object (a :class:`~uvms.model.payload.Payload`), or None. It is one
            more body entry, :data:`OBJECT`, drawn and posed like a robot from its configuration
            (:func:`object_configuration`).
        grasps: Robots whose grasp force on the object is drawn as an arrow (log keys
            :func:`grasp_keys`): from the end effector along the force, :data:`FORCE_SCALE` m per N.

    Raises:
        ConfigError: A robot is named like the object's entry, :data:`OBJECT`.
    """

    def __init__(self, robots: dict, markers: dict | None = None, payload: Payload | None = None,
                 grasps: Iterable[str] = ()) -> None:
        self.robots = dict(robots)
        self.markers = markers or {"points": [], "lines": []}
        self.grasps = list(grasps)
        self.models = dict(self.robots)  # every posed body: the robots, then the object
        if payload is not None:
            if OBJECT in self.robots:
                raise ConfigError("mission.yaml", f"robots.{OBJECT}", f"the 3-D view calls the carried "
                                  f"object '{OBJECT}': give the robot another name")
            self.models[OBJECT] = payload
        self.geom, self.bodies = {}, {}
        for name, robot in self.models.items():
            geom = visual_geometry(robot.model, robot.description.urdf_path)
            self.geom[name] = geom
            self.bodies[name] = sorted({go.parentJoint for go in geom.geometryObjects})

    def body_path(self, name: str, joint: int) -> str:
        group = f"robots/{name}" if name in self.robots else OBJECT  # the one other body: the object
        return f"{ROOT}/{group}/{self.models[name].model.names[joint]}"

    def force_path(self, robot: str) -> str:
        return f"{ROOT}/grasp_forces/{robot}"

    def keys(self) -> list[str]:
        """Every log key :meth:`pose` reads in ``values``."""
        return view_keys(self.markers, OBJECT in self.models, self.grasps)

    # static objects
    def load(self, vis: meshcat.Visualizer, lo: np.ndarray, hi: np.ndarray, floor_depth: float,
             view: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Create every object; ``lo``/``hi`` (NED) bound the mission (the floor spans it),
        ``view`` (lo, hi) what the camera frames at the start (default: the mission)."""
        v_lo, v_hi = (lo, hi) if view is None else view
        self.centre = 0.5 * (np.asarray(v_lo, dtype=float) + np.asarray(v_hi, dtype=float))
        vis[ROOT].set_transform(scene_root_transform(self.centre))
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        self._camera(vis, np.asarray(v_lo, dtype=float), np.asarray(v_hi, dtype=float))
        for name in self.models:
            geom = self.geom[name]
            for go in geom.geometryObjects:
                shape, fix = meshcat_shape(go)
                if shape is None:
                    continue
                node = vis[f"{self.body_path(name, go.parentJoint)}/{go.name}"]
                node.set_object(shape, _material(go))
                node.set_transform(go.placement.homogeneous @ fix)
        self._floor(vis, lo, hi, floor_depth)
        vis[f"{ROOT}/ned_axes"].set_object(mg.triad(1.0))
        self._load_arrows(vis)
        ref = {"opacity": 0.45, "transparent": True}
        for key, key_d in self.markers["points"]:
            vis[f"{ROOT}/{key}"].set_object(mg.Sphere(0.07), mg.MeshPhongMaterial(color=P_COLOR))
            vis[f"{ROOT}/{key_d}"].set_object(mg.Sphere(0.11), mg.MeshPhongMaterial(color=REF_COLOR, **ref))
        # lines: cylinders of unit length along y, stretched to |L| by their node's scale
        for line in self.markers["lines"]:
            vis[f"{ROOT}/{line['key']}"].set_object(mg.Cylinder(1.0, 0.025),
                                                    mg.MeshPhongMaterial(color=P_COLOR))
            vis[f"{ROOT}/{line['key_d']}"].set_object(mg.Cylinder(1.0, 0.045), mg.MeshPhongMaterial(
                color=REF_COLOR, opacity=0.35, transparent=True))

    def _load_arrows(self, vis) -> None:
        """The grasp-force arrows: a shaft of unit length along y, stretched by its node's scale,
        and a cone head (meshcat has no arrow primitive)."""
        for r in self.grasps:
            material = mg.MeshPhongMaterial(color=FORCE_COLOR)
            vis[f"{self.force_path(r)}/shaft"].set_object(mg.Cylinder(1.0, _ARROW_RADIUS), material)
            vis[f"{self.force_path(r)}/head"].set_object(
                mg.Cylinder(_HEAD_LENGTH, radiusTop=0.0, radiusBottom=_HEAD_RADIUS), material)

    def _camera(self, vis, lo: np.ndarray, hi: np.ndarray) -> None:
        """Orbit camera about the centre of what it frames (the origin), from the south-east,
        above, at a distance that fills most of the view with it (a 0.8-m ROV as a 40-m
        formation: fov 50 deg spans 0.93 d at distance d)."""
        extent = float(max(np.max(hi - lo), 0.5))
        offset_ned = (1.3 * extent + 1.0) * np.array([-0.62, 0.55, -0.56])
        offset = NED_TO_MESHCAT[:3, :3] @ offset_ned
        cam = mg.PerspectiveCamera(fov=50, near=0.05, far=max(500.0, 20.0 * extent))
        vis["/Cameras/default/rotated"].set_object(cam)
        # the camera sits in meshcat's y-up "rotated" frame: world (x, y, z) = rotated (x, -z, y)
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])])

    def _floor(self, vis, lo: np.ndarray, hi: np.ndarray, depth: float) -> None:
        span = float(np.max(hi[:2] - lo[:2]))
        step = 1.0 if span < 60.0 else 5.0
        x0, y0 = np.floor(lo[:2] / step - 4) * step
        x1, y1 = np.ceil(hi[:2] / step + 4) * step
        seg = []
        for x in np.arange(x0, x1 + 0.5 * step, step):
            seg += [[x, y0, depth], [x, y1, depth]]
        for y in np.arange(y0, y1 + 0.5 * step, step):
            seg += [[x0, y, depth], [x1, y, depth]]
        pts = np.array(seg, dtype=np.float32).T
        vis[f"{ROOT}/sea_floor"].set_object(mg.LineSegments(
            mg.PointsGeometry(pts), mg.LineBasicMaterial(color=FLOOR_COLOR)))
        self.floor_step = step

    # per frame
    def _placements(self, name: str, q: np.ndarray) -> list[pin.SE3]:
        """Every joint's placement in NED at q (joint 0, the universe, at the origin), from the
        robot's own kinematics (the loop's)."""
        R, p = self.models[name].body_placements(np.asarray(q, dtype=float))
        return [pin.SE3.Identity()] + [pin.SE3(R[i], p[i]) for i in range(len(p))]

    def extent_points(self, name: str, q: np.ndarray) -> np.ndarray:
        """Corners (NED) of boxes around each of the robot's visuals at q, for framing the view."""
        oMi = self._placements(name, q)
        pts = [oMi[1].translation] if len(oMi) > 1 else [np.zeros(3)]
        for go in self.geom[name].geometryObjects:
            g = go.geometry
            g.computeLocalAABB()
            scale = np.asarray(go.meshScale, dtype=float)
            oMg = oMi[go.parentJoint] * go.placement
            c = oMg.act(np.asarray(g.aabb_center, dtype=float) * scale)
            r = float(g.aabb_radius) * float(np.max(np.abs(scale)))
            pts += [c - r, c + r]
        return np.array(pts).reshape(-1, 3)

    def pose(self, target, qs: dict, values: dict | None = None) -> None:
        """Place robots and the object (``qs``: configurations in Pinocchio layout, the object's
        under :data:`OBJECT`), the markers and the grasp forces (``values``: log key -> NED vector
        at this instant; a missing or non-finite one is not moved)."""
        for name, q in qs.items():
            oMi = self._placements(name, q)
            for j in self.bodies[name]:
                M = oMi[j]
                target.put(self.body_path(name, j), M.rotation, M.translation)
        values = values or {}

        def ok(*keys):
            return all(k in values and np.all(np.isfinite(values[k])) for k in keys)

        for pair in self.markers["points"]:
            for key in pair:
                if ok(key):
                    target.put(f"{ROOT}/{key}", np.eye(3), values[key])
        for line in self.markers["lines"]:
            for key, which in ((line["key"], "ee_pos"), (line["key_d"], "ee_pos_d")):
                if "between" in line:
                    ends = [f"{r}.{which}" for r in line["between"]]
                else:
                    ends = [line["at"] if which == "ee_pos" else line["at_d"]]
                if ok(key, *ends):
                    centre = np.mean([values[e] for e in ends], axis=0)
                    R, length = _along_y(values[key])
                    target.put(f"{ROOT}/{key}", R, centre, scale=[1.0, max(length, 1e-6), 1.0])
        for r in self.grasps:
            if ok(f"{r}.ee_pos", f"{r}.grasp_wrench"):
                self._pose_arrow(target, r, values[f"{r}.ee_pos"], values[f"{r}.grasp_wrench"][:3])

    def _pose_arrow(self, target, robot: str, at: np.ndarray, force: np.ndarray) -> None:
        """The grasp-force arrow from ``at`` along ``force``, FORCE_SCALE m per N tip included;
        below one head's length the head shrinks with it (no force, no arrow)."""
        R, length = _along_y(FORCE_SCALE * np.asarray(force, dtype=float))
        direction = R[:, 1]
        head = min(1.0, length / _HEAD_LENGTH)  # the head's scale
        shaft = length - head * _HEAD_LENGTH
        at = np.asarray(at, dtype=float)
        target.put(f"{self.force_path(robot)}/shaft", R, at + 0.5 * shaft * direction,
                   scale=[1.0, max(shaft, 1e-6), 1.0])
        target.put(f"{self.force_path(robot)}/head", R, at + (length - 0.5 * head * _HEAD_LENGTH) * direction,
                   scale=[max(head, 1e-6)] * 3)


def _trace_object(points: np.ndarray, color: int) -> mg.Line:
    return mg.Line(mg.PointsGeometry(np.asarray(points, dtype=np.float32).T),
                   mg.LineBasicMaterial(color=color))


# -- recording to HTML ------------------------------------------------------------------------------
class _RecordingWindow:
    """A stand-in for meshcat's ViewerWindow that keeps the scene instead of sending it.

    It keeps the same tree the meshcat server keeps (:mod:`meshcat.servers.tree`), so that the
    page replays exactly what a server would have replayed; floats are packed in single precision.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.animation: bytes | None = None

    def send(self, command) -> None:
        data = command.lower()
        packed = umsgpack.packb(data, force_float_precision="single")
        path = [p for p in data.get("path", "").split("/") if p]
        kind = data["type"]
        if kind == "set_animation":
            self.animation = packed
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def commands(self) -> list[bytes]:
        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)  # last: its targets exist by then
        return out


def _meshcat_js() -> str:
    dist = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return dist.read_text(encoding="utf-8")


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; background: linear-gradient({bg_top}, {bg_bottom}); }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#uvms-caption {{ position: absolute; left: 10px; top: 10px; padding: 6px 10px; color: #fff;
  background: rgba(0, 0, 0, 0.4); font: 14px sans-serif; pointer-events: none; }}
#uvms-time {{ font: bold 20px monospace; }}
#uvms-caption span.sw {{ display: inline-block; width: 12px; height: 12px; margin-right: 5px;
  vertical-align: middle; border: 1px solid #000; }}
#uvms-controls {{ position: absolute; left: 50%; bottom: 14px; transform: translateX(-50%);
  width: min(720px, 90vw); display: flex; gap: 10px; align-items: center; padding: 6px 10px;
  background: rgba(0, 0, 0, 0.45); color: #fff; font: 14px sans-serif; border-radius: 6px; }}
#uvms-play {{ font: bold 14px sans-serif; width: 70px; cursor: pointer; }}
#uvms-slider {{ flex: 1; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="uvms-caption"><div id="uvms-time">t = 0.00 s</div>{legend}</div>
<div id="uvms-controls"><button id="uvms-play" type="button">play</button>
<input id="uvms-slider" type="range" min="0" max="{duration}" step="any" value="0">
<span id="uvms-clock">0.0 s</span></div>
<script>
{meshcat_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var k = 0; k < commands.length; k++) {{
    var s = atob(commands[k]);
    var bytes = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) {{ bytes[i] = s.charCodeAt(i); }}
    viewer.handle_command_bytearray(bytes);
  }}
  var t0 = {t0}, t1 = {t1}, duration = {duration};
  var label = document.getElementById("uvms-time");
  var button = document.getElementById("uvms-play");
  var slider = document.getElementById("uvms-slider");
  var clock = document.getElementById("uvms-clock");
  var a = viewer.animator, dragging = false;
  button.onclick = function () {{
    if (a.playing) {{ a.pause(); }}
    else {{ if (a.time >= duration - 1e-6) {{ a.seek(0); }} a.play(); }}
  }};
  slider.oninput = function () {{ dragging = true; a.pause(); a.seek(parseFloat(slider.value)); }};
  slider.onchange = function () {{ dragging = false; }};
  if ({autoplay}) {{ a.play(); }}
  function tick() {{
    var time = (a && a.time) ? a.time : 0;
    if (a.playing && time >= duration) {{ a.pause(); }}  // the end: the button offers to replay
    var t = t0 + time;
    label.textContent = "t = " + t.toFixed(2) + " s / " + t1.toFixed(1) + " s";
    clock.textContent = t.toFixed(1) + " s";
    button.textContent = a.playing ? "pause" : (time >= duration - 1e-6 ? "replay" : "play");
    if (!dragging) {{ slider.value = time; }}
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>
</html>
"""


def _legend(names: list[str], floor_depth: float, floor_step: float, markers: dict | None = None,
            grasps: Iterable[str] = ()) -> str:
    def swatch(c: int) -> str:
        return f'<span class="sw" style="background:#{c:06x}"></span>'

    rows = [f"{swatch(TRACE_COLORS[i % len(TRACE_COLORS)])}{name}: end-effector trace"
            for i, name in enumerate(names)]
    markers = markers or {"points": [], "lines": []}
    pts = [p[0] for p in markers["points"]]
    lines = [ln["key"] for ln in markers["lines"]]
    if pts or lines:  # the cooperation schemes' markers, and only those
        between = " (from end effector to end effector)" if lines else ""
        rows.append(f"{swatch(P_COLOR)}{' and '.join(filter(None, [', '.join(pts), ', '.join(lines)]))}"
                    f"{between}")
        refs = [p[1] for p in markers["points"]] + [ln["key_d"] for ln in markers["lines"]]
        rows.append(f"{swatch(REF_COLOR)}references {' and '.join(refs)}")
    grasps = list(grasps)
    if grasps:
        rows.append(f"{swatch(FORCE_COLOR)}grasp forces on the object ({', '.join(grasps)}): arrows from "
                    f"the end effectors, {FORCE_SCALE:g} m per N")
    rows.append(f"sea-floor grid: {floor_step:g} m squares at {floor_depth:g} m depth; "
                "axes at the NED origin (red N, green E, blue down)")
    rows.append("play, pause and the time slider at the bottom; drag to orbit, scroll to zoom")
    return "".join(f"<div>{r}</div>" for r in rows)


def _html_page(window: _RecordingWindow, title: str, legend: str, t0: float, t1: float,
               autoplay: bool = True) -> str:
    cmds = [base64.b64encode(c).decode("ascii") for c in window.commands()]
    return _PAGE.format(title=title, legend=legend, meshcat_js=_meshcat_js(),
                        bg_top="rgb({}, {}, {})".format(*BACKGROUND_TOP),
                        bg_bottom="rgb({}, {}, {})".format(*BACKGROUND_BOTTOM),
                        commands="[\n" + ",\n".join(json.dumps(c) for c in cmds) + "]",
                        t0=json.dumps(float(t0)), t1=json.dumps(float(t1)),
                        duration=json.dumps(float(t1 - t0)), autoplay="true" if autoplay else "false")


# -- results folder ---------------------------------------------------------------------------------
def _log_array(log, log_path: Path, key: str, shape_tail: tuple, n: int | None) -> np.ndarray:
    return log_member(log, log_path, key, shape_tail, n).astype(float)


def _fill_nan(a: np.ndarray) -> np.ndarray | None:
    """Rows with NaN take the nearest finite row; None when no row is finite."""
    ok = np.all(np.isfinite(a), axis=1)
    if not ok.any():
        return None
    if ok.all():
        return a
    idx = np.where(ok)[0]
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(a))), 0, len(idx) - 1)]
    return a[nearest]


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Log samples nearest to a grid of ``fps`` frames per simulated second (unique, sorted)."""
    t = np.asarray(t, dtype=float)
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    grid = t[0] + np.arange(n) / fps
    i = np.clip(np.searchsorted(t, grid), 1, len(t) - 1) if len(t) > 1 else np.zeros(n, int)
    if len(t) > 1:
        i = np.where(np.abs(t[i - 1] - grid) <= np.abs(t[i] - grid), i - 1, i)
    return np.unique(np.append(i, len(t) - 1))


def _markers(results_dir: Path, keys) -> dict:
    """The cooperation schemes' markers from summary.json, or :func:`default_markers`; only
    those whose log keys the log has."""
    specs = summary_markers(results_dir) or []
    m: dict = {"points": [], "lines": []}
    for spec in specs or [default_markers(keys)]:
        m["points"] += [p for p in spec.get("points", []) if all(k in keys for k in p)]
        m["lines"] += [ln for ln in spec.get("lines", [])
                       if all(k in keys for k in marker_keys({"points": [], "lines": [ln]}))]
    return m


def _read_results(results_dir: Path):
    """Robots, times, the markers and their log arrays (NaN rows filled from the nearest finite
    one; the grasp forces' too), configurations (the carried object's under :data:`OBJECT`),
    end-effector positions and the carried object (``(payload, grasps)`` or None)."""
    log_path = results_dir / "log.npz"
    robots = mission_robots(results_dir)
    carried = mission_object(results_dir)
    try:
        return *_read_log_file(results_dir, log_path, robots, carried), carried
    except ConfigError:  # a check of the log's own: named already
        raise
    except CORRUPT as exc:
        raise ConfigError(log_path, "", f"unreadable log ({type(exc).__name__}: {exc}); run the mission "
                          "again") from None


def _read_log_file(results_dir: Path, log_path: Path, robots: dict,
                   carried: tuple[Payload, dict[str, str]] | None = None):
    if not log_path.is_file():
        raise ConfigError(results_dir, "", "no log.npz in this folder (is it a uvms results folder?)")
    grasps = list(carried[1]) if carried is not None else []
    check_log(log_path, log_headers(log_path))  # the members' shapes, as every reader checks them
    with np.load(log_path) as log:
        t = _log_array(log, log_path, "t", (), None)
        n = len(t)
        if n == 0:
            raise ConfigError(log_path, "t", "expected at least one sample")
        markers = _markers(results_dir, set(log.files))
        values = {k: _log_array(log, log_path, k, (3,), n) for k in marker_keys(markers)}
        wrenches = [f"{r}.grasp_wrench" for r in grasps]
        values |= {k: _log_array(log, log_path, k, (6,), n) for k in wrenches}
        qs = {name: _log_array(log, log_path, f"{name}.q", (r.nq,), n) for name, r in robots.items()}
        if carried is not None:  # one more body, posed like a robot
            qs[OBJECT] = object_configuration(_log_array(log, log_path, "object.pos", (3,), n),
                                              _log_array(log, log_path, "object.quat", (4,), n))
        ee = {name: (_log_array(log, log_path, f"{name}.ee_pos", (3,), n)
                     if f"{name}.ee_pos" in log.files else None) for name in robots}
    for name, r in robots.items():
        if ee[name] is None:
            ee[name] = np.array([r.end_effector_pose(q)[0] if np.all(np.isfinite(q)) else np.full(3, np.nan)
                                 for q in qs[name]])
    values |= {f"{r}.ee_pos": ee[r] for r in grasps}  # the grasp point: where the arrow starts
    values = {k: a for k, a in ((k, _fill_nan(a)) for k, a in values.items()) if a is not None}
    return robots, t, markers, values, qs, ee


def write_html(results_dir: str | Path, out: str | Path | None = None, fps: float = DEFAULT_FPS,
               force: bool = False, autoplay: bool = True) -> Path:
    """Write the mission of a results folder as one self-contained, animated HTML page.

    Args:
        results_dir: Folder with ``log.npz`` and ``mission.yaml`` (see the module docstring).
        out: Output file; default ``results_dir/mission.html``.
        fps: Animation frames per simulated second (the log is sampled at its nearest samples).
        force: Replace an existing output file.
        autoplay: Start playing when the page opens (the page has play/pause and a slider).

    Returns:
        The path written.

    Raises:
        ConfigError: The log or mission is missing, or names robots or arrays that are not there.
        OutputExistsError: ``out`` exists and ``force`` is false.
    """
    results_dir = Path(results_dir)
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise ConfigError("--fps", "", f"expected a positive frame rate, found {fps}")
    if not results_dir.is_dir():
        raise ConfigError(results_dir, "", "missing: no such results folder")
    if not (results_dir / "log.npz").is_file():
        raise ConfigError(results_dir / "log.npz", "", "missing: the results folder has no simulation "
                          "log (`uvms run` writes it)")
    out = Path(out) if out is not None else results_dir / "mission.html"
    if out.exists() and not out.is_dir() and not force:
        raise OutputExistsError(f"{out} exists; use --force to replace it")
    check_writable(out)  # before the work: a page of megabytes, then a write that fails
    robots, t, markers, values, qs, ee, carried = _read_results(results_dir)
    payload, grasps = carried if carried is not None else (None, {})

    # frames: the samples nearest to the frame grid, where every robot's state (and the object's)
    # is finite (a run that diverged ends in NaN)
    idx = frame_indices(t, fps)
    idx = idx[np.all([np.all(np.isfinite(q[idx]), axis=1) for q in qs.values()], axis=0)]
    if idx.size == 0:
        raise ConfigError(results_dir / "log.npz", "", "no sample with finite robot configurations")
    frames = (t[idx] - t[0]) * fps

    def state(i: int):
        return {name: q[i] for name, q in qs.items()}, {k: a[i] for k, a in values.items()}

    # what must be in view: the robots' and the object's visuals over the mission, end effectors,
    # the points
    scene = _Scene(robots, markers, payload, grasps)
    pts = [ee[name][idx] for name in robots] + [values[k][idx] for p in markers["points"] for k in p
                                                if k in values]
    for name in qs:
        pts += [scene.extent_points(name, qs[name][i]) for i in idx[:: max(1, len(idx) // 200)]]
    pts = np.vstack(pts)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    floor_depth = float(np.ceil(hi[2] + 1.0 + max(0.05 * float(np.max(hi - lo)), 1.0)))

    # the camera frames the robots as they start (a small robot moving far is not a speck)
    start = np.vstack([scene.extent_points(name, qs[name][idx[0]]) for name in qs])
    start = start[np.all(np.isfinite(start), axis=1)]
    view = (start.min(axis=0), start.max(axis=0)) if start.size else None

    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene.load(vis, lo, hi, floor_depth, view)
    vis["/Background"].set_property("visible", False)  # the page's own gradient shows through
    anim = Animation(default_framerate=fps)
    target = _AnimationTarget(anim, fps)
    for i, frame in zip(idx, frames, strict=True):
        target.frame = float(frame)
        q, v = state(i)
        scene.pose(target, q, v)
    q, v = state(idx[0])
    scene.pose(_LiveTarget(vis), q, v)  # the static scene, shown before playback: the first frame
    # traces: pieces that appear when playback reaches their end (three.js cannot animate a line's
    # length); before playback every piece shows, i.e. the whole mission
    piece = int(np.clip(round(frames[-1] / _MAX_TRACE_PIECES), 1, round(fps)))
    for k, name in enumerate(robots):
        color = TRACE_COLORS[k % len(TRACE_COLORS)]
        for c, start in enumerate(range(0, len(idx) - 1, piece)):
            stop = min(start + piece, len(idx) - 1)
            path = f"{ROOT}/traces/{name}/{c}"
            vis[path].set_object(_trace_object(ee[name][idx[start:stop + 1]], color))
            clip = target.clip(path)
            if frames[stop] > 0:
                clip.set_property(0.0, "visible", "boolean", False)
            clip.set_property(float(frames[stop]), "visible", "boolean", True)
    vis.set_animation(anim, play=False, repetitions=1)

    page = _html_page(window, f"uvms mission: {results_dir.resolve().name}",
                      _legend(list(robots), floor_depth, scene.floor_step, markers, list(grasps)),
                      t[0], t[idx[-1]], autoplay)
    make_folder(out.parent)
    return write_output(out, lambda p: p.write_text(page, encoding="utf-8"))


# -- live view --------------------------------------------------------------------------------------
def _serve_local() -> None:
    """Run meshcat's zmq/websocket bridge with its web server bound to 127.0.0.1 only.

    meshcat's own server binds its zmq socket to 127.0.0.1 but lets tornado listen on every
    interface; this one listens on the loopback interface alone.
    """
    import tornado.web
    from meshcat.servers import zmqserver as zs

    class LocalApp(tornado.web.Application):
        def listen(self, port, address="127.0.0.1", **kwargs):
            return super().listen(port, address="127.0.0.1", **kwargs)

    class LocalBridge(zs.ZMQWebSocketBridge):
        def make_app(self):  # meshcat's routes, on a loopback-only application
            return LocalApp([
                (r"/static/(.*)", zs.StaticFileHandlerNoCache,
                 {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}),
                (r"/", zs.WebSocketHandler, {"bridge": self})])

    bridge = LocalBridge(host="127.0.0.1")
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


class LiveView:
    """Stream a running simulation to a local meshcat server (127.0.0.1 only).

    The server is started as a child process and stopped by :meth:`close` (or at exit). Calls to
    :meth:`update` faster than ``fps`` per wall-clock second are dropped, so the simulation can
    call it every step.

    Args:
        robots: Name -> :class:`~uvms.model.robot.Robot`, in the mission's order.
        fps: Most frames drawn per wall-clock second.
        open_browser: Open the viewer's page in the default browser.
        markers: The cooperation schemes' markers (see :class:`_Scene`).
        payload: The carried object (:class:`~uvms.model.payload.Payload`), or None; posed from
            the ``object.pos`` and ``object.quat`` values :meth:`update` gets.
        grasps: Robots holding the object, whose grasp forces are drawn (``R.ee_pos`` and
            ``R.grasp_wrench`` values).

    Attributes:
        keys: Every log key :meth:`update` draws from its ``values``.
    """

    def __init__(self, robots: dict, fps: float = DEFAULT_FPS, open_browser: bool = False,
                 markers: dict | None = None, payload: Payload | None = None,
                 grasps: Iterable[str] = ()) -> None:
        if not (fps > 0):
            raise ConfigError("--fps", "", f"expected a positive frame rate, found {fps}")
        self.fps = float(fps)
        self.scene = _Scene(robots, markers, payload, grasps)
        self.keys = self.scene.keys()
        env = dict(os.environ)  # the child imports this very package, installed or not
        paths = [str(Path(__file__).resolve().parents[2]), env.get("PYTHONPATH", "")]
        env["PYTHONPATH"] = os.pathsep.join(p for p in paths if p)
        self._server = subprocess.Popen(
            [sys.executable, "-u", "-m", "uvms.app.viewer", "--serve"], env=env,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True)
        atexit.register(self.close)
        zmq_url = self._read_url("zmq_url=")
        self.url = self._read_url("web_url=")
        self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        self._target = _LiveTarget(self.vis)
        self._loaded = False
        self._last_draw = -np.inf
        self._last_caption = -np.inf
        self._traces = {name: [] for name in self.scene.robots}
        self._chunks = {name: 0 for name in self.scene.robots}
        self.frames_drawn = 0
        if open_browser:
            self.vis.open()

    def _read_url(self, prefix: str) -> str:
        while True:
            line = self._server.stdout.readline().decode("utf-8", "replace").strip()
            if line.startswith(prefix):
                return line[len(prefix):]
            if not line and self._server.poll() is not None:
                raise RuntimeError("the meshcat server exited before it started")

    def update(self, t: float, qs: dict, values: dict | None = None) -> bool:
        """Draw the state at simulated time ``t`` unless the last frame is too recent.

        Args:
            t: Simulated time [s].
            qs: Robot name -> configuration (Pinocchio layout).
            values: the log keys :attr:`keys` -> NED vectors at t (see :class:`_Scene`; the
                object's attitude ``object.quat`` scalar first, as logged).

        Returns:
            Whether a frame was drawn.
        """
        now = time.monotonic()
        if self._server.poll() is not None or now - self._last_draw < 1.0 / self.fps:
            return False  # closed, or too soon after the last frame
        self._last_draw = now
        qs = {name: np.asarray(q, dtype=float) for name, q in qs.items()}
        values = values or {}
        bodies = dict(qs)  # the robots, and the object when its pose is known
        if OBJECT in self.scene.models and all(np.all(np.isfinite(values.get(k, np.nan)))
                                               for k in ("object.pos", "object.quat")):
            bodies[OBJECT] = object_configuration(values["object.pos"], values["object.quat"])
        if not self._loaded:
            self._load(bodies, values)
        self.scene.pose(self._target, bodies, values)
        self._update_traces(qs)
        if now - self._last_caption >= _LIVE_CAPTION_PERIOD:
            self._last_caption = now
            self._caption(t)
        self.frames_drawn += 1
        return True

    def _load(self, qs: dict, values: dict) -> None:
        pts = [self.scene.extent_points(name, q) for name, q in qs.items()]
        pts += [np.reshape(values[k], (1, 3)) for p in self.scene.markers["points"] for k in p if k in values]
        pts = np.vstack(pts)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if pts.size == 0:
            pts = np.zeros((1, 3))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = 0.5 * (lo + hi)
        self._caption_at = np.array([centre[0], centre[1], lo[2] - 1.5])  # above the robots
        # the mission's extent is unknown yet: a view and floor with room around the start
        self.scene.load(self.vis, lo - 2.0, hi + 2.0, float(np.ceil(hi[2] + 3.0)))
        self._loaded = True

    def _update_traces(self, qs: dict) -> None:
        for k, (name, q) in enumerate(qs.items()):
            r = self.scene.robots[name]
            trace = self._traces[name]
            if not np.all(np.isfinite(q)):
                continue
            trace.append(r.end_effector_pose(q)[0])
            chunk = self._chunks[name]
            start = chunk * _LIVE_TRACE_CHUNK
            pts = np.array(trace[max(start - 1, 0):])
            if len(pts) >= 2:
                self.vis[f"{ROOT}/traces/{name}/{chunk}"].set_object(
                    _trace_object(pts, TRACE_COLORS[k % len(TRACE_COLORS)]))
            if len(trace) - start >= _LIVE_TRACE_CHUNK:
                self._chunks[name] += 1

    def _caption(self, t: float) -> None:
        sprite = _Sprite(mg.Box([1.0, 1.0, 1.0]),  # a sprite ignores its geometry
                         _SpriteMaterial(map=_Text(f"t = {t:.1f} s"), transparent=True))
        node = self.vis[f"{ROOT}/caption"]
        node.set_object(sprite)
        T = np.diag([3.0, 3.0, 3.0, 1.0])
        T[:3, 3] = self._caption_at
        node.set_transform(T)

    def close(self) -> None:
        """Stop the meshcat server this view started."""
        if self._server.poll() is None:
            self._server.terminate()
            try:
                self._server.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._server.kill()
                self._server.wait()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# -- command line -----------------------------------------------------------------------------------
def _view(args: argparse.Namespace) -> int:
    # the folder's own recording is derived from its log: replaced without --force
    path = write_html(args.dir, out=args.out, fps=args.fps, force=args.force or args.out is None,
                      autoplay=not args.paused)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


def register_cli(subparsers) -> None:
    """Add ``uvms view DIR [--force] [--fps F] [--out FILE]``."""
    p = subparsers.add_parser("view", help="write a results folder's mission as one HTML animation")
    p.add_argument("dir", help="results folder (log.npz and mission.yaml)")
    p.add_argument("--out", default=None, help="output file (default DIR/mission.html)")
    p.add_argument("--fps", type=float, default=DEFAULT_FPS,
                   help=f"animation frames per simulated second (default {DEFAULT_FPS:g})")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out file (DIR/mission.html is always replaced)")
    p.add_argument("--paused", action="store_true", help="open the page paused at t = 0 (default: it plays)")
    p.set_defaults(func=_view)


if __name__ == "__main__" and sys.argv[1:] == ["--serve"]:
    _serve_local()
