"""Closed-loop benchmarks for tools/bench.py: floor, step, mission, scaling."""

from __future__ import annotations

import copy
import tempfile
import time
from pathlib import Path

import numba
import pinocchio as pin
import yaml
from bench import ROOT, timeit_us
from numba import njit

from uvms import kernels, step
from uvms.mission import load_mission
from uvms.simulation import Simulation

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


def _pinocchio_pass(model, data, q, v):
    """The Pinocchio calls of one compiled robot-step (uvms.simulation)."""
    pin.crba(model, data, q, pin.Convention.WORLD)
    pin.nonLinearEffects(model, data, q, v)


def bench_floor() -> dict:
    """Pinocchio calls a step cannot avoid, per robot.

    floor: crba in the WORLD convention (M_RB, with the joint Jacobians data.J on the way) and
    nonLinearEffects (C_RB zeta + g): what the compiled step calls, everything else being ours.
    For comparison: computeAllTerms alone, and the floor as first defined (computeAllTerms plus
    the end-effector frame Jacobian and pin.integrate).
    """
    sim = _warm_simulation()
    rows = {}
    for name, r in sim.loops.items():
        m, d = r.robot.model, r.robot.model.createData()
        q, v = r.q.copy(), r.v.copy()
        fid = r.robot.ee_frame

        def first_floor():
            pin.computeAllTerms(m, d, q, v)
            pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
            pin.integrate(m, q, v * 1e-3)

        rows[name] = {"floor_us": timeit_us(lambda: _pinocchio_pass(m, d, q, v), **BEST),
                      "computeAllTerms_us": timeit_us(lambda: pin.computeAllTerms(m, d, q, v), **BEST),
                      "first_floor_us": timeit_us(first_floor, **BEST)}
    print(f"{'robot':<10}{'floor: crba+nle [us]':>22}{'computeAllTerms':>17}{'cAT+frameJ+integrate':>22}")
    for name, row in rows.items():
        print(f"{name:<10}{row['floor_us']:>22.2f}{row['computeAllTerms_us']:>17.2f}{row['first_floor_us']:>22.2f}")
    return rows


@njit
def _repeat(st, n, which, dt):  # the stages of uvms.step.robot_step, n times, without call overhead
    for _ in range(n):
        if which == 0:
            step.jacobians(st)
        elif which == 1:
            step.tasks(st)
        elif which == 2:
            step.dynamic_control(st, dt)
        elif which == 3:
            step.allocation(st)
        elif which == 4:
            step.acceleration(st)
        elif which == 5:
            kernels.integrate_configuration(st.q, st.v, 0.0, st.q)  # q unchanged: repeatable
            step.finish_step(st, dt)
        elif which == 6:
            step.log_row(st, 0)


@njit
def _noop(st):
    return 0


STAGES = ("end-effector Jacobian", "tasks and task priority", "sliding surface and AGSTA", "B and allocation",
          "hydrodynamics and dynamics", "integration and placements", "logging")


def bench_step() -> dict:
    """One closed-loop step per robot, stage by stage.

    The Pinocchio pass and the call overhead (of a compiled entry point, as the loop calls it) are
    timed from Python; every compiled stage of
    uvms.step.robot_step is timed inside a compiled loop (no call overhead), on copies of a warm
    state. ``measured_us`` times the real thing from Python: resetting q and v, the Pinocchio pass
    and one robot_step call. All figures are the best of 25 batches, the floor's too.
    """
    sim = _warm_simulation()
    floor = bench_floor()
    n_rob = len(sim.loops)
    ms = step.make_mission_state(sim.cs, [r.st for r in sim.loops.values()])
    t_coop = timeit_us(lambda: step.cooperation_step(sim.cs, 0.0, -1), **BEST) - timeit_us(
        lambda: _noop(sim.cs), **BEST)
    # the loop calls compiled entry points (Simulation.prepare), not the dispatcher: so here too
    noop = _noop.compile((numba.typeof(ms),))
    t_call = timeit_us(lambda: noop(ms), **BEST) / n_rob
    rows = {}
    for name, r in sim.loops.items():
        work = Simulation(_paper_short(0.0))  # a fresh state object to spoil, copied from the warm one
        w = work.loops[name]
        for key, arr in r.arrays.items():
            if key not in ("M_rb", "nle", "Jw") and not key.startswith("lg_"):
                w.arrays[key][...] = arr
        m, d = w.robot.model, w.robot.data
        q, v = w.q, w.v
        _pinocchio_pass(m, d, q, v)
        out = {"pinocchio_pass": timeit_us(lambda: _pinocchio_pass(m, d, q, v), **BEST),
               "cooperative_layer": t_coop / n_rob, "call_overhead": t_call}
        for i, stage in enumerate(STAGES):
            _repeat(w.st, 10, i, 1e-3)
            batches = []
            for _ in range(BEST["repeat"]):
                t0 = time.perf_counter()
                _repeat(w.st, 2000, i, 1e-3)
                batches.append((time.perf_counter() - t0) / 2000 * 1e6)
            out[stage] = min(batches) / (10.0 if stage == "logging" else 1.0)
        out["total_us"] = sum(out.values())
        q0, v0 = q.copy(), v.copy()
        i64, f64 = numba.types.int64, numba.types.float64
        robot_step = step.robot_step.compile((numba.typeof(w.st), f64, i64, i64))

        def real(w=w, m=m, d=d, robot_step=robot_step):
            q[:], v[:] = q0, v0
            _pinocchio_pass(m, d, q, v)
            robot_step(w.st, 1e-3, -1, step.EULER_STEP)

        out["measured_us"] = timeit_us(real, **BEST)
        out["floor_us"] = floor[name]["floor_us"]
        out["ratio_step_to_floor"] = out["total_us"] / out["floor_us"]
        out["ratio_to_first_floor"] = out["total_us"] / floor[name]["first_floor_us"]
        rows[name] = out
    keys = list(next(iter(rows.values())))
    print(f"{'stage [us]':<30}" + "".join(f"{n:>12}" for n in rows))
    for k in keys:
        print(f"{k:<30}" + "".join(f"{rows[n][k]:>12.2f}" for n in rows))
    print("(logging: every 10th step, so its cost is divided by 10; measured_us: Pinocchio pass plus one "
          "robot_step call, timed from Python)")
    return rows


def _paper_short(seconds: float):
    m = load_mission(PAPER)
    m.duration = max(seconds, m.dt)
    return m


def bench_mission(duration: float | None = None) -> dict:
    """The paper mission (logging on) with the compiled loop, and for comparison with every
    robot on the per-stage reference loop (``Simulation(mission, compiled=False)``)."""
    rows = {}
    for label, compiled in (("compiled", True), ("reference", False)):
        m = load_mission(PAPER)
        if duration is not None:
            m.duration = duration
        Simulation(_paper_short(0.01), compiled=compiled).run()  # loads the compiled kernels
        sim = Simulation(m, compiled=compiled)
        t0 = time.perf_counter()
        res = sim.run()
        wall = time.perf_counter() - t0
        rows[label] = {"simulated_s": res.simulated_time, "wall_s": wall,
                       "real_time_factor": res.simulated_time / wall, "status": res.status}
        print(f"paper mission, {label} loop: {res.simulated_time:.1f} s simulated in {wall:.2f} s wall, "
              f"real-time factor {res.simulated_time / wall:.2f}x ({res.status})")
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
        for k in (2, 4, 8):
            m = copy.deepcopy(base)
            robots = {}
            for i in range(k // 2):
                for name in ("phoenix", "eelume"):
                    r = copy.deepcopy(base["robots"][name])
                    r["path"] = str((PAPER.parent / r["path"]).resolve())
                    r["initial"]["end_effector_position"] = [
                        x + 20.0 * i for x in r["initial"]["end_effector_position"]]
                    robots[f"{name}{i}"] = r
            m["robots"] = robots
            m["cooperation"]["robots"] = ["phoenix0", "eelume0"]
            m["simulation"]["duration"] = 1.0
            p = tmp / f"r{k}.yaml"
            p.write_text(yaml.safe_dump(m))
            out["robots"][k] = _step_cost(p)
    print(f"{'eelume joints':<16}{'step [us]':>12}")
    for n, c in out["eelume_joints"].items():
        print(f"{n:<16}{c:>12.1f}")
    print(f"{'robots':<16}{'step [us]':>12}")
    for n, c in out["robots"].items():
        print(f"{n:<16}{c:>12.1f}")
    return out


def _step_cost(path: Path) -> float:
    """Mean wall time of one closed-loop step of the whole mission [us] (1 s simulated)."""
    warm = load_mission(path)
    warm.duration = 0.2
    Simulation(warm).run()  # first call of each kernel with these array types loads/compiles it
    m = load_mission(path)
    sim = Simulation(m)
    t0 = time.perf_counter()
    sim.run()
    return (time.perf_counter() - t0) / sim.n_steps * 1e6


BENCHES = {"floor": bench_floor, "step": bench_step, "mission": bench_mission, "scaling": bench_scaling}
