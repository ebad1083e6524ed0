"""Zonal gravity (sim_core.models.gravity) against closed forms and a published surface value.

* J2 only: the classical J2 acceleration (e.g. Curtis, Orbital Mechanics for Engineering
  Students, chapter on orbital perturbations; D. Eagle, "Orbital Mechanics with MATLAB",
  j2eqm.m; Vallado, Fundamentals of Astrodynamics and Applications, sec. 8.6):
      a_x = -mu x / r^3 [1 - 1.5 J2 (Re/r)^2 (5 z^2/r^2 - 1)], a_y likewise with y,
      a_z = -mu z / r^3 [1 - 1.5 J2 (Re/r)^2 (5 z^2/r^2 - 3)].
* Point mass: -mu r / r^3.
* J2..J8: the acceleration is the gradient of the potential U = mu/r (1 - sum ...), with U > 0
  (attractive convention), checked by central finite differences of `potential`.
* Surface value: WGS-84 normal gravity at the equator, gamma_e = 9.7803253359 m/s^2 (NIMA
  TR8350.2, 3rd ed., table 3.4), includes the centrifugal term omega^2 a; the gravitation alone
  is gamma_e + omega^2 a with omega = 7292115e-11 rad/s and a = 6378137 m (table 3.1), i.e.
  9.8142410 m/s^2 = 32.19895 ft/s^2. At the pole gamma_p = 9.8321849378 m/s^2 (table 3.4) has
  no centrifugal part: 32.25783 ft/s^2.
"""

import math

import numpy as np

from sim_core.models import constants as C
from sim_core.models import frames, gravity

M_PER_FT = 0.3048
MU = C.MU_FT3_S2
RE = C.RE_EQUATORIAL_FT
J2 = C.J_ZONAL[0]

POSITIONS_FT = [
    np.array([RE, 0.0, 0.0]),  # equator surface
    np.array([0.0, 0.0, C.RE_POLAR_FT + 1.0e5]),  # over the pole
    np.array([1.32e7, -1.37e7, 8.70e6]),  # ~28 deg N, low orbit
    np.array([-4.0e6, 2.5e7, -1.1e7]),  # southern, higher
    np.array([3.0e7, 3.0e7, 3.0e7]),  # 45 deg geocentric, far
    np.array([2.0e7, 1.0e5, -6.0e6]),
]


def j2_closed_form(r: np.ndarray) -> np.ndarray:
    x, y, z = r
    rn = float(np.linalg.norm(r))
    k = 1.5 * J2 * (RE / rn) ** 2
    zz = 5.0 * z * z / (rn * rn)
    f = -MU / rn**3
    return np.array(
        [f * x * (1 - k * (zz - 1)), f * y * (1 - k * (zz - 1)), f * z * (1 - k * (zz - 3))]
    )


def test_j2_only_matches_closed_form():
    worst = 0.0
    for r in POSITIONS_FT:
        got = frames.numeric(gravity.acceleration(r, j_zonal=(J2,)))
        ref = j2_closed_form(r)
        rel = float(np.linalg.norm(got - ref) / np.linalg.norm(ref))
        worst = max(worst, rel)
        assert rel <= 1.0e-12
    print(f"J2 closed form: worst relative error {worst:.2e}")


def test_point_mass():
    for r in POSITIONS_FT:
        got = frames.numeric(gravity.acceleration(r, j_zonal=()))
        ref = -MU * r / float(np.linalg.norm(r)) ** 3
        assert float(np.linalg.norm(got - ref) / np.linalg.norm(ref)) <= 1.0e-14
        u = float(frames.numeric(gravity.potential(r, j_zonal=()))[0])
        assert abs(u - MU / float(np.linalg.norm(r))) <= 1.0e-14 * u


def test_full_field_is_gradient_of_potential():
    """J2..J8 (thesis table 3.1): a = grad U, central differences, step 100 ft."""
    step = 100.0
    worst = 0.0
    for r in POSITIONS_FT:
        got = frames.numeric(gravity.acceleration(r))
        fd = np.empty(3)
        for k in range(3):
            e = np.zeros(3)
            e[k] = step
            up = float(frames.numeric(gravity.potential(r + e))[0])
            dn = float(frames.numeric(gravity.potential(r - e))[0])
            fd[k] = (up - dn) / (2.0 * step)
        rel = float(np.linalg.norm(got - fd) / np.linalg.norm(got))
        worst = max(worst, rel)
        assert rel <= 1.0e-7
        # and the higher zonals do change the field (J3..J8 are not dropped)
        j2_only = frames.numeric(gravity.acceleration(r, j_zonal=(J2,)))
        assert float(np.linalg.norm(got - j2_only)) > 0.0
    print(f"finite-difference gradient: worst relative error {worst:.2e}")


def test_surface_magnitude_wgs84_normal_gravity():
    omega_wgs84 = 7292115e-11  # rad/s, NIMA TR8350.2 table 3.1
    a_m = 6378137.0
    ref_eq = (9.7803253359 + omega_wgs84**2 * a_m) / M_PER_FT  # 32.19895 ft/s^2
    g = frames.numeric(gravity.acceleration(np.array([a_m / M_PER_FT, 0.0, 0.0])))
    mag = float(np.linalg.norm(g))
    print(f"equator: |g| = {mag:.5f} ft/s^2, reference {ref_eq:.5f} ft/s^2")
    assert abs(mag - ref_eq) <= 1.0e-3 * ref_eq
    assert g[0] < 0.0  # toward the centre
    ref_pole = 9.8321849378 / M_PER_FT  # 32.25783 ft/s^2
    g = frames.numeric(gravity.acceleration(np.array([0.0, 0.0, 6356752.314245 / M_PER_FT])))
    mag = float(np.linalg.norm(g))
    print(f"pole: |g| = {mag:.5f} ft/s^2, reference {ref_pole:.5f} ft/s^2")
    assert abs(mag - ref_pole) <= 1.0e-3 * ref_pole
    assert g[2] < 0.0


def test_symbolic_and_numeric_agree():
    import casadi as ca

    r = ca.SX.sym("r", 3)
    f = ca.Function("g", [r], [gravity.acceleration(r)])
    for p in POSITIONS_FT:
        a_sym = np.asarray(f(p)).ravel()
        a_num = frames.numeric(gravity.acceleration(p))
        assert float(np.max(np.abs(a_sym - a_num))) <= 1.0e-12 * math.hypot(*a_num)
