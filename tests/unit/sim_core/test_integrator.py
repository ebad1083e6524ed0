"""RK4 (sim_core.sim.rk4) and the flight loop (sim_core.sim.flight via openloop) against references.

* Order: a thrust-, drag- and J2-free coast integrated with `rk4_step` against the analytic
  Kepler solution (Kepler's equation E - e sin E = M solved here by Newton; perifocal state from
  the true anomaly, Curtis, Orbital Mechanics for Engineering Students, sec. 3.4 and
  Algorithm 4.5). A 4th-order method's global error falls by 2^4 = 16 when the step halves.
* Invariants: specific energy v^2/2 - mu/r and angular momentum r x v of two-body motion.
* MECO: the commanded inertial speed is thesis table 4.1's 25,752.26 ft/s; the loop must end
  at it, inside the last step.
* Guards: a run that cannot reach orbit must end with a defined reason, without an exception.
"""

import math

import numpy as np
import pytest

from sim_core.methods.openloop import fly_openloop
from sim_core.models import constants as C
from sim_core.sim.case import Case
from sim_core.sim.flight import END_REASONS
from sim_core.sim.rk4 import rk4_step

MU = C.MU_FT3_S2
V_MECO = C.MECO_VELOCITY_NOMINAL_FPS  # 25,752.26 ft/s, thesis table 4.1

# a 100 x 2,000 nmi coast (e ~ 0.13, period ~ 7,540 s)
RP = C.RE_MEAN_FT + 100.0 * C.FT_PER_NMI
RA = C.RE_MEAN_FT + 2000.0 * C.FT_PER_NMI
A = 0.5 * (RP + RA)
E = (RA - RP) / (RA + RP)
NU0 = math.radians(20.0)


def two_body(x: np.ndarray) -> np.ndarray:
    r = x[0:3]
    return np.concatenate([x[3:6], -MU * r / float(np.linalg.norm(r)) ** 3])


def perifocal_state(nu: float) -> np.ndarray:
    p = A * (1.0 - E * E)
    r = p / (1.0 + E * math.cos(nu)) * np.array([math.cos(nu), math.sin(nu), 0.0])
    v = math.sqrt(MU / p) * np.array([-math.sin(nu), E + math.cos(nu), 0.0])
    return np.concatenate([r, v])


def kepler_state(t: float) -> np.ndarray:
    """Analytic two-body state t seconds after true anomaly NU0."""
    e0 = 2.0 * math.atan(math.sqrt((1.0 - E) / (1.0 + E)) * math.tan(0.5 * NU0))
    m = e0 - E * math.sin(e0) + math.sqrt(MU / A**3) * t
    ecc = m
    for _ in range(50):
        step = (ecc - E * math.sin(ecc) - m) / (1.0 - E * math.cos(ecc))
        ecc -= step
        if abs(step) < 1e-15:
            break
    assert abs(ecc - E * math.sin(ecc) - m) <= 1e-13
    nu = 2.0 * math.atan2(
        math.sqrt(1 + E) * math.sin(0.5 * ecc), math.sqrt(1 - E) * math.cos(0.5 * ecc)
    )
    return perifocal_state(nu)


def coast(x0: np.ndarray, dt: float, n: int) -> np.ndarray:
    x = x0.copy()
    for _ in range(n):
        x = rk4_step(two_body, x, dt)
    return x


def test_rk4_fourth_order_on_kepler_coast():
    x0 = perifocal_state(NU0)
    ref = kepler_state(2000.0)
    errors = []
    for dt in (20.0, 10.0, 5.0):
        x = coast(x0, dt, int(round(2000.0 / dt)))
        errors.append(float(np.linalg.norm(x[0:3] - ref[0:3])))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    print(f"RK4 position errors after 2,000 s (dt 20/10/5 s): {errors} ft; ratios {ratios}")
    for q in ratios:
        assert 12.0 <= q <= 20.0
    assert errors[2] <= 0.01  # ft, and the solution itself is right


def test_rk4_holds_energy_and_angular_momentum_over_one_orbit():
    def energy(x):
        return 0.5 * float(x[3:6] @ x[3:6]) - MU / float(np.linalg.norm(x[0:3]))

    x0 = perifocal_state(NU0)
    period = 2.0 * math.pi * math.sqrt(A**3 / MU)
    x = coast(x0, 1.0, int(math.ceil(period)))
    de = abs(energy(x) - energy(x0)) / abs(energy(x0))
    h0 = np.cross(x0[0:3], x0[3:6])
    dh = float(np.linalg.norm(np.cross(x[0:3], x[3:6]) - h0) / np.linalg.norm(h0))
    print(f"one orbit at dt = 1 s: energy drift {de:.2e}, angular momentum drift {dh:.2e}")
    assert de <= 1.0e-9
    assert dh <= 1.0e-9


# --- flights (compiled once; every flight below reuses the module fixtures) ------------------


@pytest.fixture(scope="module")
def nominal():
    return {dt: fly_openloop(Case(), step_s=dt) for dt in (10.0, 1.0, 0.5)}


@pytest.mark.parametrize("dt", [10.0, 1.0])
def test_meco_located_inside_the_step(nominal, dt):
    res = nominal[dt]
    s = res.summary
    assert s.end_reason == "meco"
    miss = s.velocity_i_fps - V_MECO
    v_last = float(np.linalg.norm(res.history.velocity_eci_fps[-1]))
    print(
        f"dt {dt} s: MECO at {s.meco_time_s:.6f} s, summary miss {miss:.2e} ft/s, "
        f"state miss {v_last - V_MECO:.2e} ft/s"
    )
    assert abs(miss) <= 0.01
    assert abs(v_last - V_MECO) <= 0.01
    t = res.history.time_s
    assert abs(t[-1] - s.meco_time_s) <= 0.0
    frac = t[-1] / dt - math.floor(t[-1] / dt)
    assert 1e-6 < frac < 1.0 - 1e-6  # not a multiple of the step
    assert 0.0 < t[-1] - t[-2] < dt  # the last, fractional step
    assert all(abs((b - a) - dt) <= 1e-9 for a, b in zip(t[:-2], t[1:-1], strict=True))
    # every earlier sample is below the command
    v = np.linalg.norm(np.asarray(res.history.velocity_eci_fps[:-1]), axis=1)
    assert float(v.max()) < V_MECO


def test_step_halving_changes_injected_weight_little(nominal):
    w = {dt: nominal[dt].summary.injected_weight_lb for dt in nominal}
    d_fine = w[1.0] - w[0.5]
    d_coarse = w[10.0] - w[1.0]
    print(f"injected weight: {w}; 1 s - 0.5 s = {d_fine:.4f} lb, 10 s - 1 s = {d_coarse:.4f} lb")
    assert abs(d_fine) <= 1.0
    assert abs(d_coarse) <= 50.0


@pytest.fixture(scope="module")
def low_thrust():
    return fly_openloop(Case(thrust_multiplier=0.3))


def test_guard_low_thrust_ends_cleanly(low_thrust):
    s = low_thrust.summary
    assert s.end_reason in END_REASONS
    assert math.isfinite(s.meco_time_s)
    assert not s.in_target_box


def test_guard_very_low_thrust_hits_altitude_floor():
    res = fly_openloop(Case(thrust_multiplier=0.2))
    assert res.summary.end_reason == "altitude_floor"
    assert res.summary.velocity_i_fps < V_MECO
    assert res.summary.altitude_gd_ft >= C.ALTITUDE_FLOOR_FT  # the last state kept is above


def test_guard_low_thrust_is_not_reported_as_meco(low_thrust):
    s = low_thrust.summary
    assert s.end_reason != "meco" or abs(s.velocity_i_fps - V_MECO) <= 0.01
    assert s.end_reason != "meco"


def test_guard_throttle_and_weight_stay_physical(low_thrust):
    h = low_thrust.history
    assert min(h.throttle) >= 0.0
    assert float(np.max(np.diff(h.weight_lb))) <= 0.0


def test_throttle_and_weight_physical_nominal(nominal):
    h = nominal[1.0].history
    assert min(h.throttle) >= 0.0
    assert max(h.throttle) <= C.THROTTLE_INITIAL + 1e-12
    assert float(np.max(np.diff(h.weight_lb))) < 0.0
    assert max(h.sensed_accel_g) <= C.SENSED_ACCEL_LIMIT_G + 1e-3


@pytest.mark.parametrize("meco_fps", [8000.0, V_MECO])
def test_guard_extreme_alpha_returns_defined_reason(meco_fps):
    res = fly_openloop(Case(), alpha_table_deg=[50.0] * 10, meco_velocity_fps=meco_fps)
    s = res.summary
    assert s.end_reason in END_REASONS
    if s.end_reason == "meco":
        assert abs(s.velocity_i_fps - meco_fps) <= 0.01
