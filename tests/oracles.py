"""Oracles: independent numpy/Pinocchio implementations of every stage of uvms' loop.

The package has one implementation of each concept, the compiled one; these are what it is
checked against, from single stages at random points to the whole closed loop
(:class:`OracleLoop`). They use Pinocchio for kinematics and rigid-body terms (frame Jacobians,
``pin.integrate``, ``log3``/``exp3``) and numpy for everything that is uvms' own: the
hydrodynamics of each link in its own hydrodynamic frame (not the package's tree recursion over
bodies), SVD-based task priority and allocation, AGSTA, PID, the reference models and the
cooperation scheme. Nothing here imports uvms' compiled functions; the mission objects are read
for their parameters only. The compiled kernels that unroll a formula in scalars name the
function here that computes the same thing readably (the spatial-algebra section below, the
conventions, the kinematics), and the tests check each against it on random inputs. The
hydrodynamic coefficients of every link are derived here from the robot's robot.yaml and URDF
with the published formulas (:func:`hand_hydro`), not read from the description uvms built, so
that a wrong derived coefficient is a wrong dynamics term.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

# -- conventions ----------------------------------------------------------------------------------


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def quat_from_pin(q_xyzw) -> np.ndarray:
    return np.array([q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product, scalar first (Fossen eq. 2.84)."""
    a0, av, b0, bv = a[0], np.asarray(a[1:]), b[0], np.asarray(b[1:])
    return np.concatenate(([a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)))


def qconj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_to_R(q: np.ndarray) -> np.ndarray:
    """R of a scalar-first unit quaternion, by Pinocchio."""
    return pin.Quaternion(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix()


def R_to_quat(R: np.ndarray) -> np.ndarray:
    """Scalar-first quaternion of R with eta >= 0, by Pinocchio."""
    q = quat_from_pin(pin.Quaternion(np.asarray(R)).coeffs())
    return q if q[0] >= 0 else -q


def T_eps(q: np.ndarray) -> np.ndarray:
    """Eq. (18): eps_dot = T_eps(q) omega, omega in body axes."""
    return 0.5 * (q[0] * np.eye(3) + skew(q[1:]))


def T_nb(rpy: np.ndarray) -> np.ndarray:
    """Fossen eq. 2.29: Theta_dot = T_nb(Theta) omega, omega in body axes."""
    phi, theta = rpy[0], rpy[1]
    return np.array([[1.0, np.sin(phi) * np.tan(theta), np.cos(phi) * np.tan(theta)],
                     [0.0, np.cos(phi), -np.sin(phi)],
                     [0.0, np.sin(phi) / np.cos(theta), np.cos(phi) / np.cos(theta)]])


def quat_error_world(q_d: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Eq. (14): eta eps_d - eta_d eps + eps x eps_d, the vector part of q_d (x) q^*."""
    return q[0] * q_d[1:] - q_d[0] * q[1:] + np.cross(q[1:], q_d[1:])


# -- dynamics -------------------------------------------------------------------------------------


def motion_transform(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """X with nu_h = X nu_j for a frame h at p with axes R in frame j ([lin; ang])."""
    X = np.zeros((6, 6))
    X[:3, :3] = R.T
    X[:3, 3:] = -R.T @ skew(p)
    X[3:, 3:] = R.T
    return X


def kirchhoff(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C_A(nu) nu in Kirchhoff form (Fossen eq. 6.43): nu x* (M nu), the force cross product."""
    h = M @ nu
    v, w = nu[:3], nu[3:]
    return np.concatenate((np.cross(w, h[:3]), np.cross(v, h[:3]) + np.cross(w, h[3:])))


# -- spatial algebra: the formulas that uvms' kernels unroll in scalars ---------------------------
# (R, p): a child frame's placement in its parent; X = motion_transform(R, p), parent -> child.


def motion_to_child(R: np.ndarray, p: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """X nu: the parent's motion nu = [v; omega] expressed in the child
    (``uvms.model.kinematics._motion_to_child``)."""
    return motion_transform(R, p) @ nu


def force_to_parent(R: np.ndarray, p: np.ndarray, f: np.ndarray) -> np.ndarray:
    """X^T f: the child's wrench f = [force; moment] (child frame, its origin) in the parent's
    frame at the parent's origin (``uvms.model.tree.force_to_parent``)."""
    return motion_transform(R, p).T @ f


def inertia_to_parent(R: np.ndarray, p: np.ndarray, I: np.ndarray) -> np.ndarray:
    """X^T I X: the child's 6 x 6 inertia in the parent's frame at the parent's origin
    (``uvms.model.tree.add_inertia_to_parent``)."""
    X = motion_transform(R, p)
    return X.T @ I @ X


def bias_wrench(I: np.ndarray, a: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """I a + nu x* (I nu): the Newton-Euler wrench of a body of (rigid or added) inertia I at the
    spatial acceleration a and velocity nu, one frame (``uvms.model.linalg.bias_wrench``)."""
    return I @ a + kirchhoff(I, nu)


def grasp_map(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """[[R, -R S(p)], [0, R]]: body velocity nu -> [world velocity of the body point p; world
    angular velocity], R the body's rotation (``uvms.model.closed_chain.grasp_map``)."""
    X = np.zeros((6, 6))
    X[:3, :3] = R
    X[:3, 3:] = -R @ skew(p)
    X[3:, 3:] = R
    return X


def point_drift(R: np.ndarray, nu: np.ndarray, a: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The classical acceleration (world axes) of the body point p and the angular acceleration,
    for body velocity nu = [v; omega] and spatial acceleration a = [a_v; a_w] (body frame):
    [R (a_v + a_w x p + omega x (v + omega x p)); R a_w] (``uvms.model.closed_chain.point_drift``)."""
    v, w = nu[:3], nu[3:]
    lin = a[:3] + np.cross(a[3:], p) + np.cross(w, v + np.cross(w, p))
    return np.concatenate((R @ lin, R @ a[3:]))


def strip_wrench(lh, nu: np.ndarray) -> np.ndarray:
    """Cross-flow drag (resistance sense) of a link's strips on its relative velocity nu (h frame)."""
    out = np.zeros(6)
    for x, cy, cz in zip(lh.strip_x, lh.strip_cy, lh.strip_cz, strict=True):
        vy = nu[1] + x * nu[5]
        vz = nu[2] - x * nu[4]
        fy, fz = cy * vy * abs(vy), cz * vz * abs(vz)
        out[1] += fy
        out[2] += fz
        out[4] -= x * fz
        out[5] += x * fy
    return out


# -- hydrodynamic coefficients, derived from robot.yaml and the URDF ------------------------------
@dataclass(frozen=True)
class HandLinkHydro:
    """One link's hydrostatics and hydrodynamics in its hydrodynamic frame h, derived here (the
    field names of uvms' ``LinkHydro``, so that either can be handed to :func:`strip_wrench`)."""

    link: str
    volume: float  # [m^3]
    center_of_buoyancy: np.ndarray  # (3,) link frame [m]
    R: np.ndarray  # axes of h in the link frame
    p: np.ndarray  # origin of h in the link frame [m]
    added_mass: np.ndarray  # (6, 6) M_A in h
    linear_damping: np.ndarray  # (6, 6) D_L: tau = -D_L nu
    speed_damping: np.ndarray  # (6, 6) D_U per m/s of surge speed: tau = -|u_r| D_U nu
    quadratic_damping: np.ndarray  # (6,) d: tau_i = -d_i nu_i |nu_i| (axial drag in d[0])
    strip_x: np.ndarray  # cross-flow strips: centres on x_h [m]
    strip_cy: np.ndarray  # rho/2 Cd_y h dx [kg/m]
    strip_cz: np.ndarray  # rho/2 Cd_z b dx [kg/m]


@dataclass(frozen=True)
class UrdfPrimitive:
    """The first collision (else visual) cylinder, box or sphere of a link, read from the URDF."""

    kind: str
    size: tuple  # cylinder (radius, length), box (x, y, z), sphere (radius,)
    R: np.ndarray  # its axes in the link frame
    p: np.ndarray  # its centre in the link frame

    @property
    def volume(self) -> float:
        if self.kind == "cylinder":
            return np.pi * self.size[0] ** 2 * self.size[1]
        if self.kind == "box":
            return self.size[0] * self.size[1] * self.size[2]
        return 4.0 / 3.0 * np.pi * self.size[0] ** 3


def urdf_primitive(urdf_path: Path, link: str) -> UrdfPrimitive | None:
    """The link's primitive by ElementTree (URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    node = next(n for n in ET.parse(urdf_path).getroot().iter("link") if n.get("name") == link)
    for element in node.findall("collision") + node.findall("visual"):
        geometry = element.find("geometry")
        for kind, keys in (("cylinder", ("radius", "length")), ("box", ("size",)), ("sphere", ("radius",))):
            g = geometry.find(kind) if geometry is not None else None
            if g is None:
                continue
            size = tuple(float(x) for k in keys for x in g.get(k).split())
            origin = element.find("origin")
            xyz = [float(x) for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(x) for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            return UrdfPrimitive(kind, size, pin.rpy.rpyToMatrix(*rpy), np.array(xyz))
    return None


def prime_scale(kind: str, row: int, col: int, rho: float, length: float) -> float:
    """(rho/2) L^k of a prime derivative, k by dimensional analysis: (rho/2) L^k [kg m^(k-3)]
    times the motion it multiplies (acceleration for added mass, U v for linear, v|v| for
    quadratic: m^1 or m^0 per velocity factor, the reference speed U given apart) gives a force
    [kg m s^-2] or a moment [kg m^2 s^-2]."""
    out = 1 if row < 3 else 2  # length exponent of a force, of a moment
    lin = 1 if col < 3 else 0  # of a linear, of an angular velocity (or acceleration)
    motion = {"added_mass": lin, "linear": 1 + lin, "quadratic": 2 * lin}[kind]
    return 0.5 * rho * length ** (out + 3 - motion)


def sname_by_hand(block: dict, kind: str, rho: float, per_speed: bool = False) -> np.ndarray:
    """The 6x6 matrix of derivatives of one kind, SNAME signs kept, dimensional: ``Xudot`` (added
    mass), ``Yv`` (linear), ``Xuu`` or ``Xu|u|`` (quadratic), row the force, column the velocity."""
    nd = block.get("nondimensional")
    out = np.zeros((6, 6))
    for name, value in block["sname"].items():
        row, col, rest = "XYZKMN".index(name[0]), "uvwpqr".index(name[1]), name[2:]
        found = "added_mass" if rest == "dot" else "linear" if rest == "" else "quadratic"
        assert found == kind and rest in ("dot", "", name[1], f"|{name[1]}|"), name
        scale = 1.0
        if nd is not None:
            scale = prime_scale(kind, row, col, rho, nd["length"])
            if kind == "linear" and not per_speed:
                scale *= nd["reference_speed"]
        out[row, col] = value * scale
    return out


def lamb_k_factors(e: float) -> tuple[float, float, float]:
    """Lamb's k1 (surge), k2 (sway, heave) and k' (pitch, yaw) of a prolate spheroid of
    eccentricity e = sqrt(1 - (b/a)^2) (Lamb 1932, sec. 373; Fossen 2011, sec. 6.4); a sphere
    (e = 0) has k1 = k2 = 1/2, k' = 0."""
    if e == 0.0:
        return 0.5, 0.5, 0.0
    ln = np.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e**2) / e**3 * (0.5 * ln - e)
    beta0 = 1.0 / e**2 - (1.0 - e**2) / (2.0 * e**3) * ln
    k1, k2 = alpha0 / (2.0 - alpha0), beta0 / (2.0 - beta0)
    kr = e**4 * (beta0 - alpha0) / ((2.0 - e**2) * (2.0 * e**2 - (2.0 - e**2) * (beta0 - alpha0)))
    return k1, k2, kr


def spheroid_added_mass(a: float, b: float, rho: float) -> np.ndarray:
    """diag(k1 m, k2 m, k2 m, 0, k' I, k' I) about the centre, x along a: m = rho 4/3 pi a b^2 the
    displaced mass, I = m (a^2 + b^2) / 5 its moment of inertia about a transverse axis."""
    m = rho * 4.0 / 3.0 * np.pi * a * b * b
    k1, k2, kr = lamb_k_factors(np.sqrt(1.0 - (b / a) ** 2))
    inertia = m * (a * a + b * b) / 5.0
    return np.diag([k1 * m, k2 * m, k2 * m, 0.0, kr * inertia, kr * inertia])


def cylinder_added_mass(r: float, length: float, rho: float) -> np.ndarray:
    """Strip theory about the centre, x along the axis: a section of a circular cylinder has the
    2-D added mass rho pi r^2 in sway and heave, integrated over the length (and x^2 dx for pitch
    and yaw); surge 10 % of the displaced mass, roll none."""
    m = rho * np.pi * r * r * length
    return np.diag([0.1 * m, m, m, 0.0, m * length**2 / 12.0, m * length**2 / 12.0])


def _link_by_hand(name: str, sec: dict, prim: UrdfPrimitive | None, rho: float) -> HandLinkHydro:
    cyl = prim if prim is not None and prim.kind == "cylinder" else None
    if "origin" in sec:  # h in the link frame
        o = sec["origin"]
        rpy = np.radians(o["rpy_deg"]) if "rpy_deg" in o else np.array(o.get("rpy", [0.0, 0.0, 0.0]), float)
        R, p = pin.rpy.rpyToMatrix(*rpy), np.array(o.get("xyz", [0.0, 0.0, 0.0]), float)
    elif prim is None:
        R, p = np.eye(3), np.zeros(3)
    elif cyl is not None:  # x_h along the cylinder's axis (its z); y_h its y, z_h = x_h x y_h = -x
        R, p = prim.R @ np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), prim.p
    else:
        R, p = prim.R, prim.p
    volume = sec.get("volume", 0.0)
    volume = prim.volume if volume == "geometry" else float(volume)
    cb = np.array(sec.get("center_of_buoyancy", prim.p if prim is not None else np.zeros(3)), float)

    M_A = np.zeros((6, 6))
    am = sec.get("added_mass")
    if isinstance(am, str):
        am = {am: {}}
    if am is not None:
        if "matrix" in am:
            M_A = np.array(am["matrix"], float)
        elif "sname" in am:
            M_A = -sname_by_hand(am, "added_mass", rho)
        elif "slender_cylinder" in am:
            c = am["slender_cylinder"] or {}
            M_A = cylinder_added_mass(c.get("radius", cyl.size[0] if cyl else None),
                                      c.get("length", cyl.size[1] if cyl else None), rho)
        else:
            c = am["ellipsoid"] or {}
            if "a" in c:
                a, b = c["a"], c["b"]
            else:  # a URDF cylinder: a = l/2, b = r; a sphere: a = b = r
                a, b = (prim.size[1] / 2, prim.size[0]) if cyl else (prim.size[0], prim.size[0])
            M_A = spheroid_added_mass(a, b, rho)

    D_L, D_U, d = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(6)
    sx = scy = scz = np.zeros(0)
    dm = sec.get("damping") or {}
    for key, per_speed in (("linear", False), ("speed_proportional", True)):
        if key in dm:
            blk = dm[key]
            D = (np.array(blk["matrix"], float) if "matrix" in blk else np.diag(blk["diagonal"]).astype(float)
                 if "diagonal" in blk else -sname_by_hand(blk, "linear", rho, per_speed))
            if key == "linear":
                D_L = D
            else:
                D_U = D
    if "quadratic" in dm:
        blk = dm["quadratic"]
        d = np.array(blk["diagonal"], float) if "diagonal" in blk else -np.diag(
            sname_by_hand(blk, "quadratic", rho)).copy()
    if "axial" in dm:  # X = -(rho/2) Cd A u|u| on the frontal area (pi r^2 of the URDF cylinder)
        ax = dm["axial"]
        d = d.copy()
        d[0] += 0.5 * rho * ax["cd"] * ax.get("area", np.pi * cyl.size[0] ** 2 if cyl else None)
    if "cross_flow" in dm:
        cf = dm["cross_flow"]
        cd_y, cd_z = cf.get("cd_y", cf.get("cd")), cf.get("cd_z", cf.get("cd"))
        if "x_range" in cf:
            h, b, (x0, x1) = cf["height"], cf["breadth"], cf["x_range"]
        else:  # a circular cylinder of diameter 2r over its length, centred on h's origin
            h = b = 2.0 * cyl.size[0]
            x0, x1 = -cyl.size[1] / 2, cyl.size[1] / 2
        n = int(cf.get("strips", 20))
        dx = (x1 - x0) / n
        sx = x0 + dx * (np.arange(n) + 0.5)  # the strips' mid-points
        scy, scz = np.full(n, rho / 2 * cd_y * h * dx), np.full(n, rho / 2 * cd_z * b * dx)
    return HandLinkHydro(name, volume, cb, R, p, M_A, D_L, D_U, d, sx, scy, scz)


@lru_cache(maxsize=64)
def _hand_hydro(yaml_path: str, mtime_ns: int, rho: float) -> tuple[HandLinkHydro, ...]:
    data = yaml.safe_load(Path(yaml_path).read_text())  # YAML anchors and merge keys resolved
    urdf = Path(yaml_path).parent / data["urdf"]
    return tuple(_link_by_hand(str(name), sec or {}, urdf_primitive(urdf, str(name)), rho)
                 for name, sec in (data.get("links") or {}).items())


def hand_hydro(robot) -> tuple[HandLinkHydro, ...]:
    """Every link's coefficients from ``robot``'s robot.yaml and URDF, in the water ``robot.rho``
    it is in (a mission's density replaces the file's)."""
    path = Path(robot.description.yaml_path)
    return _hand_hydro(str(path), path.stat().st_mtime_ns, float(robot.rho))


def dynamics_terms(robot, q: np.ndarray, v: np.ndarray, vc=(0.0, 0.0, 0.0), ac=(0.0, 0.0, 0.0),
                   scale=None) -> dict:
    """M, M_RB, coriolis, damping, restoring of eq. (2), each link in its own hydrodynamic frame.

    Rigid terms from Pinocchio; per link l with hydrodynamic frame h (fixed on its body j):
    J_h = X_hj J_j, nu_h = J_h zeta, a_h = X_hj a_j (a_j: Jdot zeta, Pinocchio with zero
    accelerations), nu_r = nu_h - [R_nh^T v_c; 0]; M += J_h^T M_A J_h,
    coriolis += J_h^T (M_A (a_h - a_c) + C_A(nu_r) nu_r), damping += J_h^T (D_L nu_r + d_q nu_r |nu_r|
    + strips), restoring -= J_cb^T [0, 0, -rho g V] (the world-frame point Jacobian at the centre
    of buoyancy). Every coefficient, volume and frame h is :func:`hand_hydro`'s, none uvms'.

    ``scale`` (a :class:`uvms.model.robot.Mismatch`): every term scaled by its factor here, on
    the nominal terms; the rigid-body terms are linear in the inertial parameters (RNEA), so
    M_RB -> s_m (M_RB - armature) + armature, C_RB zeta and gravity -> s_m (...).
    """
    s_m, s_a, s_d, s_b = (1.0, 1.0, 1.0, 1.0) if scale is None else (
        scale.mass, scale.added_mass, scale.damping, scale.buoyancy)
    model = robot.model
    data = model.createData()
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    vc, ac = np.asarray(vc, float), np.asarray(ac, float)
    pin.computeAllTerms(model, data, q, v)
    M_RB = np.triu(data.M) + np.triu(data.M, 1).T  # Pinocchio fills the upper triangle
    arm = np.diag(model.armature)
    M_RB = s_m * (M_RB - arm) + arm
    nle = s_m * data.nle
    grav = s_m * pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))  # data.a: Jdot zeta of every joint
    M, cor, dmp, res = M_RB.copy(), nle - grav, np.zeros(model.nv), grav.copy()
    rho, g = robot.rho, robot.g
    for lh in hand_hydro(robot):
        f = model.frames[model.getFrameId(lh.link, pin.BODY)]
        j, oMl = f.parentJoint, f.placement
        R_jh = oMl.rotation @ lh.R
        p_jh = oMl.translation + oMl.rotation @ lh.p
        X = motion_transform(R_jh, p_jh)
        Jj = pin.getJointJacobian(model, data, j, pin.LOCAL)
        Jh = X @ Jj
        nu_h = X @ data.v[j].vector
        a_h = X @ data.a[j].vector
        R_nh = data.oMi[j].rotation @ R_jh
        c = R_nh.T @ vc
        nu_r = nu_h - np.concatenate((c, np.zeros(3)))
        a_c = np.concatenate((R_nh.T @ ac - np.cross(nu_h[3:], c), np.zeros(3)))
        MA = lh.added_mass
        M += s_a * Jh.T @ MA @ Jh
        cor += s_a * Jh.T @ (MA @ (a_h - a_c) + kirchhoff(MA, nu_r))
        fd = ((lh.linear_damping + abs(nu_r[0]) * lh.speed_damping) @ nu_r
              + lh.quadratic_damping * nu_r * np.abs(nu_r) + strip_wrench(lh, nu_r))
        dmp += s_d * Jh.T @ fd
        cb = oMl.act(lh.center_of_buoyancy)
        J_cb = data.oMi[j].rotation @ (Jj[:3] - skew(cb) @ Jj[3:])
        res -= s_b * J_cb.T @ np.array([0.0, 0.0, -rho * g * lh.volume])
    return {"M": M, "M_RB": M_RB, "coriolis": cor, "damping": dmp, "restoring": res}


def forward_dynamics(robot, q, v, tau, vc=(0.0, 0.0, 0.0), ac=(0.0, 0.0, 0.0), scale=None) -> np.ndarray:
    t = dynamics_terms(robot, q, v, vc, ac, scale)
    return np.linalg.solve(t["M"], tau - t["coriolis"] - t["damping"] - t["restoring"])


def thrust_matrix(robot, q: np.ndarray) -> np.ndarray:
    """B(theta): base actuation (identity), per thruster the world-frame point Jacobian at its
    position transposed onto its world axis, per joint a unit column."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    desc = robot.description
    cols = []
    if desc.base_actuation is not None:
        cols += list(np.eye(robot.nv)[:, :6].T)
    for t in desc.thrusters:
        f = model.frames[model.getFrameId(t.link, pin.BODY)]
        j, oMl = f.parentJoint, f.placement
        p, a = oMl.act(t.position), oMl.rotation @ t.axis
        Jj = pin.getJointJacobian(model, data, j, pin.LOCAL)
        J_point = Jj[:3] - skew(p) @ Jj[3:]  # velocity of the point, joint axes
        cols.append(J_point.T @ a)
    for k in range(robot.n_joints):
        cols.append(np.eye(robot.nv)[6 + k])
    return np.array(cols).T


# -- kinematics -----------------------------------------------------------------------------------


def ee_kinematics(robot, q: np.ndarray):
    """(p_e, R_e, J_world (LOCAL_WORLD_ALIGNED, 6 x nv)) by Pinocchio's frame functions."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    M = data.oMf[robot.ee_frame]
    J = pin.getFrameJacobian(model, data, robot.ee_frame, pin.LOCAL_WORLD_ALIGNED)
    return M.translation.copy(), M.rotation.copy(), J.copy()


def R_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (ZYX) of R, by Pinocchio."""
    return pin.rpy.matrixToRpy(np.asarray(R))


def base_rpy(q: np.ndarray) -> np.ndarray:
    return R_to_rpy(pin.Quaternion(q[3:7]).normalized().toRotationMatrix())


def body_kinematics(model, q: np.ndarray, v: np.ndarray) -> dict:
    """Every body's kinematics by Pinocchio's ``forwardKinematics`` with zero accelerations, body i
    being joint i + 1 (``uvms.model.kinematics.body_kinematics``): placements in the world
    (``oMi``: R_world, p_world) and in the parent (``liMi``: R_parent, p_parent), velocities
    J_i zeta (``data.v``: v_body) and Jdot_i zeta (``data.a``: a_bias), in the body frames."""
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    joints = range(1, model.njoints)
    return {"R_world": np.array([data.oMi[j].rotation for j in joints]),
            "p_world": np.array([data.oMi[j].translation for j in joints]),
            "R_parent": np.array([data.liMi[j].rotation for j in joints]),
            "p_parent": np.array([data.liMi[j].translation for j in joints]),
            "v_body": np.array([data.v[j].vector for j in joints]),
            "a_bias": np.array([data.a[j].vector for j in joints])}


# -- tasks ----------------------------------------------------------------------------------------


def ee_task(p, q_e, J_world, R_e, p_d, v_d, feedback_included, q_d, w_d, gain):
    """J and c of the end-effector task (eq. 14-18); q_d with eta_d >= 0, q_e with q_e . q_d >= 0."""
    J = np.vstack((J_world[:3], T_eps(q_e) @ R_e.T @ J_world[3:]))
    lin = v_d if feedback_included else v_d + gain[:3] * (p_d - p)
    ang = T_eps(q_d) @ w_d + gain[3:] * quat_error_world(q_d, q_e)
    return J, np.concatenate((lin, ang))


def base_attitude_task(rpy, nv, axes, target, rate, gain):
    J = np.zeros((len(axes), nv))
    J[:, 3:6] = T_nb(rpy)[axes]
    e = (np.asarray(target) - rpy[axes] + np.pi) % (2 * np.pi) - np.pi
    return J, np.asarray(rate) + gain * e


def joint_posture_task(q, nv, joints, target, rate, gain):
    J = np.zeros((len(joints), nv))
    for r, j in enumerate(joints):
        J[r, 6 + j] = 1.0
    return J, np.asarray(rate) + gain * (np.asarray(target) - q[7:][joints])


def base_position_task(q, nv, axes, target, rate, gain):
    R = pin.Quaternion(q[3:7]).normalized().toRotationMatrix()
    J = np.zeros((len(axes), nv))
    J[:, :3] = R[axes]
    return J, np.asarray(rate) + gain * (np.asarray(target) - q[:3][axes])


# -- task priority and weights --------------------------------------------------------------------


def weighted_pinv(J, w, eps=1e-2, lam_max=5e-2, rank_tol=1e-6):
    """Damped weighted pseudoinverse and the exact weighted null-space projector, one SVD."""
    s_inv_half = 1.0 / np.sqrt(w)
    U, s, Vt = np.linalg.svd(J * s_inv_half, full_matrices=False)
    s_min = s[-1] if s.size else 0.0
    if s_min < eps:
        inv = s / (s * s + (1.0 - (s_min / eps) ** 2) * lam_max**2)
    else:
        inv = 1.0 / s
    J_pinv = (s_inv_half[:, None] * Vt.T) @ (inv[:, None] * U.T)
    Vr = Vt[s > rank_tol]
    N = np.eye(J.shape[1]) - (s_inv_half[:, None] * Vr.T) @ (Vr * np.sqrt(w))
    return J_pinv, N


def task_priority(J, c, bounds, w, eps=1e-2, lam_max=5e-2, rank_tol=1e-6) -> np.ndarray:
    """zeta_d of eq. (25), SVD by SVD, with augmented null spaces."""
    zeta = np.zeros(J.shape[1])
    N = None
    for i in range(len(bounds) - 1):
        a, b = bounds[i], bounds[i + 1]
        J_pinv, N_own = weighted_pinv(J[a:b], w, eps, lam_max, rank_tol)
        step = J_pinv @ c[a:b]
        zeta += step if N is None else N @ step
        N = N_own if i == 0 else weighted_pinv(J[:b], w, eps, lam_max, rank_tol)[1]
    return zeta


def joint_limit_gradient(theta, lo, hi, margin=1e-3):
    th = np.clip(theta, lo + margin, hi - margin)
    return (hi - lo) ** 2 * (2 * th - hi - lo) / (4 * (hi - th) ** 2 * (th - lo) ** 2)


class JointLimitWeights:
    """W(theta) of eq. (25), Sarkar's direction test kept between calls."""

    def __init__(self, lower, upper, base_weight, rule="sarkar", margin=1e-3) -> None:
        self.lo, self.hi, self.base, self.rule, self.margin = lower, upper, base_weight, rule, margin
        self.prev = None

    def __call__(self, theta):
        if self.rule == "none":
            return np.ones(6 + theta.size)
        g = np.abs(joint_limit_gradient(theta, self.lo, self.hi, self.margin))
        w = 1.0 + g
        if self.rule == "sarkar":
            if self.prev is not None:
                w = np.where(g >= self.prev, w, 1.0)
            self.prev = g
        return np.concatenate((self.base, w))


# -- allocation, controllers, references, cooperation ---------------------------------------------


def allocate(B, tau_c, limits, eps=0.1, lam_max=0.1):
    """(u_cmd, u, tau) by the damped SVD of B diag(limits)."""
    U, s, Vt = np.linalg.svd(B * limits[None, :], full_matrices=False)
    s_min = s[-1]
    inv = s / (s * s + (1.0 - (s_min / eps) ** 2) * lam_max**2) if s_min < eps else 1.0 / s
    u_cmd = limits * (Vt.T @ (inv * (U.T @ tau_c)))
    u = np.clip(u_cmd, -limits, limits)
    return u_cmd, u, B @ u


def configuration_error(q, q_d) -> np.ndarray:
    """xi_tilde of eq. (30) in the base frame, with sgn(eta_tilde) applied to the attitude."""
    quat, quat_d = quat_from_pin(q[3:7]), quat_from_pin(q_d[3:7])
    qt = qmul(qconj(quat_d), quat)
    R = quat_to_R(quat)
    sgn = 1.0 if qt[0] >= 0 else -1.0
    return np.concatenate((R.T @ (q[:3] - q_d[:3]), sgn * qt[1:], q[7:] - q_d[7:]))


class Agsta:
    """Eq. (26)-(34) on numpy vectors."""

    def __init__(self, gains) -> None:
        self.g = gains
        self.eps = gains.omega2 / (2.0 * gains.omega1) * np.sqrt(gains.gamma2 / gains.gamma1)
        self.k1_rate = gains.omega1 * np.sqrt(gains.gamma1 / 2.0)
        self.z = np.zeros_like(gains.beta, dtype=float)
        self.k1 = np.array(gains.k1_initial, dtype=float)
        self.Lambda = np.concatenate((gains.K_p, gains.K_o, gains.K_theta))

    def sliding_surface(self, v, zeta_d, xi_err):
        return v - (zeta_d - self.Lambda * xi_err)

    def control(self, sigma, dt):
        g = self.g
        root, sgn = np.sqrt(np.abs(sigma)), np.sign(sigma)
        phi1 = root * sgn + g.beta * sigma
        phi2 = 0.5 * sgn + 1.5 * g.beta * root * sgn + g.beta**2 * sigma
        k2 = 2.0 * self.eps * self.k1 + g.lam + 4.0 * self.eps**2
        u = -self.k1 * phi1 + self.z
        self.z = self.z - dt * k2 * phi2
        self.k1 = self.k1 + dt * np.where(np.abs(sigma) > g.alpha_m, self.k1_rate, 0.0)
        return u


class Pid:
    """Fossen's PID on xi_tilde and zeta - zeta_d, conditional integration at saturation."""

    def __init__(self, K_p, K_i, K_d, limit) -> None:
        self.K_p, self.K_i, self.K_d, self.limit = K_p, K_i, K_d, limit
        self.I = np.zeros_like(K_p)
        self.last_tau_c = np.zeros_like(K_p)

    def control(self, xi_err, v, zeta_d, tau_applied, dt):
        short = self.last_tau_c - tau_applied
        saturated = np.abs(short) > 1e-6 * (1.0 + np.abs(self.last_tau_c))
        winding = saturated & ((-self.K_i * xi_err) * short > 0.0)
        bound = np.where(self.K_i > 0, self.limit / np.where(self.K_i > 0, self.K_i, 1.0), np.inf)
        self.I = np.where(winding, self.I, np.clip(self.I + dt * xi_err, -bound, bound))
        self.last_tau_c = -self.K_p * xi_err - self.K_d * (v - zeta_d) - self.K_i * self.I
        return self.last_tau_c


def trapezoidal_step(t, T: float, Tr: float, Tj: float = 0.0):
    """The unit step of the trapezoidal reference model at times t (array) since the change, and
    its rate, from its definition: speed V S(t / Tr) up, V, the mirror image down, V = 1 / (T - Tr),
    S the quintic smoothstep; with Tj > 0, S the integral of the jerk-limited acceleration (a
    trapezoid: up over Tj, flat, down over Tj), normalised to end at 1. Speed and position by
    integrating numerically."""
    tt = np.linspace(0.0, T, 200_001)
    V = 1.0 / (T - Tr)

    def integral(f, z):
        return np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(z))))

    def smooth(z):
        z = np.clip(z, 0.0, 1.0)
        if Tj == 0.0:
            return 10 * z**3 - 15 * z**4 + 6 * z**5
        zz = np.linspace(0.0, 1.0, 100_001)
        f = Tj / Tr
        acc = np.minimum(np.minimum(zz / f, 1.0), (1.0 - zz) / f)
        S = integral(acc, zz)
        return np.interp(z, zz, S / S[-1])

    v = V * np.minimum(smooth(tt / Tr), smooth((T - tt) / Tr))
    x = integral(v, tt)
    return np.interp(t, tt, x, left=0.0, right=1.0), np.interp(t, tt, v, left=0.0, right=0.0)


class VectorModel:
    """Third-order reference model (Fossen 2011, sec. 12.1.1), explicit Euler; unfiltered
    (``omega`` None): the set-point itself."""

    def __init__(self, x0, omega, zeta=1.0) -> None:
        self.x = np.array(x0, dtype=float)
        self.xd, self.xdd = np.zeros_like(self.x), np.zeros_like(self.x)
        self.omega, self.zeta = omega, zeta
        self.r = self.x.copy()

    @property
    def out(self):
        return self.x if self.omega is not None else self.r

    def step(self, dt):
        if self.omega is None:
            return
        w, z = self.omega, self.zeta
        xddd = w**3 * (self.r - self.x) - (2 * z + 1) * w * self.xdd - (2 * z + 1) * w * w * self.xd
        self.x = self.x + dt * self.xd
        self.xd = self.xd + dt * self.xdd
        self.xdd = self.xdd + dt * xddd


class QuaternionModel:
    """The same law on SO(3) with Pinocchio's log3/exp3 (scalar-first quaternions)."""

    def __init__(self, q0, omega, zeta=1.0) -> None:
        self.q = np.array(q0, dtype=float) / np.linalg.norm(q0)
        self.w, self.a = np.zeros(3), np.zeros(3)
        self.omega, self.zeta = omega, zeta
        self.r = self.q.copy()

    @property
    def out(self):
        return self.q if self.omega is not None else self.r

    def step(self, dt):
        if self.omega is None:
            return
        w, z = self.omega, self.zeta
        q_err = qmul(qconj(self.q), self.r)
        if q_err[0] < 0:
            q_err = -q_err
        e = pin.log3(quat_to_R(q_err))
        jerk = w**3 * e - (2 * z + 1) * w * self.a - (2 * z + 1) * w * w * self.w
        q_new = R_to_quat(quat_to_R(self.q) @ pin.exp3(self.w * dt))
        q_new /= np.linalg.norm(q_new)
        self.q = q_new if q_new @ self.q >= 0 else -q_new
        self.w = self.w + dt * self.a
        self.a = self.a + dt * jerk


J_PL = np.block([[0.5 * np.eye(3), 0.5 * np.eye(3)], [np.eye(3), -np.eye(3)]])  # eq. (5)-(7)


def virtual_line_references(p_a, p_b, rho_d, rho_d_dot, K):
    """Eq. (3)-(9): per robot (p_d, v_d) with the P/L feedback, by inverting J_PL numerically."""
    rho = np.concatenate((0.5 * (p_a + p_b), p_a - p_b))
    v = np.linalg.solve(J_PL, rho_d_dot + K * (rho_d - rho))
    P_d, L_d = rho_d[:3], rho_d[3:]
    return (P_d + 0.5 * L_d, v[:3]), (P_d - 0.5 * L_d, v[3:]), rho


# -- the whole closed loop ------------------------------------------------------------------------
DAMPING = (1e-2, 5e-2, 1e-6)  # task priority: epsilon, lambda_max, rank tolerance (uvms' defaults)
ALLOCATION = (0.1, 0.1)  # allocation: epsilon, lambda_max


class _Schedule:
    """Set-points of one reference: the last entry with time <= t."""

    def __init__(self, ref) -> None:
        self.times, self.values = list(ref.schedule.times), [np.array(v, float) for v in ref.schedule.values]

    def at(self, t: float) -> np.ndarray:
        i = max(k for k, tk in enumerate(self.times) if tk <= t + 1e-12)
        return self.values[i]


def _vector_model(ref) -> tuple[VectorModel, _Schedule]:
    s = _Schedule(ref)
    return VectorModel(s.values[0], ref.omega if ref.filtered else None, ref.zeta), s


def _quaternion_model(ref) -> tuple[QuaternionModel, _Schedule]:
    s = _Schedule(ref)
    return QuaternionModel(s.values[0], ref.w if ref.filtered else None, ref.zeta), s


def rkmk4(model, q, v, accel, dt):
    """Classical RK4 in the Runge-Kutta-Munthe-Kaas form on the configuration manifold: stages at
    pin.integrate(q, u_i), their velocities mapped to the tangent space at q by
    dIntegrate(q, u_i)^-1 (Pinocchio's), the input held over the step."""
    def tangent(u, vi):
        return np.linalg.solve(pin.dIntegrate(model, q, u, pin.ARG1), vi)

    h = 0.5 * dt
    k1 = accel(q, v)
    u2, v2 = h * v, v + h * k1
    k2 = accel(pin.integrate(model, q, u2), v2)
    r2 = tangent(u2, v2)
    u3, v3 = h * r2, v + h * k2
    k3 = accel(pin.integrate(model, q, u3), v3)
    r3 = tangent(u3, v3)
    u4, v4 = dt * r3, v + dt * k3
    k4 = accel(pin.integrate(model, q, u4), v4)
    r4 = tangent(u4, v4)
    q_next = pin.integrate(model, q, (v + 2.0 * r2 + 2.0 * r3 + r4) * (dt / 6.0))
    return q_next, v + (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (dt / 6.0)


class OracleRobot:
    """One robot of a mission, every stage in numpy/Pinocchio (the parameters from its setup)."""

    def __init__(self, setup, current) -> None:
        """``current(t) -> (v_c, a_c)`` in NED."""
        self.name = setup.name
        self.robot = rb = setup.robot
        self.q, self.v = setup.q0.copy(), setup.v0.copy()
        self.q_d = self.q.copy()
        self.current = current
        self.scale = setup.mismatch
        self.faults = setup.faults
        self.quat_prev = np.array([1.0, 0.0, 0.0, 0.0])
        self.levels = []
        self.models = []  # (model, schedule) pairs of every reference
        for level in setup.levels:
            entries = []
            for task in level:
                kind = type(task).__name__
                st = task.state
                if kind == "EndEffectorConfiguration":
                    pos, att = _vector_model(st.position), _quaternion_model(st.attitude)
                    self.models += [pos, att]
                    entries.append(("ee", task.gain, pos[0], att[0]))
                else:
                    ref = _vector_model(st.reference)
                    self.models.append(ref)
                    idx = task.joints if kind == "JointPosture" else task.axes
                    entries.append(({"BaseAttitude": "att", "JointPosture": "joints",
                                     "BasePosition": "pos"}[kind], task.gain, ref[0], np.array(idx)))
            self.levels.append(entries)
        w = setup.weight
        self.weight = JointLimitWeights(w.lower, w.upper, w.base_weight,
                                        {0: "none", 1: "sarkar", 2: "smooth"}[w.rule], w.margin)
        c = setup.controller
        if type(c).__name__ == "Agsta":
            self.agsta, self.pid = Agsta(c.gains), None
        else:
            s = c.state
            self.agsta, self.pid = None, Pid(s.K_p, s.K_i, s.K_d, s.limit)
        self.nominal_limits = self.limits = rb.actuator_limits
        self.coop = None  # (p_d, v_d) from a cooperation scheme
        self.tau = np.zeros(rb.nv)
        self.sigma = np.zeros(rb.nv)

    def sense(self, t: float, measured=None) -> None:
        """``measured``: the sensed (q, v) the controllers see, or None for the true state."""
        self.qs, self.vs = (self.q, self.v) if measured is None else measured
        self.limits = self.nominal_limits.copy()
        for f in self.faults:
            if t + 1e-12 >= f.time:
                self.limits[f.index] = min(self.limits[f.index], self.nominal_limits[f.index] * f.fraction)
        self.vc, self.ac = self.current(t)
        self.p_e, self.R_e, self.J_e = ee_kinematics(self.robot, self.qs)
        quat = R_to_quat(self.R_e)
        if quat @ self.quat_prev < 0:
            quat = -quat
        self.quat_e = self.quat_prev = quat
        self.rpy = base_rpy(self.qs)

    def control(self, dt: float) -> None:
        nv = self.robot.nv
        Js, cs, bounds = [], [], [0]
        for level in self.levels:
            for kind, gain, a, b in level:
                if kind == "ee":
                    q_d = b.out if b.out[0] >= 0 else -b.out  # eq. (14) holds for eta_d >= 0
                    q_e = self.quat_e if self.quat_e @ q_d >= 0 else -self.quat_e
                    if self.coop is not None:
                        p_d, v_d, fb = self.coop[0], self.coop[1], True
                    else:
                        p_d, v_d, fb = a.out, a.xd, False
                    self.p_d = p_d
                    J, c = ee_task(self.p_e, q_e, self.J_e, self.R_e, p_d, v_d, fb, q_d, b.w, gain)
                elif kind == "att":
                    J, c = base_attitude_task(self.rpy, nv, b, a.out, a.xd, gain)
                elif kind == "joints":
                    J, c = joint_posture_task(self.qs, nv, b, a.out, a.xd, gain)
                else:
                    J, c = base_position_task(self.qs, nv, b, a.out, a.xd, gain)
                Js.append(J)
                cs.append(c)
            bounds.append(bounds[-1] + sum(len(x) for x in cs[len(cs) - len(level):]))
        W = self.weight(self.qs[7:])
        self.zeta_d = task_priority(np.vstack(Js), np.concatenate(cs), bounds, W, *DAMPING)
        xi_err = configuration_error(self.qs, self.q_d)
        if self.agsta is not None:
            self.sigma = self.agsta.sliding_surface(self.vs, self.zeta_d, xi_err)
            tau_c = self.agsta.control(self.sigma, dt)
        else:
            tau_c = self.pid.control(xi_err, self.vs, self.zeta_d, self.tau, dt)
        B = thrust_matrix(self.robot, self.qs)
        self.u_cmd, self.u, self.tau = allocate(B, tau_c, self.limits, *ALLOCATION)
        if self.qs is not self.q:  # allocated on the sensed B, applied through the true one
            self.tau = thrust_matrix(self.robot, self.q) @ self.u

    def advance(self, dt: float, method: str = "euler") -> None:
        def accel(q, v):
            return forward_dynamics(self.robot, q, v, self.tau, self.vc, self.ac, self.scale)

        if method == "rk4":
            self.q, self.v = rkmk4(self.robot.model, self.q, self.v, accel, dt)
        else:
            a = accel(self.q, self.v)
            self.q = pin.integrate(self.robot.model, self.q, self.v * dt)
            self.v = self.v + a * dt
        self.q_d = pin.integrate(self.robot.model, self.q_d, self.zeta_d * dt)
        for m, _ in self.models:
            m.step(dt)


def oracle_current(mission):
    """v_c(t), a_c(t) of a mission: np.interp of the samples the simulation draws (the same
    generator stream), the slope of their segment; a constant current as it stands."""
    cm = mission.current
    if cm.constant:
        return lambda t: (np.array(cm.mean), np.zeros(3))
    samples = cm.water(mission.duration, np.random.default_rng([mission.seed, 0])).samples
    T = cm.sample_time
    grid = np.arange(len(samples)) * T

    def at(t):
        i = min(int(np.floor(t / T)), len(samples) - 2)
        vc = np.array([np.interp(t, grid, samples[:, a]) for a in range(3)])
        return vc, (samples[i + 1] - samples[i]) / T

    return at


class OracleLoop:
    """A mission's closed loop in numpy/Pinocchio, step by step in the order of uvms' loop:
    set-points, kinematics, the cooperation scheme's references, every robot's control, the log
    row, dynamics and integration (explicit Euler, or RK4 on the manifold), then the reference
    models."""

    KEYS = ("q", "v", "ee_pos", "ee_pos_d", "u", "zeta_d", "tau")

    def __init__(self, mission, measured: dict | None = None) -> None:
        """``measured``: robot name -> (q_measured, v_measured) rows of every step (a log with
        ``log_every: 1``), the sensed states of robots with measurement noise."""
        self.m = mission
        self.measured = measured or {}
        self.current = oracle_current(mission)
        self.robots = {n: OracleRobot(s, self.current) for n, s in mission.robots.items()}
        self.schemes = []
        for s in mission.schemes:
            model = _vector_model(s.rho)
            self.schemes.append((s.robots, np.concatenate((s.gain_P, s.gain_L)), model))

    def run(self, duration: float) -> dict[str, np.ndarray]:
        dt = self.m.dt
        n = int(round(duration / dt))
        log: dict[str, list] = {"t": [], "P": [], "L": []}
        for name in self.robots:
            for k in self.KEYS:
                log[f"{name}.{k}"] = []
        for k in range(n + 1):
            t = k * dt
            for r in self.robots.values():
                for model, sched in r.models:
                    model.r = sched.at(t)
            for _, _, (model, sched) in self.schemes:
                model.r = sched.at(t)
            for name, r in self.robots.items():
                m = self.measured.get(name)
                r.sense(t, None if m is None else (m[0][k], m[1][k]))
            for names, K, (model, _) in self.schemes:
                a, b = (self.robots[x] for x in names)
                ref_a, ref_b, rho = virtual_line_references(a.p_e, b.p_e, model.out, model.xd, K)
                a.coop, b.coop = ref_a, ref_b
                log["P"].append(rho[:3])
                log["L"].append(rho[3:])
            for r in self.robots.values():
                r.control(dt)
            if k % self.m.log_every == 0:
                log["t"].append(t)
                for name, r in self.robots.items():
                    for key, val in zip(self.KEYS, (r.q, r.v, r.p_e, getattr(r, "p_d", np.full(3, np.nan)),
                                                    r.u, r.zeta_d, r.tau), strict=True):
                        log[f"{name}.{key}"].append(np.array(val, dtype=float))
            elif self.schemes:
                log["P"].pop()
                log["L"].pop()
            if k == n:
                break
            for r in self.robots.values():
                r.advance(dt, self.m.integrator)
            for _, _, (model, _) in self.schemes:
                model.step(dt)
        return {k: np.array(v) for k, v in log.items() if v}
