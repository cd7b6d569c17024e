"""``tools/bench.py plant``: Eelume's plant alone, uvms against MuJoCo's ``mj_step``.

Issue "Speed II" asks that the plant of one 1 kHz Euler step of Eelume (the rigid-body pass,
hydrodynamics, dynamics, integration; no controller, no task priority, no allocation, no
logging) cost at most 1.2 times MuJoCo's ``mj_step`` of an equivalent chain with its fluid model.

uvms: the step as the closed loop makes it (uvms.sim.step.conclude with the controller's
stages left out), from Python once per step: one compiled call of :func:`_plant_step`, which
composes the loop's own compiled functions and nothing else: ``acceleration`` (``dynamics``: M
by the composite-rigid-body recursion over rigid and added inertias; ``hydro_terms``: added
mass, its Coriolis terms, linear, quadratic and cross-flow strip damping, buoyancy;
``rigid_body_wrenches``: C_RB zeta + g; one backward pass; then the Cholesky solve of
zeta_dot), ``euler_step`` (the manifold exponential) and ``body_kinematics`` (the placements,
velocities and Jdot zeta of every body at the new state, which the next step's dynamics read).
The compiled stages are also timed one by one inside compiled loops.

MuJoCo: the same chain (Pinocchio's bodies, joint placements and axes, masses, centres of mass,
inertias, armatures; the URDF's collision cylinders as geoms) written as MJCF with a free joint,
4 hinges, gravity +9.81 along z (the model's down axis), explicit Euler at 1 ms, water
(density 1025, viscosity 0.0009) and the ellipsoid fluid model on every geom; buoyancy as
``gravcomp="1"`` (the links are neutrally buoyant); contacts disabled (the plant has none).
Both start from the same state (random joint angles, attitude and velocities); every batch
starts there again. Figures are the best of ``REPEAT`` batches of ``STEPS`` steps (see
:func:`bench.timeit_us` for why the best).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numba
import numpy as np
import pinocchio as pin
from bench import ROOT, random_state, timeit_us
from numba import njit

from uvms.model.dynamics import acceleration, dynamics
from uvms.model.kinematics import body_kinematics
from uvms.model.linalg import solve_spd_into
from uvms.model.robot import load_robot
from uvms.sim.integrate import euler_step

EELUME = ROOT / "robots/eelume"
DT = 1e-3
STEPS, REPEAT = 1000, 25
GOAL = 1.2
INSTALL = "pip install -e '.[bench]'"


# -- uvms ----------------------------------------------------------------------------------------
@njit
def _plant_step(plant, tau, dt):
    """The plant's part of one Euler step at (q, v): what uvms.sim.step.conclude does without the
    controllers' parts (log, references, sensing)."""
    acceleration(plant, tau)
    kin = plant.kin
    euler_step(kin.q, kin.v, plant.acc, dt)
    body_kinematics(kin, kin.q, kin.v)


@njit
def _placements(plant):
    kin = plant.kin
    body_kinematics(kin, kin.q, kin.v)


@njit
def _repeat(plant, tau, dt, n, which):  # pragma: no cover - a plant stage n times, no call overhead
    kin = plant.kin
    for _ in range(n):
        if which == 0:
            _plant_step(plant, tau, dt)
        elif which == 1:
            dynamics(plant)
        elif which == 2:
            for i in range(tau.shape[0]):
                plant.rhs[i] = tau[i] - plant.h[i]
            solve_spd_into(plant.M, plant.rhs, plant.M_L, plant.acc)
        elif which == 3:
            euler_step(kin.q, kin.v, plant.acc, dt)
        elif which == 4:
            body_kinematics(kin, kin.q, kin.v)


STAGES = ("hydrodynamics, M and h (dynamics)", "zeta_dot: Cholesky solve", "Euler step (exponential)",
          "body kinematics at the new state")


def _best_batch_us(batch: Callable[[], None], steps: int, reset: Callable[[], None],
                   repeat: int = REPEAT) -> float:
    """The best over ``repeat`` batches of the time of one step [us]; ``batch`` makes ``steps``
    steps, each batch from the state that ``reset`` restores (outside the clock)."""
    reset()
    batch()
    best = float("inf")
    for _ in range(repeat):
        reset()
        t0 = time.perf_counter()
        batch()
        best = min(best, (time.perf_counter() - t0) / steps * 1e6)
    return best


def _per_call(step: Callable[[], None], n: int = STEPS) -> Callable[[], None]:
    def batch() -> None:
        for _ in range(n):
            step()
    return batch


def _uvms(robot, q0: np.ndarray, v0: np.ndarray) -> dict:
    plant = robot.new_plant(q0.copy(), v0.copy())
    kin, ref = plant.kin, plant.ref
    tau = np.zeros(robot.nv)
    f64, i64 = numba.types.float64, numba.types.int64
    sig = (numba.typeof(ref), numba.typeof(tau), f64)
    step_c = _plant_step.compile(sig)  # an entry point, called as the loop calls its step
    place = _placements.compile(sig[:1])
    repeat = _repeat.compile(sig + (i64, i64))

    def reset() -> None:
        kin.q[:], kin.v[:] = q0, v0
        place(ref)

    def step() -> None:
        step_c(ref, tau, DT)

    out = {"plant_step_us": _best_batch_us(_per_call(step), STEPS, reset)}
    out["compiled_part_us"] = _best_batch_us(lambda: repeat(ref, tau, DT, STEPS, 0), STEPS, reset)
    for i, stage in enumerate(STAGES):
        reset()
        step_c(ref, tau, 0.0)  # M, h, zeta_dot at q0 for the stages that read them
        out[stage] = _best_batch_us(lambda: repeat(ref, tau, DT, STEPS, i + 1), STEPS, lambda: None)
    out["stages_sum_us"] = sum(out[s] for s in STAGES)
    reset()
    m, d = robot.model, robot.model.createData()
    q = kin.q
    crba, nle, world = pin.crba, pin.nonLinearEffects, pin.Convention.WORLD

    def floor() -> None:
        crba(m, d, q, world)
        nle(m, d, q, v0)

    best = {"n": STEPS, "repeat": REPEAT, "best": True}
    out["pinocchio_floor_us"] = timeit_us(floor, **best)
    out["pin_aba_us"] = timeit_us(lambda: pin.aba(m, d, q, v0, tau), **best)
    reset()
    for _ in range(STEPS):
        step()
    out["state_after_1s_finite"] = bool(np.all(np.isfinite(kin.q)) and np.all(np.isfinite(kin.v)))
    return out


# -- MuJoCo --------------------------------------------------------------------------------------
def _cylinders(urdf) -> dict[str, list[tuple[np.ndarray, np.ndarray, float]]]:
    """Per URDF link, its collision cylinders as (from, to, radius) in the link frame (from the
    description's URDF, uvms.model.urdf)."""
    out: dict[str, list] = {}
    for name, link in urdf.link_map.items():
        for col in link.collisions:
            cyl = col.geometry.cylinder
            if cyl is None:
                continue
            xyz, axis = col.origin[:3, 3], col.origin[:3, 2] * cyl.length / 2.0
            out.setdefault(name, []).append((xyz - axis, xyz + axis, cyl.radius))
    return out


def _fmt(a) -> str:
    return " ".join(f"{float(x):.10g}" for x in np.ravel(a))


def mjcf(robot, fluid: bool = True) -> str:
    """The MJCF of the robot's chain: Pinocchio's model (one body per joint) with the URDF's
    collision cylinders, water and the ellipsoid fluid model (``fluid``: else no fluid at all)."""
    model = robot.model
    cyl = _cylinders(robot.description.urdf)
    geoms: dict[int, list[str]] = {}
    for f in model.frames:
        if f.type != pin.FrameType.BODY or f.name not in cyl:
            continue
        for a, b, r in cyl[f.name]:
            a, b = f.placement.act(a), f.placement.act(b)  # in the joint frame (merged links)
            shape = ' fluidshape="ellipsoid"' if fluid else ""
            geoms.setdefault(f.parentJoint, []).append(
                f'<geom type="cylinder" fromto="{_fmt(a)} {_fmt(b)}" size="{r:.10g}"{shape}/>')
    arm = model.armature
    children: dict[int, list[int]] = {}
    for j in range(2, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, indent: str) -> str:
        I = model.inertias[j]
        c = I.inertia
        full = _fmt([c[0, 0], c[1, 1], c[2, 2], c[0, 1], c[0, 2], c[1, 2]])
        if j == 1:
            head = f'{indent}<body name="body1" pos="0 0 0" gravcomp="1">\n{indent}  <freejoint/>\n'
        else:
            X = model.jointPlacements[j]
            quat = pin.Quaternion(X.rotation)
            jm = model.joints[j]
            axis = robot.tree.S[j - 1, 3:]
            head = (f'{indent}<body name="body{j}" pos="{_fmt(X.translation)}" '
                    f'quat="{quat.w:.10g} {quat.x:.10g} {quat.y:.10g} {quat.z:.10g}" gravcomp="1">\n'
                    f'{indent}  <joint name="{model.names[j]}" type="hinge" axis="{_fmt(axis)}" '
                    f'armature="{arm[jm.idx_v]:.10g}"/>\n')
        s = head + f'{indent}  <inertial pos="{_fmt(I.lever)}" mass="{I.mass:.10g}" fullinertia="{full}"/>\n'
        s += "".join(f"{indent}  {g}\n" for g in geoms.get(j, []))
        s += "".join(body(k, indent + "  ") for k in children.get(j, []))
        return s + f"{indent}</body>\n"

    water = f'density="{robot.rho:.10g}" viscosity="0.0009"' if fluid else 'density="0" viscosity="0"'
    return (f'<mujoco model="{robot.name}">\n'
            f'  <option timestep="{DT}" integrator="Euler" gravity="0 0 {robot.g:.10g}" {water}>\n'
            '    <flag contact="disable"/>\n  </option>\n'
            f'  <worldbody>\n{body(1, "    ")}  </worldbody>\n</mujoco>\n')


def _mujoco_state(robot, q0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of MuJoCo for uvms' (q, v): quaternion scalar first, the free joint's linear
    velocity in the world frame (uvms': in the base frame), its angular velocity in the base frame."""
    R = pin.Quaternion(q0[6], q0[3], q0[4], q0[5]).toRotationMatrix()
    qpos = np.concatenate([q0[:3], [q0[6], q0[3], q0[4], q0[5]], q0[7:]])
    qvel = np.concatenate([R @ v0[:3], v0[3:6], v0[6:]])
    return qpos, qvel


def _check_equivalent(mujoco, robot, q0: np.ndarray, v0: np.ndarray) -> dict:
    """The two chains side by side at (q0, v0): body origins, total mass, base twist in the base
    frame, and M_RB (base level and at the origin, where both conventions of zeta agree)."""
    m = mujoco.MjModel.from_xml_string(mjcf(robot))
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = _mujoco_state(robot, q0, v0)
    mujoco.mj_forward(m, d)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q0)
    pos = max(float(np.max(np.abs(d.xpos[b] - data.oMi[b].translation))) for b in range(1, m.nbody))
    twist = np.zeros(6)  # [angular; linear] at the base's centre of mass, world axes
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, 1, twist, 0)
    R = d.xmat[1].reshape(3, 3)
    lin = R.T @ (twist[3:] + np.cross(twist[:3], d.xpos[1] - d.xipos[1]))  # at the base origin
    tw = float(np.max(np.abs(np.concatenate([lin, R.T @ twist[:3]]) - v0[:6])))
    qa = q0.copy()
    qa[:7] = [0, 0, 0, 0, 0, 0, 1]
    d.qpos[:], _ = _mujoco_state(robot, qa, v0)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)  # MuJoCo >= 4
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)
    Mp = pin.crba(robot.model, data, qa).copy()
    Mp = np.triu(Mp) + np.triu(Mp, 1).T
    return {"body_origin_m": pos, "base_twist": tw, "mass_kg": float(np.sum(m.body_mass) - robot.mass),
            "M_rb_rel": float(np.max(np.abs(M - Mp)) / np.max(np.abs(Mp)))}


def _mujoco(mujoco, robot, q0: np.ndarray, v0: np.ndarray) -> dict:
    out = {"version": mujoco.__version__}
    qpos, qvel = _mujoco_state(robot, q0, v0)
    for key, fluid in (("", True), ("_no_fluid", False)):
        m = mujoco.MjModel.from_xml_string(mjcf(robot, fluid))
        d = mujoco.MjData(m)
        mj_step = mujoco.mj_step

        def reset(m=m, d=d) -> None:
            mujoco.mj_resetData(m, d)
            d.qpos[:], d.qvel[:] = qpos, qvel
            mujoco.mj_forward(m, d)

        out[f"mj_step{key}_us"] = _best_batch_us(_per_call(lambda m=m, d=d: mj_step(m, d)), STEPS, reset)
        out[f"mj_step_nstep{key}_us"] = _best_batch_us(lambda m=m, d=d: mj_step(m, d, STEPS), STEPS, reset)
        if fluid:
            reset()
            mj_step(m, d, STEPS)
            out["state_after_1s_finite"] = bool(np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))
    return out


# -- the benchmark -------------------------------------------------------------------------------
def bench_plant() -> dict:
    robot = load_robot(EELUME)
    q0, v0 = random_state(robot, np.random.default_rng(0))
    uv = _uvms(robot, q0, v0)
    print(f"Eelume plant, one 1 kHz Euler step, best of {REPEAT} batches of {STEPS} steps [us]")
    print(f"{'uvms':<64}{'[us]':>8}")
    rows = [("plant step, from Python: one compiled call", uv["plant_step_us"]),
            ("  the same step in a compiled loop (no call overhead)", uv["compiled_part_us"])]
    rows += [(f"    {s}", uv[s]) for s in STAGES]
    rows += [("  sum of the four stages", uv["stages_sum_us"]),
             ("for scale: Pinocchio floor crba + nonLinearEffects", uv["pinocchio_floor_us"]),
             ("for scale: pin.aba (rigid-body forward dynamics, no water)", uv["pin_aba_us"])]
    for name, t in rows:
        print(f"{name:<64}{t:>8.2f}")
    try:
        import mujoco
    except ImportError:
        print(f"MuJoCo is not installed, so there is nothing to compare with: {INSTALL}")
        return {"uvms": uv, "mujoco": None}
    mj = _mujoco(mujoco, robot, q0, v0)
    mj["equivalence"] = _check_equivalent(mujoco, robot, q0, v0)
    print(f"{'MuJoCo ' + mj['version']:<64}{'[us]':>8}")
    for name, key in (("mj_step, from Python, once per step (fluid model)", "mj_step_us"),
                      ("mj_step(m, d, nstep), MuJoCo's own loop (fluid model)", "mj_step_nstep_us"),
                      ("for scale: mj_step, from Python, no fluid (density 0)", "mj_step_no_fluid_us"),
                      ("for scale: mj_step nstep, no fluid", "mj_step_nstep_no_fluid_us")):
        print(f"{name:<64}{mj[key]:>8.2f}")
    e = mj["equivalence"]
    print(f"chains compared at the start state: body origins within {e['body_origin_m']:.1e} m, base twist "
          f"within {e['base_twist']:.1e}, mass difference {e['mass_kg']:.1e} kg, M_RB (base level) within "
          f"{e['M_rb_rel']:.1e} relative; both states finite after 1 s: "
          f"{uv['state_after_1s_finite'] and mj['state_after_1s_finite']}")
    ratio = uv["plant_step_us"] / mj["mj_step_us"]
    ratio_own = uv["plant_step_us"] / mj["mj_step_nstep_us"]
    print(f"ratio uvms plant step / mj_step, both called from Python once per step: {ratio:.2f} "
          f"(goal <= {GOAL}: {'met' if ratio <= GOAL else 'not met'}); "
          f"against mj_step's own loop (nstep): {ratio_own:.2f}")
    return {"uvms": uv, "mujoco": mj, "ratio": ratio, "ratio_to_nstep": ratio_own, "goal": GOAL,
            "goal_met": ratio <= GOAL}
