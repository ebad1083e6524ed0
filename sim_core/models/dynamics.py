"""The equations of motion (thesis eq. 4.1), written once for every method.

State x (8): ECI position r [ft] (3), ECI velocity v [ft/s] (3), weight W [lb], time t [s].
    r_dot = v,  v_dot = A_T + A_A + A_G,  W_dot = -(propellant weight flow),  t_dot = 1.
Case parameters: the case scalars (the thrust, CD, CL, CM multipliers (4), the vehicle's
numbers, `vehicle_numbers.VehicleNumbers`: thrust, exit area, throttle, aero reference,
trim; the planet's, `planet_numbers.PlanetNumbers`: gravity, ellipsoid,
rotation; the mission's run guards) and the atmosphere profile's parameter vector
(`atmosphere.profile`); the atmosphere enters the right-hand side as its channel values at
the state's altitude, looked up outside (`atmosphere_at`) so the profile is passed by
reference into compiled code. The steering law maps the kinematics of the current state to an
angle of attack, so the same function serves alpha tables (optimization, open loop) and pitch
commands (predictor-corrector, neural network).

Geometry in the pitch plane (no bank, no sideslip): the plane holds the air-relative velocity
and the geodetic vertical u; h is the unit horizontal direction of the air-relative velocity,
gamma_air its flight path angle, theta_R = gamma_air + alpha the relative pitch, body x-axis
= cos(theta) h + sin(theta) u, body z-axis (down) = sin(theta) h - cos(theta) u. Lift is
normal to the air-relative velocity in that plane, drag opposite it.
"""

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca

from sim_core.models import constants as C
from sim_core.models import frames, gravity, planet_numbers, propulsion, trim, vehicle_numbers
from sim_core.models.aero import AeroTables
from sim_core.models.atmosphere import profile
from sim_core.models.planet_numbers import PlanetNumbers
from sim_core.models.vehicle_numbers import VehicleNumbers

N_STATE = 8
STATE_NAMES = ("rx_ft", "ry_ft", "rz_ft", "vx_fps", "vy_fps", "vz_fps", "weight_lb", "time_s")
MULTIPLIERS = ("thrust_multiplier", "cd_multiplier", "cl_multiplier", "cm_multiplier")
N_MULT = len(MULTIPLIERS)
# the case scalars: the multipliers, then the vehicle's numbers, then the planet's ...
VEHICLE = slice(N_MULT, N_MULT + vehicle_numbers.N_NUMBERS)
PLANET = slice(VEHICLE.stop, VEHICLE.stop + planet_numbers.N_NUMBERS)
# ... then the mission's run guards: the weight floor [lb], the dynamic pressure limit [psf],
# ... then the node map of the steering: the relative speed v [ft/s] reaches the alpha table
# as v k1 + k0 (the table's node velocities stay literals, like the vehicle's COMPILED
# numbers: the table divides by their spacing; a mission's nodes fly as their affine image).
GUARDS = slice(PLANET.stop, PLANET.stop + 2)
NODE_MAP = slice(GUARDS.stop, GUARDS.stop + 2)
N_SCALARS = NODE_MAP.stop
THESIS_GUARDS = (C.WEIGHT_FLOOR_LB, C.DYNAMIC_PRESSURE_LIMIT_PSF)
"""The thesis' run guards of the case scalars (GUARDS)."""
THESIS_NODE_MAP = (1.0, 0.0)
"""The thesis' node map (NODE_MAP: k1 [-], k0 [ft/s]): v k1 + k0 = v exactly in IEEE."""


def vehicle_of(scalars: Any) -> VehicleNumbers:
    """The vehicle's numbers in the case scalars (symbolic)."""
    return VehicleNumbers.symbolic(scalars[VEHICLE])


def planet_of(scalars: Any) -> PlanetNumbers:
    """The planet's numbers in the case scalars (symbolic)."""
    return PlanetNumbers.symbolic(scalars[PLANET])


def geodetic_on(r: Any, planet: PlanetNumbers) -> tuple[Any, Any, Any]:
    """`frames.geodetic_sc` on the planet's ellipsoid."""
    folded = (planet.e2_a_ft, planet.ep2_b_ft, planet.a2_ft2)
    return frames.bowring_sc(
        r, planet.radius_equatorial_ft, planet.radius_polar_ft, planet.e2, planet.ep2, 2, folded
    )


def _altitude_function(planet_input: bool) -> ca.Function:
    x = ca.SX.sym("x", N_STATE)
    pv = ca.SX.sym("planet", planet_numbers.N_NUMBERS)
    planet = PlanetNumbers.symbolic(pv) if planet_input else planet_numbers.THESIS
    _, _, h = geodetic_on(x[0:3], planet)
    if planet_input:
        return ca.Function("altitude_gd_p", [x, pv], [h])
    return ca.Function("altitude_gd", [x], [h])


ALTITUDE = _altitude_function(False)
"""CasADi function: state -> geodetic altitude [ft] on the thesis' ellipsoid."""
ALTITUDE_P = _altitude_function(True)
"""CasADi function: (state, the planet's numbers) -> geodetic altitude [ft]."""


def altitude_at(x: Any, scalars: Any) -> Any:
    """Geodetic altitude [ft] of state x on the planet of the case scalars."""
    return ALTITUDE_P(x, scalars[PLANET])


def atmosphere_at(x: Any, atm_params: Any, scalars: Any) -> Any:
    """Atmosphere channel values (profile.CHANNELS) at the state's geodetic altitude, on the
    planet of the case scalars."""
    return profile.lookup_values(altitude_at(x, scalars), atm_params)


@dataclass
class Kinematics:
    """Position and velocity quantities of a state, before any force (symbolic)."""

    r: Any
    v: Any
    weight_lb: Any
    time_s: Any
    latitude_gd_rad: Any
    longitude_rad: Any
    altitude_gd_ft: Any
    up: Any
    north_eci: Any
    east_eci: Any
    v_rel: Any  # ECR-relative velocity in ECI axes [ft/s]
    v_r_fps: Any
    azimuth_r_rad: Any
    flight_path_r_rad: Any
    v_i_fps: Any
    azimuth_i_rad: Any
    flight_path_i_rad: Any
    v_air: Any  # air-relative velocity (relative minus wind) [ft/s]
    airspeed_fps: Any
    cos_gamma_air: Any
    sin_gamma_air: Any
    gamma_air_rad: Any
    horizontal: Any  # unit horizontal direction of v_air
    atmosphere: profile.AtmosphereState


def kinematics(
    x: Any, atm_values: Any, planet: PlanetNumbers = planet_numbers.THESIS
) -> Kinematics:
    """Frames, geodetic position, local-horizontal velocities and the air-relative velocity;
    atm_values: the profile's channel values at this altitude (`atmosphere_at`)."""
    r, v, w, t = x[0:3], x[3:6], x[6], x[7]
    sl, cl, h = geodetic_on(r, planet)
    rxy = ca.sqrt(r[0] * r[0] + r[1] * r[1])
    north, east, down = frames.ned_basis_sc(sl, cl, r[1] / rxy, r[0] / rxy)  # ECI axes
    up = -down
    v_rel = v - frames.earth_rate_cross(
        r, planet.rotation_rate_rad_s, planet.minus_rotation_rate_rad_s
    )
    v_r, az_r, fpa_r = frames.local_horizontal(v_rel, north, east, down)
    v_i, az_i, fpa_i = frames.local_horizontal(v, north, east, down)
    atm = profile.state_from_values(atm_values)
    wind = atm.wind_ned_fps
    v_air = v_rel - (wind[0] * north + wind[1] * east + wind[2] * down)
    vu = ca.dot(v_air, up)
    hvec = v_air - vu * up
    vh = ca.sqrt(ca.dot(hvec, hvec))
    airspeed = ca.sqrt(vh * vh + vu * vu)
    return Kinematics(
        r=r,
        v=v,
        weight_lb=w,
        time_s=t,
        latitude_gd_rad=ca.atan2(sl, cl),
        longitude_rad=ca.atan2(r[1], r[0]) - planet.rotation_rate_rad_s * t,  # from Greenwich
        altitude_gd_ft=h,
        up=up,
        north_eci=north,
        east_eci=east,
        v_rel=v_rel,
        v_r_fps=v_r,
        azimuth_r_rad=az_r,
        flight_path_r_rad=fpa_r,
        v_i_fps=v_i,
        azimuth_i_rad=az_i,
        flight_path_i_rad=fpa_i,
        v_air=v_air,
        airspeed_fps=airspeed,
        cos_gamma_air=vh / airspeed,
        sin_gamma_air=vu / airspeed,
        gamma_air_rad=ca.atan2(vu, vh),
        horizontal=hvec / vh,
        atmosphere=atm,
    )


Steering = Callable[[Kinematics, Any], Any]
"""steering(kinematics, steering_parameters) -> angle of attack [rad]."""

AeroLookup = Callable[[Any, Any, Any], tuple[Any, Any, Any]]
"""aero(q [psf], Mach, alpha [deg]) -> (CD, CL, CM) before the case's multipliers."""


@dataclass
class Forces:
    """Every force-side quantity of one state (what the time histories report)."""

    kin: Kinematics
    alpha_rad: Any
    pitch_r_rad: Any
    dynamic_pressure_psf: Any
    mach: Any
    cd: Any
    cl: Any
    cm: Any
    throttle: Any
    thrust_lb: Any
    gimbal_rad: Any
    sensed_accel_g: Any
    weight_flow_lb_s: Any
    accel: Any  # total ECI acceleration [ft/s^2]


class Dynamics:
    """x_dot = f(x, alpha(x), p) for one aero database (a vehicle configuration)."""

    def __init__(self, aero: AeroTables) -> None:
        self.aero = aero

    def forces(
        self,
        x: Any,
        steering: Steering,
        sp: Any,
        mult: Any,
        atm_values: Any,
        aero: AeroLookup | None = None,
    ) -> Forces:
        """All forces at state x under `steering` with parameters sp; mult: the case scalars
        (N_SCALARS: the MULTIPLIERS, VEHICLE, PLANET, GUARDS, NODE_MAP; the steering sees the
        relative speed through NODE_MAP), atm_values: the
        atmosphere at x (`atmosphere_at`); aero: the coefficient lookup (default: the tables'
        spline, inlined)."""
        planet = planet_of(mult)
        k = kinematics(x, atm_values, planet)
        k_t, k_d, k_l, k_m = mult[0], mult[1], mult[2], mult[3]
        n = vehicle_of(mult)
        k1, k0 = mult[NODE_MAP.start], mult[NODE_MAP.start + 1]
        alpha = steering(replace(k, v_r_fps=k.v_r_fps * k1 + k0), sp)
        theta = k.gamma_air_rad + alpha
        cal, sal = ca.cos(alpha), ca.sin(alpha)
        cg, sg = k.cos_gamma_air, k.sin_gamma_air
        ct, st = cg * cal - sg * sal, sg * cal + cg * sal  # theta = gamma_air + alpha
        body_x = ct * k.horizontal + st * k.up
        body_z = st * k.horizontal - ct * k.up
        atm = k.atmosphere
        q = 0.5 * atm.density_slug_ft3 * k.airspeed_fps**2
        mach = k.airspeed_fps / atm.speed_of_sound_fps
        cd0, cl0, cm0 = (aero or self.aero.coefficients)(q, mach, alpha / C.DEG)
        cd, cl, cm = k_d * cd0, k_l * cl0, k_m * cm0
        qs = q * n.aero_ref_area_ft2
        v_hat = cg * k.horizontal + sg * k.up
        lift_dir = -sg * k.horizontal + cg * k.up
        f_aero = qs * (cl * lift_dir - cd * v_hat)
        mass = k.weight_lb / n.g0_fps2
        # throttle from the 3 g limit along the ungimballed axis, then trim at that thrust
        eta = propulsion.throttle_for_accel_limit(f_aero, body_x, mass, k_t, atm.pressure_psf, n)
        thrust = propulsion.thrust_total_lb(eta, k_t, atm.pressure_psf, n)
        ca_axial = cd * cal - cl * sal
        cn_normal = cl * cal + cd * sal
        moment = trim.aero_moment_ft_lb(ca_axial, cn_normal, cm, qs, n)
        c_d, s_d = trim.gimbal_cos_sin(moment, thrust, n)
        f_thrust = thrust * (c_d * body_x + s_d * body_z)
        f_sensed = f_thrust + f_aero
        accel = gravity.planet_acceleration(k.r, planet) + f_sensed / mass
        return Forces(
            kin=k,
            alpha_rad=alpha,
            pitch_r_rad=theta,
            dynamic_pressure_psf=q,
            mach=mach,
            cd=cd,
            cl=cl,
            cm=cm,
            throttle=eta,
            thrust_lb=thrust,
            gimbal_rad=ca.atan2(s_d, c_d),
            sensed_accel_g=ca.sqrt(ca.dot(f_sensed, f_sensed)) / mass / n.g0_fps2,
            weight_flow_lb_s=propulsion.weight_flow_lb_s(eta, k_t, n),
            accel=accel,
        )

    def xdot(
        self,
        x: Any,
        steering: Steering,
        sp: Any,
        mult: Any,
        atm_values: Any,
        aero: AeroLookup | None = None,
    ) -> Any:
        """Time derivative of the state (thesis eq. 4.1 plus weight and time)."""
        f = self.forces(x, steering, sp, mult, atm_values, aero)
        return ca.vertcat(x[3:6], f.accel, -f.weight_flow_lb_s, 1.0)
