"""The 3 g throttle-down (thesis 3.3.2, `propulsion.throttle_for_accel_limit`): its value and
derivatives where the aero force alone exceeds the limit (a 4-sigma low, fast, high-lift start:
stress preset seed 1 of 256, case 34, q ~ 870 psf at 95,000 ft)."""

import casadi as ca
import numpy as np

from sim_core.models import constants as C
from sim_core.models import propulsion


def _throttle() -> tuple[ca.Function, ca.Function]:
    f_aero = ca.SX.sym("f_aero", 3)
    mass = ca.SX.sym("mass_slug")
    eta = propulsion.throttle_for_accel_limit(f_aero, ca.DM([1.0, 0.0, 0.0]), mass, 1.0, 0.0)
    args = ca.vertcat(f_aero, mass)
    return ca.Function("eta", [args], [eta]), ca.Function("deta", [args], [ca.jacobian(eta, args)])


def test_throttle_is_off_with_finite_derivatives_where_aero_alone_exceeds_3g():
    eta, deta = _throttle()
    mass = 300_000.0 / C.G0_FPS2
    limit = C.SENSED_ACCEL_LIMIT_G * C.G0_FPS2 * mass  # lbf
    across = np.array([0.0, 0.0, 1.1 * limit])  # normal to the thrust axis, over 3 g
    x = np.r_[across, mass]
    # off, to the discriminant floor's 1 lbf
    assert 0.0 <= float(eta(x)) * propulsion.vacuum_thrust_total_lb(1.0) <= 1.0 + 1e-9
    assert np.all(np.isfinite(np.asarray(deta(x)))), "NaN derivative: IPOPT stops (Invalid_Number)"


def test_throttle_below_the_limit_is_the_initial_setting_and_on_it_holds_3g():
    eta, _ = _throttle()
    mass = 300_000.0 / C.G0_FPS2
    assert float(eta(np.r_[0.0, 0.0, 1000.0, mass])) == C.THROTTLE_INITIAL
    light = 60_000.0 / C.G0_FPS2  # 90% thrust over 3 g: throttled to exactly 3 g
    e = float(eta(np.r_[0.0, 0.0, 0.0, light]))
    thrust = e * propulsion.vacuum_thrust_total_lb(1.0)
    assert e < C.THROTTLE_INITIAL
    assert abs(thrust / (light * C.G0_FPS2) - C.SENSED_ACCEL_LIMIT_G) < 1e-9
