"""Apsides (sim_core.models.orbit) of Keplerian orbits built from known elements.

States are built from the elements with the perifocal formulas (Curtis, Orbital Mechanics for
Engineering Students, Algorithm 4.5; Vallado, Fundamentals of Astrodynamics and Applications,
algorithm RANDV):
    p = a (1 - e^2),  r_pqw = p / (1 + e cos nu) (cos nu, sin nu, 0),
    v_pqw = sqrt(mu / p) (-sin nu, e + cos nu, 0),
rotated to inertial axes by R3(-RAAN) R1(-i) R3(-argp); the vis-viva speed at perigee is
v_p = sqrt(mu (2 / r_p - 1 / a)). Altitudes are above the thesis mean radius REm (eq. 3.1).
"""

import math

import numpy as np
import pytest

from sim_core.models import constants as C
from sim_core.models.orbit import apsides

MU = C.MU_FT3_S2
NMI = C.FT_PER_NMI
TOL_NMI = 1.0e-6


def r3(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def r1(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def state_from_elements(a, e, inc, raan, argp, nu):
    p = a * (1.0 - e * e)
    r_pqw = p / (1.0 + e * math.cos(nu)) * np.array([math.cos(nu), math.sin(nu), 0.0])
    v_pqw = math.sqrt(MU / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0])
    q = r3(-raan) @ r1(-inc) @ r3(-argp)
    return q @ r_pqw, q @ v_pqw


RP = C.RE_MEAN_FT + 50.0 * NMI  # the thesis target orbit, 50 x 100 nmi (eq. 4.9)
RA = C.RE_MEAN_FT + 100.0 * NMI
A = 0.5 * (RP + RA)
E = (RA - RP) / (RA + RP)


def test_perigee_state_of_50_by_100_nmi():
    v_p = math.sqrt(MU * (2.0 / RP - 1.0 / A))  # vis-viva
    aps = apsides(np.array([RP, 0.0, 0.0]), np.array([0.0, v_p, 0.0]))
    assert aps.bound
    assert abs(aps.perigee_altitude_ft / NMI - 50.0) <= TOL_NMI
    assert abs(aps.apogee_altitude_ft / NMI - 100.0) <= TOL_NMI
    assert abs(aps.eccentricity - E) <= 1.0e-12


ORIENTATIONS = [(28.5, 0.0, 0.0), (51.6, 287.0, 120.0), (97.0, 45.0, 300.0)]


@pytest.mark.parametrize("nu_deg", [0.0, 37.0, 90.0, 179.0, 180.0, 250.0, 333.3])
@pytest.mark.parametrize(("inc_deg", "raan_deg", "argp_deg"), ORIENTATIONS)
def test_any_true_anomaly_and_orientation(nu_deg, inc_deg, raan_deg, argp_deg):
    angles = (math.radians(q) for q in (inc_deg, raan_deg, argp_deg, nu_deg))
    r, v = state_from_elements(A, E, *angles)
    aps = apsides(r, v)
    assert aps.bound
    assert abs(aps.perigee_altitude_ft / NMI - 50.0) <= TOL_NMI
    assert abs(aps.apogee_altitude_ft / NMI - 100.0) <= TOL_NMI
    assert abs(aps.eccentricity - E) <= 1.0e-10


def test_eccentric_and_circular_orbits():
    for hp, ha in ((200.0, 20000.0), (300.0, 300.0)):
        rp, ra = C.RE_MEAN_FT + hp * NMI, C.RE_MEAN_FT + ha * NMI
        a, e = 0.5 * (rp + ra), (ra - rp) / (ra + rp)
        r, v = state_from_elements(a, e, 0.3, 1.0, 2.0, 2.5)
        aps = apsides(r, v)
        assert aps.bound
        assert abs(aps.perigee_altitude_ft / NMI - hp) <= 1e-9 * ra / NMI + TOL_NMI
        assert abs(aps.apogee_altitude_ft / NMI - ha) <= 1e-9 * ra / NMI + TOL_NMI


def test_hyperbolic_and_parabolic_states_are_unbound():
    r = np.array([RP, 0.0, 0.0])
    v_esc = math.sqrt(2.0 * MU / RP)
    for factor in (1.0 + 1e-9, 1.1, 3.0):
        aps = apsides(r, np.array([0.0, factor * v_esc, 0.0]))
        assert not aps.bound
        assert aps.eccentricity >= 1.0
    # radial escape (degenerate h = 0)
    aps = apsides(r, np.array([1.2 * v_esc, 0.0, 0.0]))
    assert not aps.bound
    # hyperbola from elements, e = 1.5, at nu = 30 deg
    a_h = -RP / (1.5 - 1.0)
    r_h, v_h = state_from_elements(a_h, 1.5, 0.2, 0.3, 0.4, math.radians(30.0))
    aps = apsides(r_h, v_h)
    assert not aps.bound
    assert abs(aps.eccentricity - 1.5) <= 1e-12
