"""Frames of thesis 3.1 (sim_core.models.frames) against independent references.

Geodetic <-> ECEF on the WGS-84 ellipsoid is checked against published test points (each with
its source below), every one given in metres and converted here with the exact international
foot (1 ft = 0.3048 m). WGS-84: a = 6378137 m, b = 6356752.314245 m (NIMA TR8350.2, table 3.1
and 7.1). The WGS-84 axes are passed explicitly (a_ft, b_ft) because the thesis ellipsoid
(the defaults) has a slightly different polar radius. The round trips and the local-horizontal
checks use hand-derivable closed forms (rotation matrices, the ellipsoid's normal).
"""

import math

import numpy as np
import pytest

from sim_core.models import constants as C
from sim_core.models import frames
from sim_core.sim.case import Case

M_PER_FT = 0.3048  # exact
A_WGS84_FT = 6378137.0 / M_PER_FT  # NIMA TR8350.2 table 3.1: a = 6378137 m
B_WGS84_FT = 6356752.314245 / M_PER_FT  # NIMA TR8350.2 table 7.1: b = 6356752.3142 m


def m_to_ft(x):
    return np.asarray(x, dtype=float) / M_PER_FT


def ecef_wgs84_ft(lat_deg: float, lon_deg: float, h_m: float) -> np.ndarray:
    r = frames.ecr_from_geodetic(
        math.radians(lat_deg),
        math.radians(lon_deg),
        h_m / M_PER_FT,
        a_ft=A_WGS84_FT,
        b_ft=B_WGS84_FT,
    )
    return frames.numeric(r)


def geodetic_wgs84(xyz_m) -> tuple[float, float, float]:
    """-> (lat deg, lon deg, h m)"""
    lat, lon, h = frames.geodetic_from_ecr(m_to_ft(xyz_m), a_ft=A_WGS84_FT, b_ft=B_WGS84_FT)
    return math.degrees(float(lat)), math.degrees(float(lon)), float(h) * M_PER_FT


# (lat deg, lon deg, h m) <-> (x, y, z m), published with both sides
PUBLISHED_POINTS = [
    # FFI n-vector example 4 ("geodetic latitude to ECEF-vector"), WGS-84, as asserted in
    # pbrod/nvector tests (test_Ex4_geodetic_latitude_to_ECEF_vector):
    # lat 1, lon 2 deg, h 3 m -> [6373290.27721828, 222560.20067474, 110568.82718179] m
    pytest.param(
        (1.0, 2.0, 3.0), (6373290.27721828, 222560.20067474, 110568.82718179), id="nvector-ex4"
    ),
    # pymap3d tests/test_geodetic.py (geospace-code/pymap3d), WGS-84:
    # lla0 = (42, -82, 200) <-> xyz0 = (660675.2518247, -4700948.68316, 4245737.66222) m
    pytest.param(
        (42.0, -82.0, 200.0), (660675.2518247, -4700948.68316, 4245737.66222), id="pymap3d-lla0"
    ),
    # marek-cel/libmcutils tests/geo/TestECEF.cpp, "values calculated with PROJ4", WGS-84:
    # 45N 45E H=100 m -> (3194469.1450605746, 3194469.145060574, 4487419.119544039) m
    pytest.param(
        (45.0, 45.0, 100.0),
        (3194469.1450605746, 3194469.145060574, 4487419.119544039),
        id="libmcutils-proj4-45N45E100m",
    ),
    # same file, PROJ4: 0N 30E H=0 -> (5523628.670817468, 3189068.4999999995, 0) m
    pytest.param(
        (0.0, 30.0, 0.0), (5523628.670817468, 3189068.4999999995, 0.0), id="libmcutils-proj4-0N30E"
    ),
    # paarnes/pygeodetics tests/test_ECEF2geod.py (GNSS station OPEC), WGS-84:
    # X, Y, Z = 3149785.9652, 598260.8822, 5495348.4927 m <->
    # lat 59.907072474276958, lon 10.754482924017791 deg, h 63.8281 m
    pytest.param(
        (59.907072474276958, 10.754482924017791, 63.8281),
        (3149785.9652, 598260.8822, 5495348.4927),
        id="pygeodetics-OPEC",
    ),
]
# The references print 0.1 mm (pygeodetics) to 10 nm; 0.2 mm covers every one of them.
TOL_XYZ_M = 2.0e-4
TOL_H_M = 2.0e-4
TOL_LAT_DEG = 1.0e-9  # ~0.1 mm on the ground


@pytest.mark.parametrize(("lla", "xyz_m"), PUBLISHED_POINTS)
def test_geodetic_to_ecef_published_points(lla, xyz_m):
    got_ft = ecef_wgs84_ft(*lla)
    for k in range(3):
        assert abs(got_ft[k] * M_PER_FT - xyz_m[k]) <= TOL_XYZ_M


@pytest.mark.parametrize(("lla", "xyz_m"), PUBLISHED_POINTS)
def test_ecef_to_geodetic_published_points(lla, xyz_m):
    lat, lon, h = geodetic_wgs84(xyz_m)
    assert abs(lat - lla[0]) <= TOL_LAT_DEG
    assert abs(lon - lla[1]) <= TOL_LAT_DEG
    assert abs(h - lla[2]) <= TOL_H_M


def test_ecef_to_geodetic_nvector_example_3():
    # FFI n-vector example 3 ("ECEF-vector to geodetic latitude"), WGS-84, as asserted in
    # pbrod/nvector tests (test_Ex3_ECEF_vector_to_geodetic_latitude):
    # p = 6371e3 * (0.9, -1, 1.1) m -> lat 39.37874867, lon -48.0127875 deg,
    # h 4702059.83429485 m (a point 4,700 km up: the iteration far off the surface)
    lat, lon, h = geodetic_wgs84(6371e3 * np.array([0.9, -1.0, 1.1]))
    assert abs(lat - 39.37874867) <= 1.0e-8  # printed to 1e-8 deg
    assert abs(lon - (-48.0127875)) <= 1.0e-7  # printed to 1e-7 deg
    assert abs(h - 4702059.83429485) <= 1.0e-4


def test_ecef_to_geodetic_vallado_example_3_3():
    # Vallado, Fundamentals of Astrodynamics and Applications (4th ed.), Example 3-3:
    # r_ECEF = (6524.834, 6862.875, 6448.296) km -> phi_gd = 34.352496 deg,
    # lambda = 46.4464 deg, h_ellp = 5085.22 km. Vallado's ellipsoid (R = 6378.137 km,
    # e = 0.081819221456) differs from WGS-84 in e^2 by 5e-9 (~1e-7 deg here); his
    # iteration stops at a tolerance: tolerances are the printed digits plus that.
    lat, lon, h = geodetic_wgs84(np.array([6524.834, 6862.875, 6448.296]) * 1e3)
    assert abs(lat - 34.352496) <= 2.0e-6
    assert abs(lon - 46.4464) <= 5.0e-5
    assert abs(h - 5085.22e3) <= 10.0


def test_hand_points_equator_pole_45deg():
    a, b = A_WGS84_FT, B_WGS84_FT
    tol = 1.0e-6  # ft
    # equator, lon 0, h 0 -> (a, 0, 0); lon 90 deg -> (0, a, 0)
    r = ecef_wgs84_ft(0.0, 0.0, 0.0)
    assert abs(r[0] - a) <= tol and abs(r[1]) <= tol and abs(r[2]) <= tol
    r = ecef_wgs84_ft(0.0, 90.0, 0.0)
    assert abs(r[0]) <= tol and abs(r[1] - a) <= tol and abs(r[2]) <= tol
    # north / south pole -> (0, 0, +-b)
    for sign in (1.0, -1.0):
        r = ecef_wgs84_ft(sign * 90.0, 0.0, 0.0)
        assert abs(r[0]) <= tol and abs(r[1]) <= tol and abs(r[2] - sign * b) <= tol
    # lat 45 deg, lon 0, h 0, by hand: N = a / sqrt(1 - e2/2) with 1 - e2 = b^2/a^2 gives
    # x = N cos45 = a^2 / sqrt(a^2 + b^2), z = N (1 - e2) sin45 = b^2 / sqrt(a^2 + b^2)
    r = ecef_wgs84_ft(45.0, 0.0, 0.0)
    s = math.sqrt(a * a + b * b)
    assert abs(r[0] - a * a / s) <= tol
    assert abs(r[1]) <= tol
    assert abs(r[2] - b * b / s) <= tol
    # and back: the hand points invert to themselves
    for lat_deg, xyz in ((0.0, (a, 0, 0)), (90.0, (0, 0, b)), (45.0, (a * a / s, 0, b * b / s))):
        lat, lon, h = frames.geodetic_from_ecr(np.array(xyz), a_ft=a, b_ft=b)
        assert abs(math.degrees(float(lat)) - lat_deg) <= 1.0e-10
        assert abs(float(lon)) <= 1.0e-12
        assert abs(float(h)) <= tol


def test_round_trip_thesis_ellipsoid_grid():
    """geodetic -> ECR -> geodetic with the thesis ellipsoid (defaults), -89..89 deg, 0..1000 km:
    position error < 1 mm (0.00328 ft), latitude error < 1e-10 rad."""
    worst_pos, worst_lat, worst_h = 0.0, 0.0, 0.0
    for lat_deg in np.linspace(-89.0, 89.0, 45):
        for lon_deg in (-179.0, -60.0, 0.0, 28.5, 135.0, 287.0):
            for h_km in (0.0, 10.0, 41.148, 100.0, 300.0, 600.0, 1000.0):
                lat, lon, h = math.radians(lat_deg), math.radians(lon_deg), h_km * 1e3 / M_PER_FT
                r = frames.numeric(frames.ecr_from_geodetic(lat, lon, h))
                lat2, lon2, h2 = (float(q) for q in frames.geodetic_from_ecr(r))
                r2 = frames.numeric(frames.ecr_from_geodetic(lat2, lon2, h2))
                worst_pos = max(worst_pos, float(np.linalg.norm(r2 - r)))
                worst_lat = max(worst_lat, abs(lat2 - lat))
                worst_h = max(worst_h, abs(h2 - h))
                dlon = (lon2 - lon + math.pi) % (2 * math.pi) - math.pi
                assert abs(dlon) <= 1.0e-12
    print(
        f"round trip: position {worst_pos:.3e} ft, latitude {worst_lat:.3e} rad, "
        f"altitude {worst_h:.3e} ft"
    )
    assert worst_pos <= 0.001 / M_PER_FT
    assert worst_h <= 0.001 / M_PER_FT
    assert worst_lat <= 1.0e-10


def test_eci_ecr_rotation_by_earth_rate():
    w = C.OMEGA_EARTH_RAD_S  # thesis table 3.1
    r_ecr = np.array([2.1e7, -3.0e6, 4.5e6])
    for t in (0.0, 1.0, 300.0, 3600.0, 86164.0):
        th = w * t
        rot = np.array(
            [[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0], [0, 0, 1]]
        )
        r_eci = frames.numeric(frames.ecr_to_eci(r_ecr, t))
        assert float(np.max(np.abs(r_eci - rot @ r_ecr))) <= 1.0e-8 * 2.1e7
        back = frames.numeric(frames.eci_to_ecr(r_eci, t))
        assert float(np.max(np.abs(back - r_ecr))) <= 1.0e-8
        back = frames.numeric(frames.ecr_to_eci(frames.eci_to_ecr(r_ecr, t), t))
        assert float(np.max(np.abs(back - r_ecr))) <= 1.0e-8
    # a point on the Greenwich meridian at t has right ascension omega * t
    t = 1000.0
    r_eci = frames.numeric(frames.ecr_to_eci(np.array([1.0, 0.0, 0.0]), t))
    assert abs(math.atan2(r_eci[1], r_eci[0]) - w * t) <= 1.0e-14
    # omega x r by hand
    wxr = frames.numeric(frames.earth_rate_cross(r_ecr))
    ref = np.cross([0.0, 0.0, w], r_ecr)
    assert float(np.max(np.abs(wxr - ref))) <= 1.0e-9


def test_ned_basis_is_geodetic_vertical():
    """Down is minus the ellipsoid's outward normal grad(x^2/a^2 + y^2/a^2 + z^2/b^2)."""
    a, b = C.RE_EQUATORIAL_FT, C.RE_POLAR_FT
    for lat_deg, lon_deg in ((28.5, 287.0), (-60.0, 10.0), (0.0, 0.0), (80.0, -135.0)):
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        r = frames.numeric(frames.ecr_from_geodetic(lat, lon, 0.0))
        normal = np.array([r[0] / a**2, r[1] / a**2, r[2] / b**2])
        normal /= np.linalg.norm(normal)
        n, e, d = (frames.numeric(q) for q in frames.ned_basis(lat, lon))
        assert float(np.max(np.abs(d + normal))) <= 1.0e-12
        east = np.cross([0.0, 0.0, 1.0], normal)
        east /= np.linalg.norm(east)
        assert float(np.max(np.abs(e - east))) <= 1.0e-12
        assert float(np.max(np.abs(n - np.cross(normal, east)))) <= 1.0e-12


def test_local_horizontal_round_trip_and_special_directions():
    rng = np.random.default_rng(3)
    for _ in range(50):
        lat, lon = math.radians(rng.uniform(-89, 89)), math.radians(rng.uniform(-180, 360))
        n, e, d = frames.ned_basis(lat, lon)
        s, az, fpa = (
            rng.uniform(100, 30000),
            math.radians(rng.uniform(-179, 179)),
            math.radians(rng.uniform(-89, 89)),
        )
        v = frames.velocity_from_local_horizontal(s, az, fpa, n, e, d)
        s2, az2, fpa2 = (float(q) for q in frames.local_horizontal(v, n, e, d))
        assert abs(s2 - s) <= 1.0e-12 * s
        assert abs(az2 - az) <= 1.0e-12
        assert abs(fpa2 - fpa) <= 1.0e-12
    # at the equator, lon 0: north = +Z, east = +Y, up = +X
    n, e, d = frames.ned_basis(0.0, 0.0)
    s, az, fpa = (float(q) for q in frames.local_horizontal(np.array([0.0, 1000.0, 0.0]), n, e, d))
    assert abs(s - 1000.0) <= 1e-12 and abs(math.degrees(az) - 90.0) <= 1e-12
    assert abs(math.degrees(fpa)) <= 1e-12
    s, az, fpa = (float(q) for q in frames.local_horizontal(np.array([1000.0, 0.0, 0.0]), n, e, d))
    assert abs(math.degrees(fpa) - 90.0) <= 1e-12
    # vertical anywhere: along minus down
    for lat_deg, lon_deg in ((28.5, 287.0), (-45.0, 100.0)):
        n, e, d = frames.ned_basis(math.radians(lat_deg), math.radians(lon_deg))
        up = -frames.numeric(d)
        _, _, fpa = frames.local_horizontal(500.0 * up, n, e, d)
        assert abs(math.degrees(float(fpa)) - 90.0) <= 1e-10
        _, _, fpa = frames.local_horizontal(-500.0 * up, n, e, d)
        assert abs(math.degrees(float(fpa)) + 90.0) <= 1e-10


def test_case_initial_state_recovers_thesis_initial_conditions():
    # thesis 3.4.1: 28.5 deg N, 287 deg E, 135,000 ft geodetic, V_R 6,000 ft/s, azimuth 92.7,
    # flight path 7.5 deg (relative, geodetic local horizontal)
    x0 = Case().initial_state()
    assert x0.shape == (8,)
    r, v = x0[0:3], x0[3:6]
    assert abs(x0[6] - 304863.0) <= 1e-9  # thesis 3.3 initial weight [lb]
    assert abs(x0[7]) <= 0.0
    r_ecr = frames.numeric(frames.eci_to_ecr(r, 0.0))  # ECI = ECR axes at t = 0
    assert float(np.max(np.abs(r_ecr - r))) <= 0.0
    v_rel = v - np.cross([0.0, 0.0, C.OMEGA_EARTH_RAD_S], r)  # v_R = v_I - omega x r
    lat, lon, h = (float(q) for q in frames.geodetic_from_ecr(r_ecr))
    n, e, d = frames.ned_basis(lat, lon)
    s, az, fpa = (float(q) for q in frames.local_horizontal(v_rel, n, e, d))
    assert abs(math.degrees(lat) - 28.5) <= 1e-10
    assert abs(math.degrees(lon) % 360.0 - 287.0) <= 1e-10
    assert abs(h - 135000.0) <= 1e-6
    assert abs(float(np.linalg.norm(v_rel)) - 6000.0) <= 1e-8
    assert abs(s - 6000.0) <= 1e-8
    assert abs(math.degrees(az) - 92.7) <= 1e-10
    assert abs(math.degrees(fpa) - 7.5) <= 1e-10
