"""Robot description: a URDF plus a ``robot.yaml`` with what URDF cannot say.

The URDF gives geometry, rigid-body inertia, joints, limits and joint ``effort``; ``robot.yaml``
gives the base and end-effector, the water, and per link the displaced volume, centre of
buoyancy, added mass and damping, plus the thrusters. :func:`read_description` validates both and
returns a frozen :class:`RobotDescription`; nothing is half-built on error.

All hydrodynamic quantities of a link are expressed in its *hydrodynamic frame* h, given by
``origin`` in the link frame. By default h is the frame of the link's collision (or visual)
primitive, rotated so that x runs along a cylinder's axis; with no primitive it is the link frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Section, closest, load_yaml
from ..exceptions import RobotDescriptionError, UrdfError
from ..schema import Computed, Key, Schema
from . import hydrodynamics as hd
from .conventions import rpy_to_matrix
from .urdf import Urdf, parse_urdf

# -- the keys of robot.yaml (docs/vehicles.md, section 13): every reader below follows them ------
_FORM = Computed("one form of this mapping")
ENVIRONMENT = Schema("robot.yaml environment", (
    Key("water_density", "number", "rho the robot is described for (a mission's replaces it); > 0.",
        "kg/m^3", 1025.0),
    Key("gravity", "number", "g along +z NED; >= 0.", "m/s^2", 9.81),
))
SNAME = Schema("SNAME derivatives", (
    Key("<derivative>", "number", "An SNAME derivative (Xudot, Yv, Xuu, ...) and its value, SNAME signs."),
))
NONDIMENSIONAL = Schema("Non-dimensional SNAME derivatives", (
    Key("length", "number", "L: the derivatives are prime terms scaled by (rho/2) L^k; > 0.", "m"),
    Key("reference_speed", "number", "U_ref of linear prime terms; > 0.", "m/s",
        Computed("required for linear damping")),
))
CYLINDER = Schema("Slender cylinder", (
    Key("radius", "number", "The cylinder's radius; >= 0.", "m", Computed("the URDF cylinder's")),
    Key("length", "number", "Its length along x_h; >= 0.", "m", Computed("the URDF cylinder's")),
))
ELLIPSOID = Schema("Prolate spheroid", (
    Key("a", "number", "The semi-axis along x_h; >= b.", "m", Computed("from the URDF primitive")),
    Key("b", "number", "The transverse semi-axis; >= 0.", "m", Computed("from the URDF primitive")),
))
ADDED_MASS = Schema("Added mass", (
    Key("matrix", "matrix", "M_A itself, 6x6, symmetric positive semi-definite.", "", _FORM, size="6x6"),
    Key("sname", "mapping", "Added-mass derivatives <F><v>dot; M_A = -[derivatives].", "", _FORM,
        schema=SNAME),
    Key("nondimensional", "mapping", "With `sname`: the derivatives are prime terms.", "",
        Computed("dimensional"), schema=NONDIMENSIONAL),
    Key("slender_cylinder", "mapping", "Strip theory of a cylinder along x_h.", "", _FORM, schema=CYLINDER),
    Key("ellipsoid", "mapping", "A prolate spheroid along x_h.", "", _FORM, schema=ELLIPSOID),
))
LINEAR_DAMPING = Schema("Linear damping", (
    Key("matrix", "matrix", "D_L (or D_U), 6x6; its symmetric part positive semi-definite.", "", _FORM,
        size="6x6"),
    Key("diagonal", "numbers", "Its diagonal; >= 0.", "", _FORM, size="6"),
    Key("sname", "mapping", "Linear derivatives (Xu, Yv, Nr, ...); D = -[derivatives].", "", _FORM,
        schema=SNAME),
    Key("nondimensional", "mapping", "With `sname`: the derivatives are prime terms.", "",
        Computed("dimensional"), schema=NONDIMENSIONAL),
))
QUADRATIC_DAMPING = Schema("Quadratic damping", (
    Key("diagonal", "numbers", "d_i of tau_i = -d_i nu_i |nu_i|; >= 0.", "", _FORM, size="6"),
    Key("sname", "mapping", "Self-quadratic derivatives (Xuu, ..., Nrr), <= 0.", "", _FORM, schema=SNAME),
    Key("nondimensional", "mapping", "With `sname`: the derivatives are prime terms.", "",
        Computed("dimensional"), schema=NONDIMENSIONAL),
))
AXIAL = Schema("Axial drag", (
    Key("cd", "number", "The drag coefficient along x_h; >= 0."),
    Key("area", "number", "The frontal area; >= 0.", "m^2", Computed("the URDF cylinder's end")),
))
CROSS_FLOW = Schema("Cross-flow drag", (
    Key("cd", "number", "The drag coefficient of both transverse axes; >= 0.", "",
        Computed("cd_y and cd_z given")),
    Key("cd_y", "number", "The drag coefficient along y_h; >= 0.", "", Computed("cd")),
    Key("cd_z", "number", "The drag coefficient along z_h; >= 0.", "", Computed("cd")),
    Key("height", "number", "The section's height; >= 0.", "m", Computed("the URDF cylinder's diameter")),
    Key("breadth", "number", "The section's breadth; >= 0.", "m", Computed("the URDF cylinder's diameter")),
    Key("x_range", "numbers", "[x0, x1] along x_h, x0 < x1.", "m", Computed("the URDF cylinder's"),
        size="2"),
    Key("strips", "number", "The number of strips; >= 1.", "", 20),
))
DAMPING = Schema("Damping", (
    Key("linear", "mapping", "D_L: tau = -D_L nu.", "", Computed("none"), schema=LINEAR_DAMPING),
    Key("speed_proportional", "mapping", "D_U per m/s of surge speed: tau = -|u_r| D_U nu.", "",
        Computed("none"), schema=LINEAR_DAMPING),
    Key("quadratic", "mapping", "Quadratic damping.", "", Computed("none"), schema=QUADRATIC_DAMPING),
    Key("axial", "mapping", "Axial drag.", "", Computed("none"), schema=AXIAL),
    Key("cross_flow", "mapping", "Cross-flow drag by strips.", "", Computed("none"), schema=CROSS_FLOW),
))
ORIGIN = Schema("Hydrodynamic frame", (
    Key("xyz", "numbers", "The origin of h in the link frame.", "m", [0.0, 0.0, 0.0], size="3"),
    Key("rpy", "numbers", "Roll, pitch, yaw of h in the link frame.", "rad", [0.0, 0.0, 0.0], size="3"),
))
LINK = Schema("robot.yaml link", (
    Key("volume", "any", "The displaced volume, >= 0, or `geometry` (the URDF primitive's).", "m^3", 0.0),
    Key("center_of_buoyancy", "numbers", "Where rho g V acts, in the link frame.", "m",
        Computed("the primitive's centre, else 0"), size="3"),
    Key("origin", "mapping", "The hydrodynamic frame h in the link frame.", "",
        Computed("the primitive's frame, else the link frame"), schema=ORIGIN),
    Key("added_mass", "any", "One form (a mapping), or a form's name for its dimensions from the URDF.",
        "", Computed("none (zero)"), schema=ADDED_MASS),
    Key("damping", "mapping", "Damping terms; they add up.", "", Computed("none"), schema=DAMPING),
))
THRUSTER = Schema("Thruster", (
    Key("name", "string", "Unique among the thrusters."),
    Key("link", "string", "The URDF link it is fixed on."),
    Key("position", "numbers", "Where it pushes, in the link frame.", "m", size="3"),
    Key("axis", "numbers", "The direction it pushes along, in the link frame (normalised; non-zero).", "",
        size="3"),
    Key("max_force", "number", "Its limit; > 0.", "N"),
))
BASE_ACTUATION = Schema("Base actuation", (
    Key("max_force", "numbers", "Limits of X, Y, Z; > 0.", "N", size="3"),
    Key("max_moment", "numbers", "Limits of K, M, N; > 0.", "N m", size="3"),
))
JOINT = Schema("robot.yaml joint", (
    Key("armature", "number", "The reflected rotor inertia of its actuator; >= 0.", "kg m^2", 0.0),
))
_COMMON = (
    Key("name", "string", "The robot's name.", "", Computed("the directory's name")),
    Key("description", "any", "Free text.", "", ""),
    Key("urdf", "string", "The URDF, relative to robot.yaml's directory."),
    Key("base_link", "string", "The URDF's root link, which carries the free-flyer joint."),
)
_BODY = (
    Key("environment", "mapping", "The water and gravity it is described for.", "",
        Computed("the defaults of its keys"), schema=ENVIRONMENT),
    Key("links", "mapping", "Hydrostatics and hydrodynamics per URDF link.", "", Computed("none: dry"),
        schema=Schema("robot.yaml links", (Key("<link name>", "mapping", "One link.", schema=LINK),))),
)
ROBOT_DESCRIPTION = Schema("robot.yaml", _COMMON + (
    Key("end_effector", "string", "A URDF link."),
) + _BODY + (
    Key("thrusters", "list", "The thrusters.", "", [], schema=THRUSTER),
    Key("base_actuation", "mapping", "Six direct base inputs.", "", Computed("none"), schema=BASE_ACTUATION),
    Key("joints", "mapping", "Per movable URDF joint.", "", Computed("none"),
        schema=Schema("robot.yaml joints", (Key("<joint name>", "mapping", "One joint.", schema=JOINT),))),
), "A robot's robot.yaml (docs/vehicles.md, section 13).")
OBJECT_DESCRIPTION = Schema("Object robot.yaml", _COMMON + (
    Key("end_effector", "string", "A URDF link.", "", Computed("the base link")),
) + _BODY, "A carried object's robot.yaml: a robot's without actuators (docs/transport.md).")
_R_CYL = rpy_to_matrix(np.array([0.0, -np.pi / 2, 0.0]))  # URDF cylinder axis z -> hydro x


@dataclass(frozen=True)
class Environment:
    """Water and gravity the robot was described for."""

    water_density: float = 1025.0  # [kg/m^3]
    gravity: float = 9.81  # [m/s^2]
    # robot.yaml's own environment.water_density when it states one (a mission's may replace it)
    stated_water_density: float | None = None


@dataclass(frozen=True)
class Primitive:
    """A URDF primitive: ``kind`` in {cylinder, box, sphere}, its frame in the link frame."""

    kind: str
    size: tuple[float, ...]  # cylinder (radius, length); box (x, y, z); sphere (radius,)
    R: np.ndarray  # 3x3, primitive axes in the link frame
    p: np.ndarray  # (3,), primitive centre in the link frame

    @property
    def volume(self) -> float:
        if self.kind == "cylinder":
            return float(np.pi * self.size[0] ** 2 * self.size[1])
        if self.kind == "box":
            return float(np.prod(self.size))
        return float(4.0 / 3.0 * np.pi * self.size[0] ** 3)

    @property
    def extent(self) -> float:
        """Its largest dimension [m]."""
        if self.kind == "cylinder":
            return float(max(2.0 * self.size[0], self.size[1]))
        if self.kind == "box":
            return float(max(self.size))
        return float(2.0 * self.size[0])

    def distance(self, point: np.ndarray) -> float:
        """How far ``point`` (in the link frame) lies outside the solid [m]; 0 inside."""
        d = self.R.T @ (np.asarray(point, dtype=float) - self.p)
        if self.kind == "cylinder":  # URDF cylinders run along their frame's z
            radial = max(float(np.hypot(d[0], d[1])) - self.size[0], 0.0)
            return float(np.hypot(radial, max(abs(d[2]) - 0.5 * self.size[1], 0.0)))
        if self.kind == "box":
            return float(np.linalg.norm(np.maximum(np.abs(d) - 0.5 * np.asarray(self.size), 0.0)))
        return max(float(np.linalg.norm(d)) - self.size[0], 0.0)


@dataclass(frozen=True)
class LinkHydro:
    """Hydrostatics and hydrodynamics of one URDF link, in its hydrodynamic frame h."""

    link: str
    volume: float  # displaced volume [m^3]
    center_of_buoyancy: np.ndarray  # (3,) in the link frame [m]
    R: np.ndarray  # (3, 3) axes of h in the link frame
    p: np.ndarray  # (3,) origin of h in the link frame [m]
    added_mass: np.ndarray  # (6, 6) M_A in h, symmetric PSD [kg, kg m, kg m^2]
    linear_damping: np.ndarray  # (6, 6) D_L in h, tau_D = -D_L nu
    quadratic_damping: np.ndarray  # (6,) d_i >= 0, tau_D,i = -d_i nu_i |nu_i|
    strip_x: np.ndarray = field(default_factory=lambda: np.zeros(0))  # cross-flow strips in h
    strip_cy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    strip_cz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # (6, 6) D_U in h per unit surge speed: tau_D = -|u_r| D_U nu, u_r = nu_h[0] relative to the water
    speed_damping: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))


@dataclass(frozen=True)
class Thruster:
    """A thruster fixed on a link, pushing along ``axis`` (unit, link frame) at ``position``."""

    name: str
    link: str
    position: np.ndarray  # (3,) in the link frame [m]
    axis: np.ndarray  # (3,) unit vector in the link frame
    max_force: float  # [N]


@dataclass(frozen=True)
class RobotDescription:
    """Everything read from a robot directory, validated."""

    name: str
    yaml_path: Path
    urdf_path: Path
    base_link: str
    end_effector: str
    environment: Environment
    links: tuple[LinkHydro, ...]
    thrusters: tuple[Thruster, ...]
    base_actuation: np.ndarray | None  # (6,) max [X Y Z K M N] when B has an identity base block
    armature: dict[str, float] = field(default_factory=dict)  # joint -> reflected rotor inertia
    urdf: Urdf = field(repr=False, compare=False, default=None)


def resolve_robot_yaml(path: str | Path) -> Path:
    """A robot directory or a robot.yaml path -> the robot.yaml path."""
    path = Path(path)
    if path.is_dir():
        path = path / "robot.yaml"
    if not path.is_file():
        raise RobotDescriptionError(path, "", "no such robot description (expected a robot "
                                    "directory containing robot.yaml, or a robot.yaml file)")
    return path


def read_urdf(urdf_path: Path, yaml_path: Path, key: str) -> Urdf:
    """Parse a URDF (:mod:`uvms.model.urdf`); any problem becomes a one-line :class:`UrdfError`."""
    if not urdf_path.is_file():
        raise UrdfError(yaml_path, key, f"URDF file '{urdf_path}' does not exist")
    urdf = parse_urdf(urdf_path)
    for name, link in urdf.link_map.items():
        if link.inertial is not None:
            check_inertial(urdf_path, name, link.inertial)
    return urdf


def check_inertial(urdf_path: Path, link: str, inertial) -> None:
    """A physical rigid body: a finite mass >= 0 and a rotational inertia that is symmetric
    positive semi-definite and obeys the triangle inequality of principal moments
    (I_1 <= I_2 + I_3, which a real mass distribution always does)."""
    where = f"link '{link}'.inertial"
    m = inertial.mass
    if m is None or not np.isfinite(m) or m < 0:
        raise UrdfError(urdf_path, f"{where}.mass", f"expected a finite mass >= 0, found {m}")
    I = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)
    if not np.all(np.isfinite(I)):
        raise UrdfError(urdf_path, f"{where}.inertia", "expected finite ixx ... izz")
    scale = max(float(np.abs(I).max()), 1e-300)
    moments = np.linalg.eigvalsh(0.5 * (I + I.T))
    tol = 1e-9 * scale
    shown = np.array2string(moments, precision=4)
    if moments.min() < -tol:
        raise UrdfError(urdf_path, f"{where}.inertia", f"not positive semi-definite (principal moments "
                        f"{shown}; check |ixy| <= sqrt(ixx iyy) and the signs)")
    if moments.max() > moments.sum() - moments.max() + tol:
        raise UrdfError(urdf_path, f"{where}.inertia", f"principal moments {shown} break the triangle "
                        "inequality (the largest exceeds the sum of the others): no mass distribution "
                        "has them")


def link_primitive(urdf: Urdf, link: str) -> Primitive | None:
    """The first collision (else visual) primitive of a link, or None."""
    lk = urdf.link_map[link]
    for element in list(lk.collisions) + list(lk.visuals):
        g = element.geometry
        T = element.origin if element.origin is not None else np.eye(4)
        if g.cylinder is not None:
            return Primitive("cylinder", (g.cylinder.radius, g.cylinder.length), T[:3, :3], T[:3, 3])
        if g.box is not None:
            return Primitive("box", tuple(float(s) for s in g.box.size), T[:3, :3], T[:3, 3])
        if g.sphere is not None:
            return Primitive("sphere", (g.sphere.radius,), T[:3, :3], T[:3, 3])
    return None


def _hydro_frame(prim: Primitive | None) -> tuple[np.ndarray, np.ndarray]:
    if prim is None:
        return np.eye(3), np.zeros(3)
    if prim.kind == "cylinder":
        return prim.R @ _R_CYL, prim.p.copy()
    return prim.R.copy(), prim.p.copy()


def _need_primitive(sec: Section, key: str, prim: Primitive | None, kinds: tuple[str, ...]) -> Primitive:
    if prim is None or prim.kind not in kinds:
        found = "none" if prim is None else prim.kind
        raise sec.fail(key, f"needs a {' or '.join(kinds)} collision/visual primitive on the "
                       f"link in the URDF (found {found}); give the dimensions explicitly instead")
    return prim


def _check_added_mass(sec: Section, key: str, M: np.ndarray) -> np.ndarray:
    if not np.allclose(M, M.T, atol=1e-9 * max(1.0, np.abs(M).max())):
        raise sec.fail(key, "added-mass matrix is not symmetric")
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if eig.min() < -1e-9 * max(1.0, abs(eig.max())):
        raise sec.fail(key, f"added-mass matrix is not positive semi-definite (smallest "
                       f"eigenvalue {eig.min():.4g})")
    return 0.5 * (M + M.T)


def _sname_block(sec: Section, kind: str, rho: float, per_speed: bool = False) -> np.ndarray:
    """Read ``sname: {...}`` with optional ``nondimensional: {length, reference_speed}``
    (``per_speed``: speed-proportional terms, per m/s of surge speed, so no reference speed)."""
    coeffs = sec.section("sname")
    values = {}
    for name in coeffs.keys():
        try:
            term = hd.parse_sname(str(name))
        except ValueError:
            raise coeffs.fail(str(name), "not an SNAME derivative name (e.g. Xudot, Yv, Xuu)") from None
        if term.kind != kind:
            raise coeffs.fail(str(name), f"is a {term.kind.replace('_', '-')} derivative; "
                              f"expected a {kind.replace('_', '-')} one here")
        values[str(name)] = coeffs.number(str(name))
    coeffs.finish()
    if not values:
        raise sec.fail("sname", "expected at least one SNAME derivative (e.g. Xudot: -1.2)")
    if kind == "quadratic":
        cross = [n for n in values if hd.parse_sname(n).row != hd.parse_sname(n).col]
        if cross:
            raise coeffs.fail(cross[0], "only self-quadratic terms (Xuu, Yvv, Zww, Kpp, Mqq, Nrr) are "
                              "supported; a coupling term like this one would be dropped")
    length, speed = None, 1.0
    if "nondimensional" in sec:
        nd = sec.section("nondimensional")
        length = nd.number("length", min=0.0, strict_min=True)
        if kind == "linear" and not per_speed:
            speed = nd.number("reference_speed", min=0.0, strict_min=True)
        nd.finish()
    return hd.sname_matrix(values, kind, rho=rho, length=length, speed=speed)


def _added_mass(sec: Section, prim: Primitive | None, rho: float) -> np.ndarray:
    key = "added_mass"
    value = sec.raw(key)
    if isinstance(value, str):  # "added_mass: slender_cylinder" -> dimensions from the URDF
        value = {value: {}}
    am = Section(value, sec.file, sec.path(key), sec.error, ADDED_MASS)
    forms = [k for k in ("matrix", "sname", "slender_cylinder", "ellipsoid") if k in am.data]
    if len(forms) != 1:
        raise sec.fail(key, "give exactly one of 'matrix', 'sname', 'slender_cylinder', "
                       f"'ellipsoid' (found {forms or 'none'})")
    form = forms[0]
    if form == "matrix":
        M = am.matrix("matrix", (6, 6))
        am.finish()
    elif form == "sname":
        M = -_sname_block(am, "added_mass", rho)
        am.finish()
    elif form == "slender_cylinder":
        cyl = am.section("slender_cylinder")
        if "radius" in cyl and "length" in cyl:
            r, length = cyl.number("radius", min=0.0), cyl.number("length", min=0.0)
        else:
            p = _need_primitive(sec, f"{key}.slender_cylinder", prim, ("cylinder",))
            r, length = p.size
            r, length = cyl.number("radius", r, min=0.0), cyl.number("length", length, min=0.0)
        cyl.finish()
        am.finish()
        M = hd.slender_cylinder_added_mass(r, length, rho)
    else:
        ell = am.section("ellipsoid")
        if ("a" in ell) != ("b" in ell):
            raise sec.fail(f"{key}.ellipsoid", "give both semi-axes 'a' and 'b', or neither (from the URDF)")
        if "a" in ell and "b" in ell:
            a, b = ell.number("a", min=0.0), ell.number("b", min=0.0)
        else:
            p = _need_primitive(sec, f"{key}.ellipsoid", prim, ("cylinder", "sphere"))
            a, b = (p.size[1] / 2, p.size[0]) if p.kind == "cylinder" else (p.size[0], p.size[0])
        ell.finish()
        am.finish()
        if b > a:
            raise sec.fail(f"{key}.ellipsoid", f"expected a prolate spheroid a >= b, found a={a}, b={b}")
        M = hd.ellipsoid_added_mass(a, b, rho)
    return _check_added_mass(sec, f"{key}.{form}", M)


def _linear_block(dm: Section, key: str, rho: float, per_speed: bool) -> np.ndarray:
    """``linear`` (D_L) or ``speed_proportional`` (D_U, per m/s of surge speed): a ``matrix``, a
    ``diagonal`` or SNAME linear derivatives; its symmetric part must be PSD (no energy made)."""
    lin = dm.section(key)
    if "matrix" in lin:
        D = lin.matrix("matrix", (6, 6))
    elif "diagonal" in lin:
        D = np.diag(lin.vector("diagonal", 6, min=0.0))
    else:
        D = -_sname_block(lin, "linear", rho, per_speed)
    lin.finish()
    sym = 0.5 * (D + D.T)
    eig = np.linalg.eigvalsh(sym)
    if eig.min() < -1e-9 * max(1.0, abs(eig.max())):
        raise lin.fail("", f"{key} damping would create energy: its symmetric part has "
                       f"the negative eigenvalue {eig.min():.4g}") from None
    return D


def _damping(sec: Section, prim: Primitive | None, rho: float):
    D_L = np.zeros((6, 6))
    D_U = np.zeros((6, 6))
    d_q = np.zeros(6)
    strips = (np.zeros(0), np.zeros(0), np.zeros(0))
    if "damping" not in sec:
        return D_L, D_U, d_q, strips
    dm = sec.section("damping")
    if "linear" in dm:
        D_L = _linear_block(dm, "linear", rho, per_speed=False)
    if "speed_proportional" in dm:
        D_U = _linear_block(dm, "speed_proportional", rho, per_speed=True)
    if "quadratic" in dm:
        quad = dm.section("quadratic")
        if "diagonal" in quad:
            d_q = quad.vector("diagonal", 6, min=0.0)
        else:
            Q = -_sname_block(quad, "quadratic", rho)
            if np.any(np.diag(Q) < 0):
                raise quad.fail("sname", "quadratic damping derivatives must be <= 0 (SNAME sign)")
            d_q = np.diag(Q).copy()
        quad.finish()
    if "axial" in dm:
        ax = dm.section("axial")
        cd = ax.number("cd", min=0.0)
        if "area" in ax:
            area = ax.number("area", min=0.0)
        else:
            p = _need_primitive(dm, "axial", prim, ("cylinder",))
            area = np.pi * p.size[0] ** 2
        ax.finish()
        d_q[0] += 0.5 * rho * cd * area
    if "cross_flow" in dm:
        cf = dm.section("cross_flow")
        cd = cf.number("cd", None, min=0.0) if "cd" in cf else None
        cd_y = cf.number("cd_y", cd, min=0.0)
        cd_z = cf.number("cd_z", cd, min=0.0)
        if cd_y is None or cd_z is None:
            raise cf.fail("cd", "give 'cd' or both 'cd_y' and 'cd_z'")
        if "height" in cf or "breadth" in cf or "x_range" in cf:
            height = cf.number("height", min=0.0)
            breadth = cf.number("breadth", min=0.0)
            x0, x1 = cf.vector("x_range", 2)
        else:
            p = _need_primitive(dm, "cross_flow", prim, ("cylinder",))
            height = breadth = 2.0 * p.size[0]
            x0, x1 = -p.size[1] / 2, p.size[1] / 2
        n = int(cf.number("strips", 20, min=1))
        cf.finish()
        if x1 <= x0:
            raise dm.fail("cross_flow.x_range", f"expected x0 < x1, found [{x0}, {x1}]")
        strips = hd.make_strips(x0, x1, n, rho, cd_y, cd_z, height, breadth)
    dm.finish()
    return D_L, D_U, d_q, strips


def _origin(sec: Section, default: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    if "origin" not in sec:
        return default
    o = sec.section("origin")
    p = o.vector("xyz", 3, [0.0, 0.0, 0.0])
    R = rpy_to_matrix(o.vector("rpy", 3, [0.0, 0.0, 0.0]))
    o.finish()
    return R, p


def _link_hydro(sec: Section, link: str, urdf: Urdf, env: Environment) -> LinkHydro:
    rho = env.water_density
    prim = link_primitive(urdf, link)
    R, p = _origin(sec, _hydro_frame(prim))
    vol = sec.raw("volume", 0.0)
    if vol not in (0, 0.0) and urdf.link_map[link].inertial is None:
        raise sec.fail("volume", f"link '{link}' displaces water but has no <inertial> in the URDF: buoyancy "
                       "would act on a massless link; give it a mass and inertia")
    if vol == "geometry":
        if prim is None:
            raise sec.fail("volume", "'geometry' needs a collision/visual primitive in the URDF")
        vol = prim.volume
    else:
        vol = sec.number("volume", 0.0, min=0.0)
    cb_default = prim.p if prim is not None else np.zeros(3)
    cb = sec.vector("center_of_buoyancy", 3, list(cb_default))
    M_A = np.zeros((6, 6))
    if "added_mass" in sec:
        M_A = _added_mass(sec, prim, rho)
    D_L, D_U, d_q, (sx, scy, scz) = _damping(sec, prim, rho)
    sec.finish()
    return LinkHydro(link, float(vol), cb, R, p, M_A, D_L, d_q, sx, scy, scz, D_U)


def _thrusters(top: Section, urdf: Urdf) -> tuple[Thruster, ...]:
    out = []
    names = set()
    for sec in top.items("thrusters", []):
        name = sec.string("name")
        if name in names:
            raise sec.fail("name", f"duplicate thruster name '{name}'")
        names.add(name)
        link = sec.string("link")
        if link not in urdf.link_map:
            raise sec.fail("link", f"link '{link}' is not in the URDF{closest(link, urdf.link_map)}; "
                           f"valid links: {sorted(urdf.link_map)}")
        pos = sec.vector("position", 3)
        axis = sec.vector("axis", 3)
        n = np.linalg.norm(axis)
        if n < 1e-9:
            raise sec.fail("axis", "thruster axis must be a non-zero vector")
        max_force = sec.number("max_force", min=0.0, strict_min=True)
        sec.finish()
        out.append(Thruster(name, link, pos, axis / n, max_force))
    return tuple(out)


def read_description(path: str | Path, water_density: float | None = None,
                     payload: bool = False) -> RobotDescription:
    """Read and validate a robot directory (or its robot.yaml).

    ``payload``: the description of an object that robots carry (:mod:`uvms.model.payload`):
    the same file without actuators (no ``thrusters``, ``base_actuation`` or ``joints``), whose
    ``end_effector`` defaults to the base link.

    ``water_density`` [kg/m^3]: the water the robot is in (a mission's), which replaces the
    description's ``environment.water_density`` (its value for the robot alone: ``uvms info``,
    the Python API) in every quantity derived from rho: buoyancy, added mass and damping from
    the geometry, SNAME coefficients given non-dimensionally.

    Raises:
        RobotDescriptionError, UrdfError: with the file, key and expectation in one line.
    """
    yaml_path = resolve_robot_yaml(path)
    top = Section(load_yaml(yaml_path, RobotDescriptionError), yaml_path, "", RobotDescriptionError,
                  OBJECT_DESCRIPTION if payload else ROBOT_DESCRIPTION)
    name = top.string("name", yaml_path.parent.name)
    top.raw("description", "")
    urdf_path = (yaml_path.parent / top.string("urdf")).resolve()
    urdf = read_urdf(urdf_path, yaml_path, "urdf")

    env_sec = top.section("environment", {})
    rho = env_sec.number("water_density", 1025.0, min=0.0, strict_min=True)
    env = Environment(rho if water_density is None else float(water_density),
                      env_sec.number("gravity", 9.81, min=0.0),
                      rho if "water_density" in env_sec.data else None)
    env_sec.finish()

    base_link = top.string("base_link")
    if base_link not in urdf.link_map:
        raise top.fail("base_link", f"link '{base_link}' is not in the URDF"
                       f"{closest(base_link, urdf.link_map)}; valid links: {sorted(urdf.link_map)}")
    children = {j.child for j in urdf.joint_map.values()}
    roots = [name for name in urdf.link_map if name not in children]
    if roots != [base_link]:
        raise top.fail("base_link", f"'{base_link}' must be the URDF's root link "
                       f"({roots}), to which the free-flyer joint attaches")
    end_effector = top.string("end_effector", base_link) if payload else top.string("end_effector")
    if end_effector not in urdf.link_map:
        raise top.fail("end_effector", f"link '{end_effector}' is not in the URDF"
                       f"{closest(end_effector, urdf.link_map)}; valid links: {sorted(urdf.link_map)}")

    links_sec = top.section("links", {})
    links = []
    for link in links_sec.keys():
        if link not in urdf.link_map:
            raise links_sec.fail(str(link), f"link '{link}' is not in the URDF"
                                 f"{closest(str(link), urdf.link_map)}; valid links: "
                                 f"{sorted(urdf.link_map)}")
        links.append(_link_hydro(links_sec.section(str(link)), str(link), urdf, env))
    links_sec.finish(extra_valid=links_sec.keys())

    armature = {}
    if not payload and "joints" in top:
        jsec = top.section("joints")
        movable = sorted(n for n, j in urdf.joint_map.items() if j.type != "fixed")
        for jname in jsec.keys():
            if jname not in movable:
                raise jsec.fail(str(jname), f"joint '{jname}' is not a movable joint of the URDF"
                                f"{closest(str(jname), movable)}; valid joints: {movable}")
            js = jsec.section(str(jname))
            armature[str(jname)] = js.number("armature", 0.0, min=0.0)
            js.finish()
        jsec.finish(extra_valid=jsec.keys())

    thrusters = () if payload else _thrusters(top, urdf)
    base_act = None
    if not payload and "base_actuation" in top:
        ba = top.section("base_actuation")
        base_act = np.concatenate((ba.vector("max_force", 3, min=0.0),
                                   ba.vector("max_moment", 3, min=0.0)))
        ba.finish()
        if np.any(base_act <= 0):
            raise top.fail("base_actuation", f"limits must be > 0, found {base_act.tolist()}")
    top.finish()
    return RobotDescription(name, yaml_path, urdf_path, base_link, end_effector, env,
                            tuple(links), thrusters, base_act, armature, urdf)
