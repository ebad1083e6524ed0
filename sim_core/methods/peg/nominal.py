"""What PEG knows of a case (`PegNominal`), from its definition (the thesis' without one).

The guidance knows nominal values only, not the case's dispersions (its thrust multiplier,
its engines' own Isp, its atmosphere): it meets them by re-cycling.

- the stage (`peg.thrust.peg_vehicle`): the vacuum thrust of all engines at the initial
  throttle, vex = Isp g0, the sensed-acceleration limit (none: no limit);
- the target (`peg.cycle.Target`): the target orbit at the middles of the box's apsides ranges
  (mean altitudes on the planet's mean radius, thesis eq. 3.1; `table_limits.box_of`) and the
  insertion altitude `[guidance] peg_insertion_altitude_gd_ft`, else the middle of the
  box's altitude range where it meets the orbit's altitudes (`insertion_altitude_gd_ft`);
- the planet's numbers (`planet_numbers.PlanetNumbers`), runtime inputs of the compiled cycle;
- the first guess of the burn time: `[guidance] peg_first_guess_burn_s`, else
  `first_guess_burn_s`: the burn that gives the velocity the start needs without losses;
- the engines' vacuum trim gimbal angle (no aero moment) of the vehicle's CG and gimbal
  geometry (`trim`; a vehicle without a trim geometry: 0, the thrust along the body axis);
- the relaxation of the cycle's vgo update (`vgo_relaxation`): 1 (plain substitution) for a
  stage of initial thrust-to-weight >= 1, less below.

The thesis (`thesis-tsto.toml`) states its first guess (280 s) and insertion aim (375,500 ft),
the numbers PEG flew it with before definitions existed, so that its results stay bit for bit.
"""

import math
from dataclasses import dataclass

from sim_core.definition import checks, estimates
from sim_core.definition.model import Definition
from sim_core.definition.target import FT_PER_NMI
from sim_core.methods.peg import thrust as peg_thrust
from sim_core.methods.peg.cycle import Target
from sim_core.methods.peg.thrust import PegVehicle
from sim_core.methods.table_limits import box_of
from sim_core.models import constants as C
from sim_core.models import trim, vehicle_numbers
from sim_core.models.aero import AeroTables
from sim_core.models.planet_numbers import PlanetNumbers
from sim_core.models.targets import Box
from sim_core.sim.case import Case


@dataclass(frozen=True)
class PegNominal:
    """The stage, the target, the planet, the first guess of the burn time [s] and the vacuum
    trim gimbal angle [rad] the guidance flies a case with (module docstring)."""

    vehicle: PegVehicle
    target: Target
    planet: PlanetNumbers
    first_guess_burn_s: float
    trim_gimbal_rad: float
    vgo_relaxation: float = 1.0


def of_case(case: Case) -> PegNominal:
    """What PEG knows of `case` (module docstring)."""
    planet = case.planet_numbers()
    box = box_of(case)
    radius_mean_ft = 0.5 * (planet.radius_equatorial_ft + planet.radius_polar_ft)  # eq. 3.1
    if case.definition is None:
        vehicle = peg_thrust.peg_vehicle(
            C.THROTTLE_INITIAL, C.N_ENGINES, C.THRUST_VACUUM_LB, C.ISP_S, C.SENSED_ACCEL_LIMIT_G
        )
        target = _target(box, radius_mean_ft, C.PEG_INSERTION_ALTITUDE_GD_FT)
        return PegNominal(
            vehicle,
            target,
            planet,
            C.PEG_FIRST_GUESS_BURN_S,
            trim_gimbal_rad(vehicle_numbers.THESIS),
        )
    d = case.definition.resolved()
    e = d.vehicle.engines
    vehicle = peg_thrust.peg_vehicle(
        e.throttle_initial, e.count, e.thrust_vacuum_lbf, e.isp_s, d.vehicle.sensed_accel_limit_g
    )
    given = d.guidance
    altitude_ft = given.peg_insertion_altitude_gd_ft
    if altitude_ft is None:
        altitude_ft = insertion_altitude_gd_ft(d, box)
    burn_s = given.peg_first_guess_burn_s
    if burn_s is None:
        burn_s = first_guess_burn_s(d, vehicle)
    return PegNominal(
        vehicle,
        _target(box, radius_mean_ft, altitude_ft),
        planet,
        burn_s,
        trim_gimbal_rad(vehicle_numbers.from_definition(d.vehicle)),
        vgo_relaxation(checks.budget(d).thrust_to_weight),
    )


def _target(box: Box, radius_mean_ft: float, altitude_gd_ft: float) -> Target:
    """The orbit at the middles of the box's apsides ranges [nmi] above the mean radius [ft],
    inserted at altitude_gd_ft [ft]."""
    perigee_nmi = (box.lower[0] + box.upper[0]) / 2
    apogee_nmi = (box.lower[1] + box.upper[1]) / 2
    return Target(
        radius_mean_ft + perigee_nmi * FT_PER_NMI,
        radius_mean_ft + apogee_nmi * FT_PER_NMI,
        altitude_gd_ft,
    )


def insertion_altitude_gd_ft(d: Definition, box: Box) -> float:
    """The default insertion aim [ft] of a resolved definition: the middle of the box's
    geodetic altitude range where it meets the altitudes of the target orbit (at the middles
    of the apsides ranges), those taken above the ellipsoid under the start as the target's
    defaults are (`definition.target`); on the orbit's nearest altitude if they do not meet.
    A circular orbit's altitudes are its radius' only: the aim is that altitude."""
    start = estimates.start_state(d.planet, d.mission.initial_state)
    surface_ft = estimates.surface_radius_ft(d.planet, start.r_eci_ft)
    orbit_lo, orbit_hi = (
        d.planet.radius_mean_ft + (box.lower[k] + box.upper[k]) / 2 * FT_PER_NMI - surface_ft
        for k in (0, 1)
    )
    lo, hi = max(box.lower[2], orbit_lo), min(box.upper[2], orbit_hi)
    return min(max(0.5 * (lo + hi), orbit_lo), orbit_hi)


def first_guess_burn_s(d: Definition, vehicle: PegVehicle) -> float:
    """The default first guess of the burn time [s] of a resolved definition: the burn of the
    stage PEG knows (`peg.thrust`, its acceleration-limited phase included) from the initial
    mass that gives the velocity the start needs to the insertion without losses
    (`checks.budget`, the rocket equation), at most the burn of the whole load (its ideal
    velocity) when the definition enforces it. Losses make the flown burn longer; the first
    cycle's iterations correct the guess."""
    b = checks.budget(d)
    dv_fps = max(b.needed_delta_v_fps, 0.0)
    if d.vehicle.propellant_limit_enforced:
        dv_fps = min(dv_fps, b.ideal_delta_v_fps)
    return peg_thrust.burn_time(vehicle, d.vehicle.mass_initial_lb / C.G0_FPS2, dv_fps)


def vgo_relaxation(thrust_to_weight: float) -> float:
    """The relaxation w of the PEG cycle's vgo update (`peg.cycle`, step 6) for a stage of
    this initial thrust-to-weight (vacuum thrust at the initial throttle over the local
    weight, `checks.budget`). The update vgo = vd - v - v_grav feeds back through the burn
    time: v_grav ~ g T and dT / d|vgo| ~ 1 / a, so plain substitution multiplies a vgo error
    by about -k, k = g / a0 = 1 / (T/W). With T/W >= 1 (k <= 1) it contracts: w = 1 (the
    thesis' stage, T/W 1.25). Below, it oscillates (the Centaur-class stage, T/W 0.43:
    vgo flips between ~15,000 and ~28,000 ft/s); w = 2 / (2 + k) takes the factor of that
    mode, 1 - w (1 + k), and of a mode with none, 1 - w, to the same size k / (2 + k) < 1."""
    if thrust_to_weight >= 1.0:
        return 1.0
    k = 1.0 / thrust_to_weight
    return 2.0 / (2.0 + k)


def trim_gimbal_rad(n: vehicle_numbers.VehicleNumbers) -> float:
    """The engines' vacuum trim gimbal angle [rad] of the vehicle's numbers: the gimbal that
    puts the thrust line through the CG without an aero moment (`trim.gimbal_cos_sin`; no
    trim geometry: exactly 0)."""
    c, s = trim.gimbal_cos_sin(0.0, 1.0, n)
    return math.atan2(float(s), float(c))


def alpha_table(case: Case, aero: AeroTables | None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(relative-velocity nodes [ft/s], alpha [deg]) of the alpha table flown before PEG
    takes over: the thesis' Table 4.1 nominal; a definition's nominal optimum
    (`optimize.nominal_optimum`, solved once per definition and aero, then read from the
    disk cache) at its steering's nodes."""
    if case.definition is None:
        return C.ALPHA_NODES_VR_FPS, C.ALPHA_TABLE_NOMINAL_DEG
    from sim_core.methods.optimize import nominal_optimum  # the NLP: only when flown

    nodes = case.definition.resolved().mission.steering.alpha_nodes_velocity_r_fps
    assert nodes is not None  # resolved
    table = nominal_optimum(aero, case=case).controls.alpha_table_deg
    return tuple(float(v) for v in nodes), tuple(float(v) for v in table)
