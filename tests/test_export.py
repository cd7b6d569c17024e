"""``uvms export``: the CSV files and the MCAP file hold the log, named, with units, and read back
with the reference MCAP reader (protobuf decoded from the file's own schemas)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from uvms.app.results import mission_robots, read_log

ROOT = Path(__file__).resolve().parents[1]
UVMS = [sys.executable, "-m", "uvms.app.cli"]


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export") / "paper"
    rc = run_cli("run", ROOT / "config/missions/paper.yaml", "--out", out, "--no-plots", "--duration", "0.5")
    assert rc.returncode == 0, rc.stderr
    return out


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_csv_has_named_columns_with_units_and_the_log(paper_run):
    rc = run_cli("export", paper_run, "--format", "csv")
    assert rc.returncode == 0, rc.stderr
    log = read_log(paper_run)
    head, data = read_csv(paper_run / "csv" / "phoenix.csv")
    assert head[0] == "t [s]" and len(data) == len(log["t"])
    col = {h: i for i, h in enumerate(head)}
    for name in ("phoenix.v.u (surge) [m/s]", "phoenix.v.r (yaw) [rad/s]", "phoenix.q.p_x [m]",
                 "phoenix.q.quat_eta [-]", "phoenix.tau.X [N]", "phoenix.u_cmd.joint shoulder [Nm]",
                 "phoenix.ee_quat.eta [-]", "phoenix.rpy.yaw [rad]", "phoenix.sigma.u [m/s]"):
        assert name in col, name
    np.testing.assert_allclose(data[:, col["phoenix.v.u (surge) [m/s]"]], log["phoenix.v"][:, 0], rtol=1e-9)
    # the base quaternion scalar first, as every standalone quaternion (the log keeps Pinocchio's)
    np.testing.assert_allclose(data[:, col["phoenix.q.quat_eta [-]"]], log["phoenix.q"][:, 6], rtol=1e-9)
    np.testing.assert_allclose(data[:, col["phoenix.q.quat_eps1 [-]"]], log["phoenix.q"][:, 3], atol=1e-12)
    head, data = read_csv(paper_run / "csv" / "mission.csv")
    assert "current.north [m/s]" in head and "P.x [m]" in head and "L_d.z [m]" in head
    np.testing.assert_allclose(data[:, head.index("P.x [m]")], log["P"][:, 0], rtol=1e-9)
    again = run_cli("export", paper_run, "--format", "csv")
    assert again.returncode == 2 and "--force" in again.stderr


def json_messages(path: Path, topic: str) -> list[dict]:
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic])]


def messages(path: Path, topic: str) -> list:
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time, d) for _, _, m, d in reader.iter_decoded_messages(topics=[topic])]


def test_mcap_reads_back_with_the_log(paper_run):
    out = paper_run / "run.mcap"
    rc = run_cli("export", paper_run, "--format", "mcap", "--out", out)
    assert rc.returncode == 0, rc.stderr
    log = read_log(paper_run)
    t = log["t"]
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    topics = {ch.topic: (summary.schemas[ch.schema_id].name, summary.statistics.channel_message_counts[cid])
              for cid, ch in summary.channels.items()}
    assert topics["/tf"] == ("foxglove.FrameTransforms", len(t))
    assert topics["/scene"] == ("foxglove.SceneUpdate", 1)
    for robot in ("phoenix", "eelume"):
        for part in ("end_effector", "actuators", "state", "controller"):
            assert topics[f"/{robot}/{part}"][1] == len(t)
    assert topics["/mission"][1] == len(t)
    # the frames: every link in NED, from the logged q; the end effector from the logged pose
    robots = mission_robots(paper_run)
    tf = messages(out, "/tf")
    assert [ts for ts, _ in tf] == [int(round(x * 1e9)) for x in t]
    k = len(t) - 1
    frames = {x.child_frame_id: x for x in tf[k][1].transforms}
    rb = robots["eelume"]
    data = rb.model.createData()
    pin.framesForwardKinematics(rb.model, data, log["eelume.q"][k])
    link3 = data.oMf[rb.model.getFrameId("link3", pin.BODY)]
    tr = frames["eelume/link3"].translation
    np.testing.assert_allclose([tr.x, tr.y, tr.z], link3.translation, atol=1e-12)
    ee = frames["phoenix/end_effector"]
    np.testing.assert_allclose([ee.translation.x, ee.translation.y, ee.translation.z],
                               log["phoenix.ee_pos"][k])
    np.testing.assert_allclose([ee.rotation.w, ee.rotation.x, ee.rotation.y, ee.rotation.z],
                               log["phoenix.ee_quat"][k])
    np.testing.assert_allclose([frames["cooperation/P"].translation.x], log["P"][k, :1])
    # the numbers: JSON channels, field by field
    act = json_messages(out, "/eelume/actuators")
    np.testing.assert_allclose(np.array([m["u"] for m in act]), log["eelume.u"])
    ee_msgs = json_messages(out, "/phoenix/end_effector")
    err = np.linalg.norm(log["phoenix.ee_pos"] - log["phoenix.ee_pos_d"], axis=1)
    np.testing.assert_allclose([m["position_error"] for m in ee_msgs], err)
    scene = messages(out, "/scene")[0][1]
    ids = {e.frame_id for e in scene.entities}
    assert {"phoenix/hull", "eelume/link1", "eelume/link5"} <= ids


def test_mcap_embeds_meshes(tmp_path):
    """The box ROV's SO-100 arm has STL meshes: the scene carries them as model primitives."""
    out = tmp_path / "rov"
    rc = run_cli("run", ROOT / "config/missions/box_rov_alone.yaml", "--out", out, "--no-plots",
                 "--duration", "0.1")
    assert rc.returncode == 0, rc.stderr
    assert run_cli("export", out, "--format", "mcap").returncode == 0
    scene = messages(out / "mission.mcap", "/scene")[0][1]
    models = [m for e in scene.entities for m in e.models]
    assert models and all(m.media_type == "model/stl" and len(m.data) > 84 for m in models)
