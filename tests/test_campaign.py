"""Campaigns: the expansion of a campaign file into runs, bad campaign input, and real runs on
a Dask scheduler and worker started as subprocesses on 127.0.0.1 (``--scheduler``): the table,
resume, a diverging and an invalid run among good ones, and Ctrl-C."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from uvms.app.campaign.engine import run_campaign
from uvms.app.campaign.spec import check_first_run, load_campaign
from uvms.app.campaign.table import read_journal, read_table, write_tables
from uvms.app.mission import load_mission
from uvms.app.results import summarize
from uvms.exceptions import CampaignError, MissionError
from uvms.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "config/missions/eelume_alone.yaml"
UVMS = [sys.executable, "-m", "uvms.app.cli"]
SHORT = {"simulation.duration": 0.3}


def write(tmp_path: Path, spec: dict, name: str = "c") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"mission": str(MISSION), **spec}, sort_keys=False))
    return path


# -- the runs of a campaign file -------------------------------------------------------------------
def test_grid_and_random_expand_into_stable_runs(tmp_path):
    spec = {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60, 80]},
            "random": {"environment.current": {"uniform": [[0, 0, 0], [0.2, 0.1, 0.0]]},
                       "robots.eelume.initial.joints_deg": {"choice": [[10, 10, -10, -10], [5, 5, 5, 5]]}},
            "samples": 3, "seed": 5}
    camp = load_campaign(write(tmp_path, spec))
    assert len(camp.runs) == 6
    assert len({r.id for r in camp.runs}) == 6 and len({r.seed for r in camp.runs}) == 6
    for r in camp.runs:
        cur = np.array(r.values["environment.current"])
        assert np.all(cur >= 0) and np.all(cur <= [0.2, 0.1, 0.0]) and cur.shape == (3,)
        assert r.overrides["simulation.duration"] == 0.3 and r.overrides["simulation.seed"] == r.seed
    # common random numbers: each draw with every grid point
    draws = [json.dumps(r.values["environment.current"]) for r in camp.runs]
    assert draws[:3] == draws[3:]
    # a run keeps its id and seed when the campaign grows
    spec["grid"]["robots.eelume.controller.beta"].append(100)
    grown = load_campaign(write(tmp_path, spec))
    assert len(grown.runs) == 9
    assert {(r.id, r.seed) for r in camp.runs} <= {(r.id, r.seed) for r in grown.runs}
    # repeats: the same variation, other seeds
    rep = load_campaign(write(tmp_path, {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60]},
                                         "repeats": 3}))
    assert len({r.seed for r in rep.runs}) == 3 and all(r.values == rep.runs[0].values for r in rep.runs)


def run_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([*UVMS, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.mark.parametrize("spec, key", [
    ({"grid": {"robots.eelume.controler.beta": [60, 80]}}, "grid.robots.eelume.controler.beta"),
    ({"grid": {"robots.eelume.controller.betta": [60]}}, "grid.robots.eelume.controller.betta"),
    ({"random": {"environment.current": {"gauss": [0, 1]}}}, "random.environment.current.gauss"),
    ({"random": {"environment.current": {"uniform": [1, 0]}}}, "random.environment.current.uniform"),
    ({"grid": {}}, "grid"),
    ({"grid": {"robots.eelume.controller.beta": []}}, "grid.robots.eelume.controller.beta"),
    ({"grid": {"robots.eelume.controller.beta": [60]}, "samples": 3}, "samples"),
    ({"grid": {"robots.eelume.tasks[9].gain": [1]}}, "grid.robots.eelume.tasks[9].gain"),
    ({"grid": {"robots.eelume.controller.beta": ["fast"]}}, "grid.robots.eelume.controller.beta"),
    ({"sweep": {}}, "sweep"),
])
def test_bad_campaign_input_is_one_line_before_anything_runs(tmp_path, spec, key):
    path = write(tmp_path, {"overrides": SHORT, **spec})
    out = tmp_path / "out"
    rc = run_cli("campaign", path, "--out", out)
    assert rc.returncode == 2, rc.stderr
    lines = rc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"uvms: error: {path}: {key}: "), rc.stderr
    assert not out.exists()


def test_an_error_in_the_base_mission_names_the_mission(tmp_path):
    bad = tmp_path / "m.yaml"
    bad.write_text(MISSION.read_text().replace("../../robots", str(ROOT / "robots")).replace(
        "integrator: euler", "integrator: euler2"))
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"mission": "m.yaml", "grid": {"robots.eelume.controller.beta": [60]}}))
    with pytest.raises(MissionError) as exc:
        check_first_run(load_campaign(path))
    assert str(exc.value).startswith(f"{bad}: simulation.integrator")


# -- runs on a real scheduler ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """``dask scheduler`` and ``dask worker`` (two single-threaded processes) on 127.0.0.1."""
    d = tmp_path_factory.mktemp("dask")
    file = d / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    bindir = Path(sys.executable).parent
    procs = [subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(file)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if file.is_file() and file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        procs.append(subprocess.Popen([str(bindir / "dask"), "worker", address, "--nthreads", "1",
                                       "--nworkers", "2", "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from dask.distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def direct(overrides: dict) -> dict:
    m = load_mission(MISSION, overrides)
    sim = Simulation(m)
    return summarize(sim.run(), sim)


def test_a_campaign_on_a_scheduler_writes_the_table(tmp_path, scheduler):
    spec = {"overrides": {**SHORT, "environment.current": {"std": [0.05, 0.05, 0.0], "time_constant": 5.0}},
            "grid": {"robots.eelume.controller.beta": [60, 80]},
            "random": {"environment.current.speed": {"uniform": [0.0, 0.3]}}, "samples": 2, "seed": 1,
            "criteria": {"eelume.peak_thrust": {"max": 1e9}}}
    path = write(tmp_path, spec)
    out = tmp_path / "out"
    rc = run_cli("campaign", path, "--out", out, "--scheduler", scheduler)
    assert rc.returncode == 0, rc.stderr
    assert "4 of 4 runs in the table: 4 completed" in rc.stdout
    rows = read_table(out)
    camp = load_campaign(path)
    assert sorted(r["run"] for r in rows) == sorted(r.id for r in camp.runs)
    csv = (out / "runs.csv").read_text().splitlines()
    assert len(csv) == 5 and csv[0].startswith('"run","status","message","seed"')
    for row in rows:
        assert row["status"] == "completed"
        assert row["robots.eelume.controller.beta"] in (60, 80)
        assert 0.0 <= row["environment.current.speed"] <= 0.3
        assert row["eelume.peak_thrust"] > 0 and row["real_time_factor"] > 0
    # a row is the run itself: the same figures as the mission run here with the run's keys
    run = camp.runs[2]
    row = next(r for r in rows if r["run"] == run.id)
    ref = direct(run.overrides)
    assert row["seed"] == run.seed
    assert row["eelume.peak_thrust"] == ref["robots"]["eelume"]["peak_thrust"]
    assert row["eelume.saturated_fraction"] == ref["robots"]["eelume"]["saturated_fraction"]
    report = (out / "report.md").read_text()
    assert "| `eelume.peak_thrust` | <= 1e+09 | 4 | 100.0 % |" in report


def test_resume_runs_only_the_new_runs(tmp_path, scheduler):
    spec = {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60, 80]}}
    out = tmp_path / "out"
    first = run_campaign(load_campaign(write(tmp_path, spec)), out, scheduler=scheduler)
    assert len(first.rows) == 2 and first.skipped == 0
    again = run_campaign(load_campaign(write(tmp_path, spec)), out, scheduler=scheduler, resume=True)
    assert again.skipped == 2 and len(again.rows) == 2
    spec["grid"]["robots.eelume.controller.beta"] += [100, 120]
    grown = run_campaign(load_campaign(write(tmp_path, spec)), out, scheduler=scheduler, resume=True)
    assert grown.skipped == 2 and len(grown.rows) == 4
    assert len(read_journal(out / "runs.jsonl")) == 4  # the first two were not run again
    assert len(read_table(out)) == 4
    rc = run_cli("campaign", write(tmp_path, spec), "--out", out, "--scheduler", scheduler)
    assert rc.returncode == 2 and "--resume" in rc.stderr  # neither --resume nor --force


def closed_port() -> str:
    """The address of a port on 127.0.0.1 that nothing listens on."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp://127.0.0.1:{port}"


def one_line(rc: subprocess.CompletedProcess, words: str) -> str:
    lines = rc.stderr.strip().splitlines()
    assert rc.returncode == 2 and len(lines) == 1 and "Traceback" not in rc.stderr, rc.stderr
    assert lines[0].startswith("uvms: error: ") and words in lines[0], lines[0]
    return lines[0]


def test_an_unreachable_scheduler_writes_nothing(tmp_path):
    """The scheduler is reached before anything is written: a campaign refused there leaves no
    folder (campaign.json, campaign.yaml, runs.yaml), so that the retry needs no --force."""
    path = write(tmp_path, {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60]}})
    out = tmp_path / "out"
    one_line(run_cli("campaign", path, "--out", out, "--scheduler", closed_port()),
             "campaign: cannot reach the Dask scheduler at tcp://127.0.0.1:")
    assert not out.exists()


def test_resume_refuses_another_campaigns_folder(tmp_path, scheduler):
    """--resume with another campaign's file: one line naming the folder's campaign.json and
    both campaigns, its spec and tables unchanged; --force over it with the scheduler out of
    reach removes nothing; the campaign that made it goes on."""
    spec = {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60, 80]}}
    out = tmp_path / "out"
    assert run_cli("campaign", write(tmp_path, spec, "first"), "--out", out, "--scheduler",
                   scheduler).returncode == 0

    def files():
        return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}

    before = files()
    other = write(tmp_path, {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [100]}}, "second")
    line = one_line(run_cli("campaign", other, "--out", out, "--resume", "--scheduler", scheduler),
                    "belongs to campaign 'first', not to 'second'")
    assert line.startswith(f"uvms: error: {out / 'campaign.json'}: name: ")
    assert files() == before
    one_line(run_cli("campaign", other, "--out", out, "--force", "--scheduler", closed_port()),
             "cannot reach the Dask scheduler")
    assert files() == before
    rc = run_cli("campaign", write(tmp_path, spec, "first"), "--out", out, "--resume",
                 "--scheduler", scheduler)
    assert rc.returncode == 0 and "(2 from before, --resume)" in rc.stdout, rc.stderr


def test_a_diverging_and_an_invalid_run_do_not_stop_the_campaign(tmp_path, scheduler):
    spec = {"overrides": SHORT,
            "grid": {"robots.eelume.initial.velocity": [[0.0] * 10, [0, 0, 0, 150.0, 0, 0, 0, 0, 0, 0]],
                     "robots.eelume.controller.beta": [80, -1]}}
    out = tmp_path / "out"
    res = run_campaign(load_campaign(write(tmp_path, spec)), out, scheduler=scheduler)
    status = sorted(r["status"] for r in res.rows)
    assert status == ["completed", "diverged", "invalid", "invalid"]
    diverged = next(r for r in res.rows if r["status"] == "diverged")
    assert "eelume" in diverged["message"] and "rad/s" in diverged["message"]
    invalid = next(r for r in res.rows if r["status"] == "invalid")
    assert "robots.eelume.controller.beta" in invalid["message"]
    assert len(read_table(out)) == 4


def test_ctrl_c_keeps_every_finished_row(tmp_path, scheduler):
    """KeyboardInterrupt in the client (what Ctrl-C raises there) after the first finished run:
    the campaign stops, the row is in the tables, and --resume runs the others."""
    spec = {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60, 70, 80, 90, 100, 110]}}
    camp = load_campaign(write(tmp_path, spec))
    out = tmp_path / "out"

    def stop(row):
        raise KeyboardInterrupt

    res = run_campaign(camp, out, scheduler=scheduler, progress=stop)
    assert res.interrupted and len(res.rows) == 1
    assert len(read_table(out)) == 1
    rest = run_campaign(camp, out, scheduler=scheduler, resume=True)
    assert not rest.interrupted and rest.skipped == 1 and len(rest.rows) == 6


def test_the_example_campaign_expands_and_its_first_run_is_valid():
    camp = load_campaign(ROOT / "config/campaigns/paper_robustness.yaml")
    assert len(camp.runs) == 100 and len({r.id for r in camp.runs}) == 100
    check_first_run(camp)
    noisy = [r.values["robots.eelume.measurement_noise"]["position"] > 0 for r in camp.runs]
    assert 30 < sum(noisy) < 70
    speeds = [r.values["environment.current.speed"] for r in camp.runs]
    assert 0 <= min(speeds) and max(speeds) <= 0.5


def test_run_set_changes_dotted_keys_and_refuses_bad_ones(tmp_path):
    out = tmp_path / "r"
    rc = run_cli("run", MISSION, "--out", out, "--no-plots", "--set", "simulation.duration=0.2",
                 "--set", "environment.current={speed: 0.1, direction_deg: 90}")
    assert rc.returncode == 0, rc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulated_time"] == pytest.approx(0.2)
    written = yaml.safe_load((out / "mission.yaml").read_text())
    assert written["environment"]["current"] == {"speed": 0.1, "direction_deg": 90}
    for arg, key in (("robots.eelume.controler.beta=60", "robots.eelume.controler"),
                     ("simulation.dt=fast", "simulation.dt"), ("simulation", "--set simulation")):
        rc = run_cli("run", MISSION, "--out", tmp_path / "bad", "--set", arg)
        lines = rc.stderr.strip().splitlines()
        assert rc.returncode == 2 and len(lines) == 1 and key in lines[0], rc.stderr


def test_keep_logs_and_the_scheduler_variable(tmp_path, scheduler):
    """DASK_SCHEDULER_ADDRESS stands for --scheduler; --keep-logs keeps each run's results."""
    spec = {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60, 80]}}
    out = tmp_path / "out"
    env = {**os.environ, "DASK_SCHEDULER_ADDRESS": scheduler}
    rc = subprocess.run([*UVMS, "campaign", str(write(tmp_path, spec)), "--out", str(out), "--keep-logs"],
                        capture_output=True, text=True, env=env, timeout=300)
    assert rc.returncode == 0, rc.stderr
    for row in read_table(out):
        folder = out / "runs" / row["run"]
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["robots"]["eelume"]["peak_thrust"] == row["eelume.peak_thrust"]
        assert (folder / "log.npz").is_file()


@pytest.mark.parametrize("spec, key", [
    ({"overrides": {**SHORT, "simulation.seed": 3}, "repeats": 2}, "repeats"),
    ({"grid": {"simulation.seed": ["one"]}}, "grid.simulation.seed"),
    ({"random": {"simulation.seed": {"uniform": [0, 9]}}}, "random.simulation.seed"),
])
def test_a_seed_set_by_the_file_is_checked(tmp_path, spec, key):
    with pytest.raises(CampaignError) as exc:
        load_campaign(write(tmp_path, {"overrides": SHORT, **spec}))
    assert exc.value.key == key


def test_force_refuses_a_folder_that_is_not_a_campaign(tmp_path):
    keep = tmp_path / "mine" / "notes.txt"
    keep.parent.mkdir()
    keep.write_text("precious")
    path = write(tmp_path, {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60]}})
    rc = run_cli("campaign", path, "--out", keep.parent, "--force")
    assert rc.returncode == 2 and "not a campaign folder" in rc.stderr
    assert keep.read_text() == "precious"


def test_the_table_takes_mixed_columns(tmp_path):
    rows = [{"run": "a", "status": "completed", "x": True, "y": 1, "z": None},
            {"run": "b", "status": "failed", "x": 2, "y": 2.5, "z": "s"}]
    write_tables(tmp_path, rows, ["x", "y", "z"])
    back = read_table(tmp_path)
    assert [r["x"] for r in back] == ["True", "2"] and [r["y"] for r in back] == [1.0, 2.5]
    assert [r["z"] for r in back] == [None, "s"]


def test_resume_runs_failed_runs_again(tmp_path, scheduler):
    spec = {"overrides": SHORT, "grid": {"robots.eelume.controller.beta": [60, 80]}}
    camp = load_campaign(write(tmp_path, spec))
    out = tmp_path / "out"
    run_campaign(camp, out, scheduler=scheduler)
    journal = out / "runs.jsonl"
    rows = read_journal(journal)
    rows[0]["status"] = "failed"  # as a lost worker would leave it
    journal.write_text("".join(json.dumps(r) + "\n" for r in rows) + '{"run": "cut sh')  # and a cut line
    res = run_campaign(camp, out, scheduler=scheduler, resume=True)
    assert res.skipped == 1 and sorted(r["status"] for r in res.rows) == ["completed", "completed"]
    assert len(read_journal(journal)) == 3 and len(read_table(out)) == 2


def session_processes(sid: int) -> dict[int, str]:
    """pid -> command line of every live process of session ``sid`` (zombies, which have exited
    and wait for their parent to collect the status, are left out), read from /proc."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:  # gone meanwhile
            continue
        # after the command name, which may hold spaces and parentheses: state ppid pgrp session
        state, _, _, session = stat[stat.rindex(")") + 2:].split()[:4]
        if int(session) == sid and state != "Z":
            out[int(entry.name)] = cmd
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc to list a session's processes")
def test_a_real_ctrl_c_stops_the_local_cluster_cleanly(tmp_path):
    """SIGINT to the whole process group, as a terminal's Ctrl-C: exit 130, no traceback from
    the worker processes, every finished row in the table, the processes gone."""
    import signal

    betas = [60.0 + i for i in range(40)]
    path = write(tmp_path, {"overrides": {"simulation.duration": 20.0},
                            "grid": {"robots.eelume.controller.beta": betas}})
    out = tmp_path / "out"
    p = subprocess.Popen([*UVMS, "campaign", str(path), "--out", str(out), "--workers", "1"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    journal = out / "runs.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline and not (journal.is_file() and journal.read_text().count("\n") >= 1):
        time.sleep(0.05)
    # the CLI runs in a session of its own (start_new_session): every process it starts, the
    # cluster's worker among them, is in that session unless it left it with setsid
    running = session_processes(p.pid)
    assert p.pid in running and len(running) >= 2, running  # the CLI and at least its worker
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "campaign interrupted" in err
    rows = read_table(out)
    assert 1 <= len(rows) < 40 and len(read_journal(journal)) == len(rows)
    # the processes gone: none of the session's is alive once the CLI has exited (a moment for
    # an orphan that is exiting, as the kernel hands it to init)
    left = session_processes(p.pid)
    for _ in range(50):
        if not left:
            break
        time.sleep(0.1)
        left = session_processes(p.pid)
    assert not left, f"still running after the campaign: {left} (of {running})"
