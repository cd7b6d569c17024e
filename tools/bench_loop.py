"""Closed-loop benchmarks for tools/bench.py: floor, step, mission, scaling, plugin."""

from __future__ import annotations

import copy
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin
import yaml
from bench import ROOT, timeit_us
from numba import njit

from uvms.app.mission import load_mission
from uvms.control.controllers.base import control
from uvms.model.dynamics import acceleration
from uvms.model.kinematics import integrate_configuration
from uvms.sim import step
from uvms.sim.log import record
from uvms.sim.simulation import Simulation

PAPER = ROOT / "config/missions/paper.yaml"
# floor and step: best of 25 batches of 500 calls (see bench.timeit_us), so that the ratio
# step / floor compares the code, not two moments of the machine
BEST = {"n": 500, "repeat": 25, "best": True}


def _warm_simulation(mission_path: Path = PAPER, seconds: float = 2.0) -> Simulation:
    """A simulation advanced into a realistic (moving, controlled) state."""
    m = load_mission(mission_path)
    m.duration = seconds
    sim = Simulation(m)
    sim.run()
    return sim


def bench_floor() -> dict:
    """The Pinocchio floor of a step, per robot.

    floor: crba in the WORLD convention (M_RB, with the joint Jacobians data.J on the way) and
    nonLinearEffects (C_RB zeta + g), as issue "Speed II" defines it: the Pinocchio work of the
    step's terms. The step itself calls no Pinocchio function: its compiled recursions form M_RB
    with the added mass and C_RB zeta + g with the hydrodynamic wrenches (uvms.model.dynamics).
    For comparison: computeAllTerms alone, and the floor as first defined (computeAllTerms plus
    the end-effector frame Jacobian and pin.integrate).
    """
    sim = _warm_simulation()
    rows = {}
    for name, r in sim.robots.items():
        m, d = r.robot.model, r.robot.model.createData()
        q, v = r.q.copy(), r.v.copy()
        fid = r.robot.ee_frame

        def floor():
            pin.crba(m, d, q, pin.Convention.WORLD)
            pin.nonLinearEffects(m, d, q, v)

        def first_floor():
            pin.computeAllTerms(m, d, q, v)
            pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
            pin.integrate(m, q, v * 1e-3)

        rows[name] = {"floor_us": timeit_us(floor, **BEST),
                      "computeAllTerms_us": timeit_us(lambda: pin.computeAllTerms(m, d, q, v), **BEST),
                      "first_floor_us": timeit_us(first_floor, **BEST)}
    print(f"{'robot':<10}{'floor: crba+nle [us]':>22}{'computeAllTerms':>17}{'cAT+frameJ+integrate':>22}")
    for name, row in rows.items():
        print(f"{name:<10}{row['floor_us']:>22.2f}{row['computeAllTerms_us']:>17.2f}{row['first_floor_us']:>22.2f}")
    return rows


@njit
def _repeat(r, n, which):  # a stage of uvms.sim.step.robot_step, n times, without call overhead
    for _ in range(n):
        if which == 0:
            step.sense(r)
        elif which == 1:
            step.plan(r.stack, r.signals)
        elif which == 2:
            control(r.controller, r.signals, 0.0)  # dt = 0: the states stay put, repeatable
        elif which == 3:
            step.actuate(r.plant, r.sensed, r.alloc, r.signals)
        elif which == 4:
            acceleration(r.plant, r.alloc.tau)
        elif which == 5:
            kin = r.plant.kin
            integrate_configuration(kin.q, kin.v, 0.0, kin.q)  # q unchanged: repeatable
            step.finish_step(r, 0.0)
        elif which == 6:
            record(r.log, 0)


@njit
def _noop(ms):
    return 0


STAGES = ("sense: Jacobian and tasks", "plan: task priority, errors", "control (AGSTA)",
          "actuate: B and allocation", "dynamics (hydro, M solve)", "integration and placements", "logging")


def bench_step() -> dict:
    """One closed-loop step per robot, stage by stage.

    The call overhead (of a compiled entry point from Python) is shown apart and not in the total:
    the loop pays it once per call of up to 1000 steps (uvms.sim.step.mission_steps). Every
    compiled stage of uvms.sim.step.robot_step is timed inside a compiled loop (no call
    overhead) on a warm state, with dt = 0 so that repeating a stage changes nothing.
    ``measured_us`` times the real thing from Python: resetting q and v and one robot_step call.
    All figures are the best of 25 batches, the floor's too.
    """
    sim = _warm_simulation()
    sim.prepare()
    floor = bench_floor()
    _, ms, _ = sim._mission
    n_rob = len(sim.robots)
    noop = _noop.compile((numba.typeof(ms),))  # the loop calls compiled entry points, so here too
    t_call = timeit_us(lambda: noop(ms), **BEST) / n_rob
    team = sim.team.ref
    t_team = (timeit_us(lambda: step.team_references(team, -1), **BEST)
              - timeit_us(lambda: _noop(team), **BEST)) / n_rob
    rows = {}
    for name, r in sim.robots.items():
        ref = r.loop.ref
        out = {"cooperation scheme": t_team, "call_overhead": t_call}
        for i, stage in enumerate(STAGES):
            _repeat(ref, 10, i)
            batches = []
            for _ in range(BEST["repeat"]):
                t0 = time.perf_counter()
                _repeat(ref, 2000, i)
                batches.append((time.perf_counter() - t0) / 2000 * 1e6)
            out[stage] = min(batches) / (10.0 if stage == "logging" else 1.0)
        out["total_us"] = sum(v for k, v in out.items() if k != "call_overhead")
        q0, v0 = r.q.copy(), r.v.copy()
        i64, f64 = numba.types.int64, numba.types.float64
        robot_step = step.robot_step.compile((numba.typeof(ref), f64, i64, i64))

        def real(r=r, ref=ref, robot_step=robot_step):
            r.q[:], r.v[:] = q0, v0
            robot_step(ref, 1e-3, -1, step.EULER_STEP)

        out["measured_us"] = timeit_us(real, **BEST)
        r.q[:], r.v[:] = q0, v0
        out["floor_us"] = floor[name]["floor_us"]
        out["ratio_step_to_floor"] = out["total_us"] / out["floor_us"]
        out["ratio_to_first_floor"] = out["total_us"] / floor[name]["first_floor_us"]
        rows[name] = out
    keys = list(next(iter(rows.values())))
    print(f"{'stage [us]':<30}" + "".join(f"{n:>12}" for n in rows))
    for k in keys:
        print(f"{k:<30}" + "".join(f"{rows[n][k]:>12.2f}" for n in rows))
    print("(logging: every 10th step, so its cost is divided by 10; measured_us: one robot_step call, "
          "timed from Python)")
    return rows


def _timed_run(path: Path, duration: float | None = None) -> dict:
    """A mission's loop (after prepare), timed around Simulation.run."""
    m = load_mission(path)
    if duration is not None:
        m.duration = duration
    sim = Simulation(m)
    sim.prepare()
    t0 = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - t0
    return {"simulated_s": res.simulated_time, "wall_s": wall, "real_time_factor": res.simulated_time / wall,
            "status": res.status}


def bench_mission(duration: float | None = None) -> dict:
    """The paper mission (logging on), its loop alone (after the compiled step is loaded)."""
    row = _timed_run(PAPER, duration)
    print(f"paper mission: {row['simulated_s']:.1f} s simulated in {row['wall_s']:.2f} s wall, "
          f"real-time factor {row['real_time_factor']:.2f}x ({row['status']})")
    return {"compiled": row}


def bench_plugin() -> dict:
    """The plugin examples (a Python task, a Python controller: the staged path) against the same
    missions with the plugin replaced by a built-in of the same size: ee_depth (one row) by
    base_position along down (one row), pd by pid with K_i = 0."""
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in ("plugin_task", "plugin_controller"):
            path = ROOT / "examples" / f"{name}.yaml"
            data = yaml.safe_load(path.read_text().replace("../robots/", f"{ROOT}/robots/"))
            data.pop("plugins")
            e = data["robots"]["eelume"]
            if name == "plugin_task":
                e["tasks"][0] = [{"type": "base_position", "name": "depth", "axes": ["down"], "gain": 0.5}]
            else:
                e["controller"] = dict(e["controller"], type="pid", K_i=0.0)
            twin = tmp / f"{name}_builtin.yaml"
            twin.write_text(yaml.safe_dump(data))
            rows[name] = {"plugin": _timed_run(path), "built-in": _timed_run(twin)}
    print(f"{'mission (30 s)':<22}{'plugin (staged) RTF':>22}{'built-in RTF':>16}{'ratio':>8}")
    for name, r in rows.items():
        a, b = r["plugin"]["real_time_factor"], r["built-in"]["real_time_factor"]
        print(f"{name:<22}{a:>22.1f}{b:>16.1f}{b / a:>8.2f}")
    return rows


def _eelume_variant(n_joints: int, folder: Path) -> Path:
    """An Eelume-like chain with ``n_joints`` joints (alternating y, z), same modules repeated."""
    import make_reference_robots as mk

    mods = [mk.MODULES[i % len(mk.MODULES)] for i in range(n_joints + 1)]
    mods = [(f"link{i + 1}", length, vol) for i, (_, length, vol) in enumerate(mods)]
    old_mods, old_axes = mk.MODULES, mk.EEL_AXES
    mk.MODULES, mk.EEL_AXES = mods, ["0 1 0" if i % 2 == 0 else "0 0 1" for i in range(n_joints)]
    try:
        urdf = mk.eelume()
    finally:
        mk.MODULES, mk.EEL_AXES = old_mods, old_axes
    d = folder / f"eelume{n_joints}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "eelume.urdf").write_text(urdf)
    desc = yaml.safe_load((ROOT / "robots/eelume/robot.yaml").read_text())
    base = desc["links"]["link1"]
    desc["links"] = {name: dict(base, volume=vol / 1000.0) for name, _, vol in mods}
    desc["thrusters"] = [dict(t, link=t["link"]) for t in desc["thrusters"]]
    (d / "robot.yaml").write_text(yaml.safe_dump(desc))
    return d


def bench_scaling() -> dict:
    out = {"eelume_joints": {}, "robots": {}}
    base = yaml.safe_load(PAPER.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in (4, 8, 12):
            d = _eelume_variant(n, tmp)
            m = copy.deepcopy(base)
            e = m["robots"]["eelume"]
            e["path"] = str(d)
            e["initial"]["joints_deg"] = [10.0 * (-1) ** (i // 2) for i in range(n)]
            e["controller"] = {k: (v if not isinstance(v, list) else (v[:6] + [v[6]] * n))
                               for k, v in e["controller"].items()}
            m["robots"] = {"eelume": e}
            m.pop("cooperation")
            m["simulation"]["duration"] = 1.0
            p = tmp / f"m{n}.yaml"
            p.write_text(yaml.safe_dump(m))
            out["eelume_joints"][n] = _step_cost(p)
        for k in (1, 2, 4, 8):  # k Eelumes side by side, each holding its end effector
            m = copy.deepcopy(base)
            e = m["robots"]["eelume"]
            e["path"] = str((PAPER.parent / e["path"]).resolve())
            m["robots"] = {}
            for i in range(k):
                r = copy.deepcopy(e)
                r["initial"]["end_effector_position"] = [x + 5.0 * i for x in r["initial"]["end_effector_position"]]
                m["robots"][f"eelume{i}"] = r
            m.pop("cooperation")
            m["simulation"]["duration"] = 1.0
            p = tmp / f"r{k}.yaml"
            p.write_text(yaml.safe_dump(m))
            out["robots"][k] = _step_cost(p)
    k = np.array(list(out["robots"]))
    cost = np.array(list(out["robots"].values()))
    slope, intercept = np.polyfit(k, cost, 1)
    out["robots_fit"] = {"us_per_robot": float(slope), "us_fixed": float(intercept),
                         "max_relative_residual": float(np.max(np.abs(np.polyval((slope, intercept), k) - cost)
                                                               / cost))}
    print(f"{'eelume joints':<16}{'step [us]':>12}")
    for n, c in out["eelume_joints"].items():
        print(f"{n:<16}{c:>12.1f}")
    print(f"{'eelume robots':<16}{'step [us]':>12}{'per robot':>12}")
    for n, c in out["robots"].items():
        print(f"{n:<16}{c:>12.1f}{c / n:>12.1f}")
    f = out["robots_fit"]
    print(f"linear fit: {f['us_per_robot']:.2f} us per robot + {f['us_fixed']:.2f} us "
          f"(largest residual {100 * f['max_relative_residual']:.1f} %)")
    return out


def _step_cost(path: Path, repeat: int = 3) -> float:
    """Wall time of one closed-loop step of the whole mission [us], the best of ``repeat`` runs
    (this machine's speed drifts; the best run is the code's cost)."""
    rows = [_timed_run(path) for _ in range(repeat)]
    return min(r["wall_s"] / (r["simulated_s"] / 1e-3) for r in rows) * 1e6


BENCHES = {"floor": bench_floor, "step": bench_step, "mission": bench_mission, "scaling": bench_scaling,
           "plugin": bench_plugin}
