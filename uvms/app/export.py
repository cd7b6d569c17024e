"""``uvms export DIR --format csv|mcap``: a results folder in the formats other tools open.

**CSV**: ``<robot>.csv`` per robot and ``mission.csv`` (time, current, cooperation signals), each
with one header row of named columns with units, ``t [s]``, ``phoenix.u (surge) [m/s]``,
``phoenix.q.quat_eta [-]``. Every standalone quaternion is scalar first: the base quaternion of
``q``, stored in Pinocchio's (x, y, z, w) inside the log, is exported as eta, eps1, eps2, eps3.

**MCAP** (ROS 2's bag format; Foxglove, PlotJuggler, Rerun open it), with Foxglove schemas
through ``foxglove-sdk``:

* ``/tf`` (``foxglove.FrameTransforms``): every URDF link of every robot (``<robot>/<link>``), its
  end effector and end-effector reference, and a cooperation's operation point
  (``cooperation/P``, ``cooperation/P_d``), in the world frame ``ned``, per logged sample;
* ``/scene`` (``foxglove.SceneUpdate``): each robot's visual geometry attached to its body frames,
  primitives as primitives and STL/DAE meshes embedded; once, at t = 0;
* per robot, JSON channels with a JSON schema (Foxglove's Plot panel reads their fields):
  ``/<robot>/end_effector`` (position and reference [m], attitude and reference as scalar-first
  quaternions, position error [m] and attitude error [deg]), ``/<robot>/actuators`` (u and
  u_cmd per actuator [N, Nm], tau [N, Nm]), ``/<robot>/state`` (base position [m], rpy [rad],
  joints [rad], zeta), ``/<robot>/controller`` (what the controller logs: sigma, k1; integral);
* ``/mission`` (JSON): the current and every cooperation signal.

Timestamps are the simulated time from 0 (``log_time`` = t in ns).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import OutputExistsError, UvmsError
from ..model.conventions import matrix_to_quat, quat_from_pin
from .results import (
    check_writable,
    log_member,
    make_folder,
    mission_robots,
    output_error,
    read_results,
    write_output,
)

XYZ = ("x", "y", "z")
QUAT = ("eta", "eps1", "eps2", "eps3")


def _dof_units(info: dict) -> list[str]:
    n = len(info["dof_names"]) - 6
    return ["m/s"] * 3 + ["rad/s"] * 3 + ["rad/s"] * n


def _force_units(info: dict) -> list[str]:
    return ["N"] * 3 + ["Nm"] * 3 + ["Nm"] * (len(info["dof_names"]) - 6)


def _actuator_units(info: dict) -> list[str]:
    return ["Nm" if a.startswith("joint ") else "N" for a in info["actuator_names"]]


def robot_columns(key: str, width: int, info: dict) -> list[tuple[str, str]]:
    """(component name, unit) of each column of a robot's log key ``key`` (after its prefix)."""
    dofs, joints = info["dof_names"], list(info["joint_limits_deg"])
    short = [d.split(" ")[0] for d in dofs]
    if key in ("q", "q_measured"):
        return ([(f"p_{c}", "m") for c in XYZ] + [(f"quat_{c}", "-") for c in QUAT]
                + [(j, "rad") for j in joints])
    if key in ("v", "v_measured", "zeta_d"):
        return list(zip(dofs, _dof_units(info), strict=True))
    if key in ("tau_c", "tau"):
        names = ["X", "Y", "Z", "K", "M", "N"] + joints
        return list(zip(names, _force_units(info), strict=True))
    if key in ("u", "u_cmd"):
        return list(zip(info["actuator_names"], _actuator_units(info), strict=True))
    if key == "xi_err":
        return ([(f"p_{c}", "m") for c in XYZ] + [(f"eps{i}", "-") for i in (1, 2, 3)]
                + [(j, "rad") for j in joints])
    if key in ("ee_pos", "ee_pos_d"):
        return [(c, "m") for c in XYZ]
    if key in ("ee_quat", "ee_quat_d"):
        return [(c, "-") for c in QUAT]
    if key == "rpy":
        return [("roll", "rad"), ("pitch", "rad"), ("yaw", "rad")]
    if key == "grasp_wrench":  # on the carried object, NED axes, about the grasp point
        return [(f"F_{c}", "N") for c in XYZ] + [(f"M_{c}", "Nm") for c in XYZ]
    if key == "sigma" and width == len(dofs):
        return list(zip(short, _dof_units(info), strict=True))
    if key in ("k1", "integral", "frozen") and width == len(dofs):
        return [(s, "-") for s in short]
    return [(f"{i}", "") for i in range(width)]


def mission_columns(key: str, width: int) -> list[tuple[str, str]]:
    if key == "current":
        return [("north", "m/s"), ("east", "m/s"), ("down", "m/s")]
    if key in ("object.quat", "object.quat_d"):
        return [(c, "-") for c in QUAT]
    if key == "object.nu":
        return [(c, "m/s") for c in ("u", "v", "w")] + [(c, "rad/s") for c in ("p", "q", "r")]
    if key in ("constraint_error", "constraint_angle"):  # one column per grasp
        return [(f"grasp{i}", "m" if key == "constraint_error" else "rad") for i in range(width)]
    if key == "internal_force":  # one column per pair of grasps
        return [(f"pair{i}", "N") for i in range(width)]
    if width == 3:
        return [(c, "m") for c in XYZ]
    return [(f"{i}", "") for i in range(width)]


def _as_exported(key: str, a: np.ndarray) -> np.ndarray:
    """A robot's ``q`` with its base quaternion scalar first (Pinocchio stores x, y, z, w)."""
    if key.split(".")[-1] in ("q", "q_measured"):
        a = a.copy()
        a[:, 3:7] = quat_from_pin(a[:, 3:7])
    return a


def _header(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def _write_csv(path: Path, t: np.ndarray, columns: list[tuple[str, np.ndarray, list]]) -> None:
    names = ["t [s]"] + [_header(f"{key}.{c}" if c else key, u) for key, _, cols in columns for c, u in cols]
    data = np.column_stack([t] + [a.reshape(len(t), -1) for _, a, _ in columns])

    def write(p: Path) -> None:
        with open(p, "w") as f:
            f.write(",".join(f'"{n}"' for n in names) + "\n")
            np.savetxt(f, data, delimiter=",", fmt="%.10g")

    write_output(path, write)


def export_csv(folder: Path, out: Path) -> list[Path]:
    """``<robot>.csv`` per robot and ``mission.csv`` into ``out``; returns the files."""
    log, summary = read_results(folder)
    t = log["t"]
    make_folder(out)
    files = []
    robots = summary["robots"]
    for name, info in robots.items():
        cols = []
        for key in sorted(k for k in log if k.startswith(f"{name}.")):
            a = np.asarray(log[key], dtype=float).reshape(len(t), -1)
            sub = key[len(name) + 1:]
            cols.append((key, _as_exported(key, a), robot_columns(sub, a.shape[1], info)))
        files.append(out / f"{name}.csv")
        _write_csv(files[-1], t, cols)
    team = [k for k in log if k not in ("t", "status") and k.split(".")[0] not in robots]
    cols = [(k, np.asarray(log[k], float).reshape(len(t), -1),
             mission_columns(k, np.asarray(log[k]).reshape(len(t), -1).shape[1])) for k in sorted(team)]
    files.append(out / "mission.csv")
    _write_csv(files[-1], t, cols)
    return files


# -- MCAP ----------------------------------------------------------------------------------------
def _vector_schema(fields: dict[str, str]) -> dict:
    """A JSON schema of an object whose fields are arrays of numbers (or numbers)."""
    props = {k: ({"type": "number"} if kind == "number" else {"type": "array", "items": {"type": "number"}})
             for k, kind in fields.items()}
    return {"type": "object", "properties": props}


def _quat(R: np.ndarray):
    from foxglove.messages import Quaternion

    w, x, y, z = matrix_to_quat(R)
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def _pose(placement: pin.SE3):
    from foxglove.messages import Pose, Vector3

    p = placement.translation
    return Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=_quat(placement.rotation))


def _stamp(t: float):
    from foxglove.messages import Timestamp

    sec = int(np.floor(t))
    return Timestamp(sec=sec, nsec=int(round((t - sec) * 1e9)))


def body_links(model: pin.Model) -> dict[int, tuple[int, str]]:
    """Joint index -> (frame index, name) of the URDF link that is its body (the first BODY
    frame on the joint; links on fixed joints are further frames of the same body)."""
    out: dict[int, tuple[int, str]] = {}
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY and f.parentJoint not in out and f.parentJoint > 0:
            out[f.parentJoint] = (i, f.name)
    return out


def _entities(name: str, robot, t0):
    """SceneEntity per body of a robot: its visual geometry in the frame of its link."""
    import coal
    from foxglove.messages import (
        Color,
        CubePrimitive,
        CylinderPrimitive,
        ModelPrimitive,
        SceneEntity,
        SpherePrimitive,
        Vector3,
    )

    from .viewer import visual_geometry

    model = robot.model
    geom = visual_geometry(model, robot.description.urdf_path)
    links = body_links(model)
    per_body: dict[int, dict] = {}
    for go in geom.geometryObjects:
        j = go.parentJoint
        prims = per_body.setdefault(j, {"cubes": [], "cylinders": [], "spheres": [], "models": []})
        link = model.frames[links[j][0]].placement  # the link's frame on its joint
        pose = _pose(link.actInv(go.placement))
        rgba = np.asarray(go.meshColor, dtype=float)
        color = Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]) or 1.0)
        g = go.geometry
        path = Path(go.meshPath) if go.meshPath else None
        if path is not None and path.suffix.lower() in (".stl", ".dae") and path.is_file():
            media = "model/stl" if path.suffix.lower() == ".stl" else "model/vnd.collada+xml"
            s = np.asarray(go.meshScale, dtype=float)
            prims["models"].append(ModelPrimitive(
                pose=pose, scale=Vector3(x=s[0], y=s[1], z=s[2]), color=color, override_color=False,
                media_type=media, data=path.read_bytes()))
        elif isinstance(g, coal.Box):
            d = 2.0 * np.asarray(g.halfSide, dtype=float)
            prims["cubes"].append(CubePrimitive(pose=pose, size=Vector3(x=d[0], y=d[1], z=d[2]), color=color))
        elif isinstance(g, (coal.Cylinder, coal.Capsule)):
            h = 2.0 * g.halfLength + (2.0 * g.radius if isinstance(g, coal.Capsule) else 0.0)
            size = Vector3(x=2 * g.radius, y=2 * g.radius, z=h)
            prims["cylinders"].append(CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0,
                                                        color=color))
        elif isinstance(g, coal.Sphere):
            d = 2.0 * g.radius
            prims["spheres"].append(SpherePrimitive(pose=pose, size=Vector3(x=d, y=d, z=d), color=color))
    return [SceneEntity(timestamp=t0, frame_id=f"{name}/{links[j][1]}", id=f"{name}/{links[j][1]}",
                        frame_locked=True, **p) for j, p in per_body.items() if j in links]


def export_mcap(folder: Path, path: Path, force: bool = False) -> Path:
    """The results folder as one MCAP file (module doc)."""
    import foxglove
    from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
    from foxglove.messages import FrameTransform, FrameTransforms, SceneUpdate, Vector3

    log, summary = read_results(folder)
    robots = mission_robots(folder)
    t = log["t"]
    for name, rb in robots.items():  # the mission's robots, as the log has them
        log_member(log, Path(folder) / "log.npz", f"{name}.q", (rb.nq,), len(t))
    if path.exists() and not force:
        raise OutputExistsError(f"{path}: exists; use --force to replace it")
    ctx = foxglove.Context()
    tmp = path.with_name(f".{path.name}.part")
    try:
        tmp.unlink(missing_ok=True)
        writer = foxglove.open_mcap(str(tmp), allow_overwrite=True, context=ctx)
    except OSError as exc:
        raise output_error(path, exc) from None
    try:
        tf = FrameTransformsChannel("/tf", context=ctx)
        scene = SceneUpdateChannel("/scene", context=ctx)
        channels = _json_channels(ctx, log, summary)
        entities = [e for name, rb in robots.items() for e in _entities(name, rb, _stamp(0.0))]
        scene.log(SceneUpdate(entities=entities), log_time=0)
        datas = {name: rb.model.createData() for name, rb in robots.items()}
        frames = {name: [i for i, f in enumerate(rb.model.frames) if f.type == pin.FrameType.BODY
                         and f.parentJoint > 0] for name, rb in robots.items()}
        for i, ti in enumerate(t):
            ns, stamp = int(round(ti * 1e9)), _stamp(float(ti))
            transforms = []
            for name, rb in robots.items():
                q = np.asarray(log[f"{name}.q"][i], dtype=float)
                data = datas[name]
                pin.framesForwardKinematics(rb.model, data, q)
                for f in frames[name]:  # every URDF link
                    M = data.oMf[f]
                    p = M.translation
                    transforms.append(FrameTransform(timestamp=stamp, parent_frame_id="ned",
                                                     child_frame_id=f"{name}/{rb.model.frames[f].name}",
                                                     translation=Vector3(x=p[0], y=p[1], z=p[2]),
                                                     rotation=_quat(M.rotation)))
                for key, frame in (("ee_pos", "end_effector"), ("ee_pos_d", "end_effector_reference")):
                    qkey = key.replace("pos", "quat")
                    if f"{name}.{key}" in log and f"{name}.{qkey}" in log:
                        p, w = log[f"{name}.{key}"][i], log[f"{name}.{qkey}"][i]
                        from foxglove.messages import Quaternion

                        transforms.append(FrameTransform(
                            timestamp=stamp, parent_frame_id="ned", child_frame_id=f"{name}/{frame}",
                            translation=Vector3(x=p[0], y=p[1], z=p[2]),
                            rotation=Quaternion(x=w[1], y=w[2], z=w[3], w=w[0])))
            for key in ("object", "object_reference"):  # a carried object's frame (and its reference)
                pk, qk = ("object.pos", "object.quat") if key == "object" else \
                    ("object.pos_d", "object.quat_d")
                if pk in log and qk in log:
                    from foxglove.messages import Quaternion

                    p, w = log[pk][i], log[qk][i]
                    transforms.append(FrameTransform(
                        timestamp=stamp, parent_frame_id="ned", child_frame_id=key,
                        translation=Vector3(x=p[0], y=p[1], z=p[2]),
                        rotation=Quaternion(x=w[1], y=w[2], z=w[3], w=w[0])))
            for key in ("P", "P_d"):  # the cooperation's operation point (and its reference)
                if key in log and np.asarray(log[key]).shape[1:] == (3,):
                    p = log[key][i]
                    transforms.append(FrameTransform(timestamp=stamp, parent_frame_id="ned",
                                                     child_frame_id=f"cooperation/{key}",
                                                     translation=Vector3(x=p[0], y=p[1], z=p[2])))
            tf.log(FrameTransforms(transforms=transforms), log_time=ns)
            for ch, build in channels:
                ch.log(build(i), log_time=ns)
    finally:
        writer.close()
    try:
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise output_error(path, exc) from None
    return path


def _json_channels(ctx, log: dict, summary: dict) -> list:
    """(channel, i -> message) of the per-robot and mission JSON channels."""
    import foxglove

    out = []

    def channel(topic: str, fields: dict[str, np.ndarray]):
        kinds = {k: "number" if v.ndim == 1 else "array" for k, v in fields.items()}
        schema = foxglove.Schema(name=f"uvms.{topic.split('/')[-1]}", encoding="jsonschema",
                                 data=json.dumps(_vector_schema(kinds)).encode())
        ch = foxglove.Channel(topic, schema=schema, message_encoding="json", context=ctx)
        lists = {k: v.tolist() for k, v in fields.items()}  # once: tolist per sample is the cost
        out.append((ch, lambda i, lists=lists: {k: v[i] for k, v in lists.items()}))

    from ..sim.simulation import ee_attitude_error_deg

    for name in summary["robots"]:
        def get(key: str, name=name):
            return np.asarray(log[f"{name}.{key}"], dtype=float) if f"{name}.{key}" in log else None

        ee = {k: get(k) for k in ("ee_pos", "ee_pos_d", "ee_quat", "ee_quat_d")}
        fields = {"position": ee["ee_pos"]}
        if ee["ee_quat"] is not None:
            fields["quaternion"] = ee["ee_quat"]
        if ee["ee_pos_d"] is not None:
            fields["position_reference"] = ee["ee_pos_d"]
            fields["position_error"] = np.linalg.norm(ee["ee_pos"] - ee["ee_pos_d"], axis=1)
        if ee["ee_quat_d"] is not None:
            fields["quaternion_reference"] = ee["ee_quat_d"]
            fields["attitude_error_deg"] = ee_attitude_error_deg(ee["ee_quat"], ee["ee_quat_d"])
        channel(f"/{name}/end_effector", fields)
        channel(f"/{name}/actuators", {"u": get("u"), "u_cmd": get("u_cmd"), "tau": get("tau")})
        q = _as_exported("q", get("q"))
        channel(f"/{name}/state", {"base_position": q[:, :3], "base_quaternion": q[:, 3:7], "rpy": get("rpy"),
                                   "joints": q[:, 7:], "zeta": get("v"), "zeta_d": get("zeta_d")})
        ctrl = {k: get(k) for k in ("sigma", "k1", "integral", "frozen", "xi_err") if get(k) is not None}
        channel(f"/{name}/controller", ctrl)
    team = {k: np.asarray(log[k], dtype=float) for k in log
            if k not in ("t", "status") and k.split(".")[0] not in summary["robots"]}
    if team:
        channel("/mission", team)
    return out


def _cmd(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if args.format == "csv":
        out = Path(args.out) if args.out else folder / "csv"
        if out.is_dir() and any(out.iterdir()) and not args.force:
            raise OutputExistsError(f"{out}: exists; use --force to replace its files")
        check_writable(out, folder=True)
        files = export_csv(folder, out)
    else:
        out = Path(args.out) if args.out else folder / "mission.mcap"
        check_writable(out)
        files = [export_mcap(folder, out, force=args.force)]
    for f in files:
        print(f)
    return 0


def register_cli(sub) -> None:
    p = sub.add_parser("export", help="export a results folder as CSV files or one MCAP file (Foxglove)")
    p.add_argument("dir", help="results folder")
    p.add_argument("--format", choices=["csv", "mcap"], required=True)
    p.add_argument("--out", default=None, help="folder (csv; default DIR/csv) or file (mcap; default "
                                               "DIR/mission.mcap)")
    p.add_argument("--force", action="store_true", help="replace existing output")
    p.set_defaults(func=_cmd)


__all__ = ["export_csv", "export_mcap", "robot_columns", "UvmsError"]
