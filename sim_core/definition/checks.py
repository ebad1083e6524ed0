"""The physics checks of a resolved definition: errors (it cannot fly its mission) and
warnings (it may, but look), each naming the key it is about.

Errors:
- the target orbit never reaches the start's radius, or the insertion altitudes lie below the
  start: an ascent does not insert below where it starts;
- the ideal velocity of the load (rocket equation, Isp g0 ln(m0 / m_final)) is less than the
  target needs from the start without any loss (`estimates.needed_delta_v_fps`), with the
  propellant limit enforced;
- the initial thrust-to-weight ratio, against the local gravity at the start, is below
  TW_MIN (upper stages fly from about 0.3; at a tenth the burn outlasts any suborbital arc).
- PEG's insertion aim (`guidance.peg_insertion_altitude_gd`) outside the target's
  altitude range.

Warnings: an ideal velocity within DELTA_V_MARGIN of the need (losses will decide), or below
the need with the propellant limit off (the flight burns beyond its load, as the thesis
allows); a thrust-to-weight ratio below TW_LOW (long burn, large gravity losses) or above
TW_HIGH without an acceleration limit; an insertion altitude where the density is above
DENSITY_SHARE of the surface's; a load whose oxidizer/fuel split differs from the mixture
ratio by more than MIXTURE_MISMATCH (one component runs out first); an oblate planet with no
zonal harmonic.

The thresholds are rules of thumb for a first look, not a trajectory: a definition that passes
may still miss its target, which only a flight tells.
"""

import math
from dataclasses import dataclass

import numpy as np

from sim_core.definition import estimates, units
from sim_core.definition.atmosphere import Exponential, Table, Vacuum
from sim_core.definition.mission import insertion_radius_ft, insertion_velocity_i_fps
from sim_core.definition.model import Definition
from sim_core.definition.planet import Planet
from sim_core.definition.target import FT_PER_NMI
from sim_core.models.atmosphere.us76 import us76

DELTA_V_MARGIN = 0.10  # share of the needed velocity
TW_MIN = 0.1  # initial thrust / local weight: below, an error
TW_LOW = 0.3  # below, a warning
TW_HIGH = 4.0  # above without an acceleration limit, a warning
DENSITY_SHARE = 1e-6  # of the surface density, at the insertion altitude
MIXTURE_MISMATCH = 0.01  # relative


@dataclass(frozen=True)
class Budget:
    """The rocket-equation budget of a definition (ft/s) and its initial thrust/weight."""

    ideal_delta_v_fps: float  # the whole load, Isp g0 ln(m0 / m_final)
    needed_delta_v_fps: float  # from the start to insertion, without losses
    thrust_to_weight: float  # vacuum thrust at the initial throttle over the local weight


def budget(d: Definition) -> Budget:
    """The budget of a resolved definition."""
    planet, vehicle, target = d.planet, d.vehicle, d.mission.target
    start = estimates.start_state(planet, d.mission.initial_state)
    r0 = float(np.linalg.norm(start.r_eci_ft))
    weight_local = vehicle.mass_initial_lb * planet.mu_ft3_s2 / (r0 * r0) / estimates.G0_FPS2
    need = estimates.needed_delta_v_fps(
        planet,
        start,
        insertion_radius_ft(planet, target, start),
        insertion_velocity_i_fps(planet, target, start),
    )
    return Budget(
        estimates.ideal_delta_v_fps(vehicle), need, vehicle.thrust_vacuum_total_lbf / weight_local
    )


@dataclass(frozen=True)
class Findings:
    """What the checks found: lines 'key.path: message'."""

    errors: list[str]
    warnings: list[str]


def check(d: Definition) -> Findings:
    """Errors and warnings of a resolved definition (`Definition.resolved`)."""
    errors: list[str] = []
    warnings: list[str] = []
    planet, vehicle, mission = d.planet, d.vehicle, d.mission
    target = mission.target
    assert target.altitude_gd_range_ft is not None and target.apogee_altitude_range_nmi
    start = estimates.start_state(planet, mission.initial_state)
    r0 = float(np.linalg.norm(start.r_eci_ft))
    b = budget(d)

    r_apogee = planet.radius_mean_ft + target.apogee_altitude_range_nmi[1] * FT_PER_NMI
    if r_apogee < r0:
        errors.append(
            f"mission.target.apogee_altitude: the orbit's apogee radius ({r_apogee:,.0f} ft) is "
            f"below the start's ({r0:,.0f} ft)"
        )
    if target.altitude_gd_range_ft[1] < start.altitude_gd_ft:
        errors.append(
            f"mission.target.altitude_gd_range: insertion at "
            f"{target.altitude_gd_range_ft[1]:,.0f} ft at most, below the start altitude "
            f"({start.altitude_gd_ft:,.0f} ft)"
        )

    aim = d.guidance.peg_insertion_altitude_gd_ft
    lo, hi = target.altitude_gd_range_ft
    if aim is not None and not lo <= aim <= hi:
        errors.append(
            f"guidance.peg_insertion_altitude_gd: {aim:,.0f} ft lies outside "
            f"mission.target.altitude_gd_range ({lo:,.0f} to {hi:,.0f} ft)"
        )

    need, ideal, tw = b.needed_delta_v_fps, b.ideal_delta_v_fps, b.thrust_to_weight
    numbers = (
        f"the load's ideal velocity is {_speed(ideal)}, the target needs at least "
        f"{_speed(need)} without losses"
    )
    if ideal < need:
        if vehicle.propellant_limit_enforced:
            errors.append(f"vehicle.propellant: too little to reach the target: {numbers}")
        else:
            warnings.append(
                "vehicle.propellant: the flight will burn beyond its load (allowed: "
                f"propellant_limit_enforced = false): {numbers}"
            )
    elif ideal < (1.0 + DELTA_V_MARGIN) * need:
        warnings.append(f"vehicle.propellant: marginal: {numbers}; losses will decide")

    tw_text = f"initial thrust/weight {tw:.3f} (vacuum thrust at the initial throttle, local g)"
    if tw < TW_MIN:
        errors.append(f"vehicle.engines.thrust_vacuum: too low to reach the target: {tw_text}")
    elif tw < TW_LOW:
        warnings.append(f"vehicle.engines.thrust_vacuum: low {tw_text}: long burn, gravity losses")
    elif tw > TW_HIGH and vehicle.sensed_accel_limit_g is None:
        warnings.append(f"vehicle.engines.thrust_vacuum: high {tw_text} and no acceleration limit")

    rho = _density_ratio(planet, target.altitude_gd_range_ft[0])
    if rho is not None and rho > DENSITY_SHARE:
        warnings.append(
            f"mission.target.altitude_gd_range: insertion inside the atmosphere (density "
            f"{rho:.1e} of the surface's at {target.altitude_gd_range_ft[0]:,.0f} ft)"
        )

    p = vehicle.propellant
    if p.mixture_ratio_of > 0.0 and p.fuel_mass_lb > 0.0:
        load_ratio = p.oxidizer_mass_lb / p.fuel_mass_lb
        if abs(load_ratio / p.mixture_ratio_of - 1.0) > MIXTURE_MISMATCH:
            warnings.append(
                f"vehicle.propellant.mixture_ratio_of: the load's oxidizer/fuel is "
                f"{load_ratio:.3f}, not {p.mixture_ratio_of:g}: one component runs out first"
            )
    if planet.polar_radius_ft < planet.radius_equatorial_ft and not planet.j_zonal:
        warnings.append("planet.j_zonal: an oblate planet with spherical gravity (no J2)")
    return Findings(errors, warnings)


def _speed(v_fps: float) -> str:
    if not math.isfinite(v_fps):
        return "unbounded"
    return f"{v_fps:,.0f} ft/s ({v_fps * float(units.FOOT_M):,.0f} m/s)"


def _density_ratio(planet: Planet, altitude_ft: float) -> float | None:
    """Density at the altitude over the surface's, or None without an atmosphere."""
    atm = planet.atmosphere
    if isinstance(atm, Vacuum):
        return None
    if isinstance(atm, Exponential):
        return math.exp(-max(altitude_ft, 0.0) / atm.scale_height_ft)
    if isinstance(atm, Table):
        log_rho = np.log(atm.density_slug_ft3)
        at = np.interp(altitude_ft, atm.altitude_gd_ft, log_rho)
        return float(np.exp(at - np.interp(0.0, atm.altitude_gd_ft, log_rho)))
    h = min(max(altitude_ft, 0.0), 3.28e6)
    rho = us76(np.array([h, 0.0])).density_slug_ft3
    return float(rho[0] / rho[1])
