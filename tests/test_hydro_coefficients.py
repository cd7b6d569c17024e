"""The hydrodynamic coefficients uvms derives from the geometry, against the published formulas.

Every term is computed here by hand from the robot.yaml files and the URDF geometry (read with
yourdfpy, not with uvms' URDF reader): the cross-flow strips rho/2 Cd h dx, the axial drag
1/2 rho Cd A, the strip-theory added mass of a slender cylinder and Lamb's k-factors of a prolate
spheroid, the last checked against Lamb's defining integrals evaluated by quadrature, so that
neither closed form (Fossen's in uvms, Lamb's in tests/oracles.py) is its own reference. The
last tests check that every coefficient of every shipped description equals the oracle's own
derivation (:func:`oracles.hand_hydro`), which the loop-level tests use instead of uvms' values.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
import yourdfpy
from conftest import FULL_BASE_ACTUATION, ROOT, urdf_joint, urdf_link, urdf_robot
from oracles import hand_hydro, lamb_k_factors, spheroid_added_mass

from uvms import load_robot
from uvms.model.hydrodynamics import ellipsoid_added_mass
from uvms.model.payload import load_payload

RHO = 1025.0
# every shipped description: robot directory -> loader
DESCRIPTIONS = {"robots/phoenix": load_robot, "robots/eelume": load_robot,
                "robots/examples/box_rov_so100": load_robot, "objects/pipe": load_payload}
ROUND_OFF = 1e-14  # relative: the same formula evaluated in another order


def yaml_links(directory: str) -> dict:
    """The ``links`` section of a robot.yaml (YAML anchors and merge keys resolved)."""
    return yaml.safe_load((ROOT / directory / "robot.yaml").read_text())["links"]


def urdf_cylinder(directory: str, link: str) -> tuple[float, float]:
    """(radius, length) of the link's collision cylinder, read with yourdfpy."""
    path = next((ROOT / directory).glob("*.urdf"))
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                              build_collision_scene_graph=False, load_collision_meshes=False)
    cyl = urdf.link_map[link].collisions[0].geometry.cylinder
    return cyl.radius, cyl.length


def uvms_link(directory: str, link: str, water_density: float | None = None):
    desc = DESCRIPTIONS[directory](ROOT / directory, water_density=water_density).description
    return next(lh for lh in desc.links if lh.link == link)


def links_with(part: str) -> list[tuple[str, str]]:
    """(directory, link) of every shipped link whose damping has ``part``."""
    return [(d, name) for d in DESCRIPTIONS for name, sec in yaml_links(d).items()
            if part in ((sec or {}).get("damping") or {})]


def test_every_shipped_cross_flow_and_axial_link_is_listed():
    """Not vacuous: the robots' slender links all carry strips and axial drag."""
    strips, axial = links_with("cross_flow"), links_with("axial")
    assert len(strips) == 12 and len(axial) == 11  # Phoenix 4 / 3, Eelume 5, box ROV 2, pipe 1
    assert ("robots/phoenix", "hull") in strips and ("robots/phoenix", "hull") not in axial


# -- cross-flow strips and axial drag -------------------------------------------------------------
@pytest.mark.parametrize("directory, link", links_with("cross_flow"))
def test_cross_flow_strips_are_half_rho_cd_width_dx(directory, link):
    """Strip theory (docs/physics.md, Fossen 2011 sec. 6.5): a strip of length dx and width h
    across the flow feels dF = -(rho/2) Cd h v|v| dx, so its coefficient is (rho/2) Cd h dx; the
    strips tile [x0, x1] at their mid-points. Without explicit dimensions a URDF cylinder gives
    h = b = 2r and [x0, x1] = [-l/2, l/2]; the strips default to 20."""
    cf = yaml_links(directory)[link]["damping"]["cross_flow"]
    cd_y, cd_z = cf.get("cd_y", cf.get("cd")), cf.get("cd_z", cf.get("cd"))
    if "x_range" in cf:
        h, b, (x0, x1) = cf["height"], cf["breadth"], cf["x_range"]
    else:
        r, length = urdf_cylinder(directory, link)
        h = b = 2.0 * r
        x0, x1 = -0.5 * length, 0.5 * length
    n = cf.get("strips", 20)
    dx = (x1 - x0) / n
    lh = uvms_link(directory, link)
    assert lh.strip_x.size == lh.strip_cy.size == lh.strip_cz.size == n
    np.testing.assert_allclose(lh.strip_x, [x0 + (i + 0.5) * dx for i in range(n)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(lh.strip_cy, RHO / 2 * cd_y * h * dx, rtol=ROUND_OFF)
    np.testing.assert_allclose(lh.strip_cz, RHO / 2 * cd_z * b * dx, rtol=ROUND_OFF)
    # the whole link in a uniform cross flow: (rho/2) Cd h (x1 - x0) v|v|, the published total
    assert lh.strip_cy.sum() == pytest.approx(RHO / 2 * cd_y * h * (x1 - x0), rel=ROUND_OFF)
    assert lh.strip_cz.sum() == pytest.approx(RHO / 2 * cd_z * b * (x1 - x0), rel=ROUND_OFF)


def test_phoenix_hull_strips_are_the_published_coefficients():
    """docs/physics.md: Cd_y = 0.5, Cd_z = 0.6 on a 0.53 m height and breadth over the 5.3 m
    hull, 20 strips: 1025/2 0.5 0.53 0.265 = 35.99 kg/m per sway strip, 43.19 per heave strip."""
    lh = uvms_link("robots/phoenix", "hull")
    np.testing.assert_allclose(lh.strip_cy, 1025.0 / 2 * 0.5 * 0.53 * 0.265, rtol=ROUND_OFF)
    np.testing.assert_allclose(lh.strip_cz, 1025.0 / 2 * 0.6 * 0.53 * 0.265, rtol=ROUND_OFF)
    assert lh.strip_cy[0] == pytest.approx(35.99, abs=0.005)
    assert lh.strip_cz[0] == pytest.approx(43.19, abs=0.005)
    assert lh.strip_x[0] == pytest.approx(-2.5175) and lh.strip_x[-1] == pytest.approx(2.5175)


@pytest.mark.parametrize("directory, link", links_with("axial"))
def test_axial_drag_is_half_rho_cd_area(directory, link):
    """X = -(1/2) rho Cd A u|u| on the frontal area A (pi r^2 of the URDF cylinder unless given),
    added to the surge quadratic coefficient d_1; none of these links has a surge ``quadratic``
    term of its own, and the other five quadratic coefficients stay zero."""
    dm = yaml_links(directory)[link]["damping"]
    assert "quadratic" not in dm
    ax = dm["axial"]
    area = ax["area"] if "area" in ax else np.pi * urdf_cylinder(directory, link)[0] ** 2
    lh = uvms_link(directory, link)
    assert lh.quadratic_damping[0] == pytest.approx(0.5 * RHO * ax["cd"] * area, rel=ROUND_OFF)
    np.testing.assert_array_equal(lh.quadratic_damping[1:], 0.0)


def test_eelume_axial_drag_figure():
    """Eelume: Cd 0.15 on pi 0.085^2 m^2: 1/2 1025 0.15 0.02270 = 1.7449 kg/m on every link."""
    for i in range(1, 6):
        assert uvms_link("robots/eelume", f"link{i}").quadratic_damping[0] == pytest.approx(1.7449, abs=5e-5)


def test_phoenix_surge_drag_is_the_published_cd0():
    """X = -(rho/2) L^2 Cd0 u|u|, Cd0 = 0.00385, L = 5.3 m (Healey and Lienard 1993): 55.43 kg/m."""
    lh = uvms_link("robots/phoenix", "hull")
    assert lh.quadratic_damping[0] == pytest.approx(0.5 * 1025.0 * 5.3**2 * 0.00385, rel=ROUND_OFF)
    assert lh.quadratic_damping[0] == pytest.approx(55.43, abs=0.005)
    np.testing.assert_array_equal(lh.quadratic_damping[1:], 0.0)


def test_axial_drag_adds_to_a_given_surge_drag(write_robot):
    """``axial`` and ``quadratic`` add up in d_1 (docs/vehicles.md, "they add up")."""
    urdf = urdf_robot("r", urdf_link("base", 10.0, geometry='<cylinder radius="0.1" length="1.0"/>'))
    data = {"base_link": "base", "end_effector": "base", "base_actuation": FULL_BASE_ACTUATION,
            "links": {"base": {"volume": 0.0098, "damping": {
                "quadratic": {"diagonal": [3.0, 4.0, 5.0, 0.1, 0.2, 0.3]}, "axial": {"cd": 0.8}}}}}
    lh = load_robot(write_robot(urdf, data)).description.links[0]
    axial = 0.5 * RHO * 0.8 * np.pi * 0.1**2
    np.testing.assert_allclose(lh.quadratic_damping, [3.0 + axial, 4.0, 5.0, 0.1, 0.2, 0.3], rtol=ROUND_OFF)


def test_the_water_density_of_a_mission_scales_what_the_geometry_gives():
    """In fresh water (a mission's 1000 kg/m^3) strips, axial drag and added mass from the geometry
    are 1000/1025 of the sea-water values; a dimensional ``linear`` diagonal stays as given."""
    sea = uvms_link("robots/eelume", "link3")
    fresh = uvms_link("robots/eelume", "link3", water_density=1000.0)
    ratio = 1000.0 / 1025.0
    for field in ("strip_cy", "strip_cz", "quadratic_damping", "added_mass"):
        np.testing.assert_allclose(getattr(fresh, field), ratio * getattr(sea, field), rtol=ROUND_OFF,
                                   atol=0, err_msg=field)
    np.testing.assert_array_equal(fresh.linear_damping, sea.linear_damping)
    assert np.abs(sea.strip_cy).max() > 0


# -- added mass of a slender cylinder --------------------------------------------------------------
def cylinder_added_mass(r: float, length: float, rho: float = RHO) -> np.ndarray:
    """Strip theory: the 2-D added mass rho pi r^2 of a circle per unit length in sway and heave,
    integrated over [-l/2, l/2] (with x^2 for pitch and yaw, l^3/12); surge 10 % of the displaced
    mass, roll none (docs/physics.md)."""
    m = rho * np.pi * r * r * length
    return np.diag([0.1 * m, m, m, 0.0, m * length**2 / 12.0, m * length**2 / 12.0])


@pytest.mark.parametrize("directory, link, r, length", [
    ("robots/examples/box_rov_so100", "upper_arm", 0.0275, 0.142),  # explicit in robot.yaml
    ("robots/examples/box_rov_so100", "lower_arm", 0.0245, 0.157),
    ("objects/pipe", "pipe", 0.1, 2.0),  # the URDF cylinder
])
def test_slender_cylinder_added_mass(directory, link, r, length):
    spec = yaml_links(directory)[link]["added_mass"]
    if spec == "slender_cylinder":
        assert urdf_cylinder(directory, link) == (r, length)
    else:
        assert spec["slender_cylinder"] == {"radius": r, "length": length}
    np.testing.assert_allclose(uvms_link(directory, link).added_mass, cylinder_added_mass(r, length),
                               rtol=ROUND_OFF, atol=0)


def test_slender_cylinder_takes_what_is_not_given_from_the_urdf(write_robot):
    """``slender_cylinder: {radius: r}`` on a URDF cylinder: the length is the cylinder's."""
    urdf = urdf_robot("r", urdf_link("base", 10.0, geometry='<cylinder radius="0.1" length="0.8"/>'))
    data = {"base_link": "base", "end_effector": "base", "base_actuation": FULL_BASE_ACTUATION,
            "links": {"base": {"volume": 0.025, "added_mass": {"slender_cylinder": {"radius": 0.12}}}}}
    lh = load_robot(write_robot(urdf, data)).description.links[0]
    np.testing.assert_allclose(lh.added_mass, cylinder_added_mass(0.12, 0.8), rtol=ROUND_OFF, atol=0)


# -- Lamb's k-factors of a prolate spheroid --------------------------------------------------------
def lamb_integrals(e: float, panels: int = 200) -> tuple[float, float]:
    """alpha0, beta0 from their definitions (Lamb 1932, sec. 373), for semi-axes a >= b = c:
    alpha0 = a b^2 int_0^inf dl / ((a^2 + l)^(3/2) (b^2 + l)), beta0 = a b^2 int_0^inf dl /
    ((a^2 + l)^(1/2) (b^2 + l)^2). With s = a / sqrt(a^2 + l) both become integrals over [0, 1]:
    alpha0 = (1 - e^2) int 2 s^2 / (1 - e^2 s^2) ds, beta0 = (1 - e^2) int 2 s^2 / (1 - e^2 s^2)^2
    ds, smooth for e < 1 (poles at s = 1/e), here by composite Gauss-Legendre quadrature, 16
    nodes on each of ``panels`` equal panels (for e <= 0.995, 100 and 200 panels agree to 4e-15)."""
    x, w = np.polynomial.legendre.leggauss(16)
    lo = np.arange(panels)[:, None] / panels
    s, w = lo + (x + 1.0) / (2 * panels), np.broadcast_to(w / (2 * panels), (panels, 16))
    d = 1.0 - e * e * s * s
    return (1.0 - e * e) * np.sum(w * 2 * s * s / d), (1.0 - e * e) * np.sum(w * 2 * s * s / d**2)


def spheroid_from_integrals(a: float, b: float, rho: float = RHO) -> np.ndarray:
    """M_A of the spheroid from the quadrature: k1 = alpha0 / (2 - alpha0), k2 = beta0 / (2 - beta0)
    of the displaced mass m, and Lamb's rotational factor
    k' = e^4 (beta0 - alpha0) / ((2 - e^2) (2 e^2 - (2 - e^2)(beta0 - alpha0))) of the displaced
    fluid's transverse moment of inertia m (a^2 + b^2) / 5."""
    e = np.sqrt(1.0 - (b / a) ** 2)
    alpha0, beta0 = lamb_integrals(e)
    m = rho * 4.0 / 3.0 * np.pi * a * b * b
    k1, k2 = alpha0 / (2.0 - alpha0), beta0 / (2.0 - beta0)
    kr = e**4 * (beta0 - alpha0) / ((2.0 - e**2) * (2.0 * e**2 - (2.0 - e**2) * (beta0 - alpha0)))
    return np.diag([k1 * m, k2 * m, k2 * m, 0.0, kr * m * (a * a + b * b) / 5, kr * m * (a * a + b * b) / 5])


ASPECTS = (1.05, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0)  # a / b


def test_the_quadrature_is_lambs():
    """The integrals satisfy alpha0 + 2 beta0 = 2 (Lamb: alpha0 + beta0 + gamma0 = 2) and give
    the sphere's 2/3 at e = 0."""
    for ratio in ASPECTS:
        alpha0, beta0 = lamb_integrals(np.sqrt(1.0 - ratio**-2))
        assert alpha0 + 2.0 * beta0 == pytest.approx(2.0, abs=1e-13)
        assert 0.0 < alpha0 < 2.0 / 3.0 < beta0 < 1.0
    np.testing.assert_allclose(lamb_integrals(0.0), [2.0 / 3.0, 2.0 / 3.0], rtol=1e-15)


@pytest.mark.parametrize("ratio", ASPECTS)
def test_ellipsoid_added_mass_is_lambs(ratio):
    """uvms' prolate spheroid (Fossen 2011 eq. 6.109-6.112) against Lamb's k-factors from the
    defining integrals, a = 0.5 m: every diagonal entry to round-off, nothing off the diagonal.

    Near a sphere the closed forms lose digits: 0.5 ln((1+e)/(1-e)) - e cancels to e^3/3, so
    alpha0 carries an absolute error of about 3 eps / e^2 (4e-15 at a/b = 1.05, e = 0.30), and
    the rotational factor's denominator 2 e^2 - (2 - e^2)(beta0 - alpha0) amplifies an error in
    alpha0 or beta0 43-fold in k' there (12 at 1.2, 5 at 1.5). Measured at 1.05: 1.1e-14
    (translations) and 3.1e-13 (rotations); from 1.5 on at most 2.0e-15 relative."""
    a = 0.5
    b = a / ratio
    want = spheroid_from_integrals(a, b)
    tol = np.array([5e-14] * 3 + [1e-12] * 3) if ratio < 1.4 else np.full(6, 1e-14)
    for name, got in (("uvms", ellipsoid_added_mass(a, b, RHO)),
                      ("the oracle, Lamb's k' I", spheroid_added_mass(a, b, RHO))):
        np.testing.assert_array_equal(got - np.diag(np.diag(got)), 0.0, err_msg=name)
        assert got[3, 3] == 0.0
        d, w = np.diag(got), np.diag(want)
        nonzero = w != 0
        rel = np.abs(d - w)[nonzero] / w[nonzero]
        assert np.all(rel <= tol[nonzero]), (name, rel)


def test_ellipsoid_limits():
    """Sphere: 1/2 of the displaced mass in translation, nothing in rotation. Slender (a/b = 1000):
    k1 follows the slender-body asymptote (b/a)^2 (ln(2a/b) - 1), whose next term is of relative
    order (b/a)^2 ln(2a/b) = 8e-6; k2 and k' tend to 1 from below (strip theory: each section's
    2-D added mass rho pi r^2)."""
    r = 0.3
    m = RHO * 4.0 / 3.0 * np.pi * r**3
    np.testing.assert_allclose(ellipsoid_added_mass(r, r, RHO), np.diag([0.5 * m] * 3 + [0.0] * 3),
                               rtol=1e-15)
    a, b = 1.0, 1e-3
    slender = np.diag(ellipsoid_added_mass(a, b, RHO))
    m = RHO * 4.0 / 3.0 * np.pi * a * b * b
    k1, k2, kr = slender[0] / m, slender[1] / m, slender[4] / (m * (a * a + b * b) / 5)
    assert k1 == pytest.approx((b / a) ** 2 * (np.log(2 * a / b) - 1.0), rel=5e-5)
    assert 0.0 < 1.0 - k2 < 1e-4 and 0.0 < 1.0 - kr < 1e-4
    np.testing.assert_allclose(lamb_k_factors(np.sqrt(1.0 - (b / a) ** 2)), [k1, k2, kr], rtol=1e-12)


@pytest.mark.parametrize("excess", [1e-7, 1e-8, 2e-9])
def test_nearly_spherical_ellipsoid_added_mass(excess):
    """a = (1 + excess) b, a hair from a sphere: the added mass is the sphere's to O(e^2) =
    O(2 excess), the rotational entries O(excess^2) >= 0. The closed forms cancel there (uvms
    took them down to excess = 1e-9 and got k1 = 0.50003626 at 1e-8, 0.5018 at 1.01e-9, and
    negative rotational entries); the series in e^2 holds to round-off."""
    b = 0.03
    a = b * (1.0 + excess)
    got, want = np.diag(ellipsoid_added_mass(a, b, RHO)), np.diag(spheroid_from_integrals(a, b))
    np.testing.assert_allclose(got[:3], want[:3], rtol=1e-9)
    assert np.all(got[4:] >= 0.0)


def test_ellipsoid_from_the_urdf_and_given_semi_axes(write_robot):
    """The loader's ``ellipsoid`` form: from a URDF cylinder (a = l/2, b = r, x_h along its axis),
    from a URDF sphere, and from given semi-axes on a box; and end to end, the cylinder laid along
    the link's x (URDF pitch pi/2) puts k1 m into the surge entry of M - M_RB at neutral."""
    along_x = '<origin rpy="0 1.5707963267948966 0"/><geometry>'  # the cylinder's z onto the link's x
    base = urdf_link("base", 10.0, geometry='<cylinder radius="0.1" length="0.8"/>')
    urdf = urdf_robot(
        "r", base.replace("<geometry>", along_x),
        urdf_joint("j1", "base", "ball", xyz=(0.0, 0.0, 0.3)),
        urdf_link("ball", 1.0, geometry='<sphere radius="0.05"/>'),
        urdf_joint("j2", "ball", "block", xyz=(0.0, 0.0, 0.3)),
        urdf_link("block", 1.0, geometry='<box size="0.2 0.1 0.1"/>'))
    data = {"base_link": "base", "end_effector": "block", "base_actuation": FULL_BASE_ACTUATION,
            "links": {"base": {"volume": 0.025, "added_mass": "ellipsoid"},
                      "ball": {"volume": 5e-4, "added_mass": {"ellipsoid": {}}},
                      "block": {"volume": 2e-3, "added_mass": {"ellipsoid": {"a": 0.12, "b": 0.05}}}}}
    robot = load_robot(write_robot(urdf, data))
    got = {lh.link: lh.added_mass for lh in robot.description.links}
    np.testing.assert_allclose(got["base"], spheroid_from_integrals(0.4, 0.1), rtol=1e-13, atol=0)
    m_ball = RHO * 4.0 / 3.0 * np.pi * 0.05**3
    np.testing.assert_allclose(got["ball"], np.diag([0.5 * m_ball] * 3 + [0.0] * 3), rtol=1e-15, atol=0)
    np.testing.assert_allclose(got["block"], spheroid_from_integrals(0.12, 0.05), rtol=1e-13, atol=0)
    q = robot.neutral()
    base_block = (robot.mass_matrix(q) - robot.rigid_body_mass_matrix(q))[:3, :3]
    # at neutral every h has x along the base's x: the spheroid's k1 m in surge, k2 m across
    want = np.diag(got["base"])[:3] + 0.5 * m_ball + np.diag(got["block"])[:3]
    np.testing.assert_allclose(base_block, np.diag(want), rtol=1e-13, atol=1e-13 * want.max())
    assert got["base"][1, 1] > 3.0 * got["base"][0, 0]  # a 4:1 spheroid: k2 / k1 = 0.860 / 0.082


# -- every coefficient, the oracle's derivation --------------------------------------------------
FIELDS = ("volume", "center_of_buoyancy", "R", "p", "added_mass", "linear_damping", "speed_damping",
          "quadratic_damping", "strip_x", "strip_cy", "strip_cz")


@pytest.mark.parametrize("directory", DESCRIPTIONS)
def test_every_derived_coefficient_is_the_oracles(directory):
    """The oracle of the dynamics and loop tests (tests/oracles.py) derives every link's volume,
    frame and coefficients itself from robot.yaml and the URDF; uvms' description holds the same
    values to round-off, link for link (the tests above anchor the oracle's formulas)."""
    robot = DESCRIPTIONS[directory](ROOT / directory)
    ours, theirs = hand_hydro(robot), robot.description.links
    assert [h.link for h in ours] == [lh.link for lh in theirs]
    for h, lh in zip(ours, theirs, strict=True):
        for field in FIELDS:
            want, got = np.asarray(getattr(h, field), float), np.asarray(getattr(lh, field), float)
            assert got.shape == want.shape, (lh.link, field)
            scale = max(1.0, float(np.abs(want).max(initial=0.0)))
            np.testing.assert_allclose(got, want, rtol=0, atol=ROUND_OFF * scale,
                                       err_msg=f"{lh.link}.{field}")


def test_the_oracle_reads_a_missions_water(tmp_path):
    """A mission's water density replaces the file's in the oracle too (a robot loaded for
    1000 kg/m^3): its strips are 1000/1025 of the sea-water ones."""
    sea = hand_hydro(load_robot(ROOT / "robots/eelume"))
    fresh = hand_hydro(load_robot(ROOT / "robots/eelume", water_density=1000.0))
    for s, f in zip(sea, fresh, strict=True):
        np.testing.assert_allclose(f.strip_cy, s.strip_cy * 1000.0 / 1025.0, rtol=ROUND_OFF)
        np.testing.assert_allclose(f.added_mass, s.added_mass * 1000.0 / 1025.0, rtol=ROUND_OFF)
