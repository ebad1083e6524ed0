"""What bounds and aims a case's trajectory-optimization NLP (thesis 4.1), from its definition.

`limits_of(case)`: the case's target box (`targets.Box`: the mission's eq. 4.9 ranges on its
planet), the NLP's variable bounds and the first guess of its controls:

- the thesis' (a case without a definition): the bounds its definition file sets
  (`constants.ALPHA_RANGE_DEG`, ...: -25..50 deg, 23..29 kft/s, 100..600 s) and Table 4.1's
  nominal optimum as the first guess, exactly as before definitions existed;
- a definition's `[mission.steering.nlp_bounds]` of kind "user": its bounds;
- kind "mission": derived from the mission and the vehicle (`_mission_bounds`).

The first guess is the steering's `alpha_guess_deg` and `meco_velocity_i_guess_fps` where
given; else no table (the optimizer searches constant ones: `optimize.first_guess`) and the
target orbit's speed at insertion (`mission.insertion_velocity_i_fps`).
"""

from dataclasses import dataclass

from sim_core.definition import estimates
from sim_core.definition.mission import insertion_velocity_i_fps
from sim_core.definition.model import Definition
from sim_core.definition.steering import UserBounds
from sim_core.definition.target import FT_PER_NMI
from sim_core.models import constants as C
from sim_core.models.targets import THESIS_BOX, Box
from sim_core.sim import results
from sim_core.sim.case import Case

Range = tuple[float, float]

# kind "mission": the alpha table's values within +-ALPHA_HALF_RANGE_DEG of the relative
# velocity (the thrust in the velocity's forward half-plane, short of its edge) ...
ALPHA_HALF_RANGE_DEG = 60.0
# ... the MECO inertial speed within SPEED_MARGIN of the speeds the box's orbits have at the
# insertion radii, and the MECO time from TIME_LOW_SHARE of the full-thrust burn time of the
# propellant up to that time itself (the load enforced: it cannot burn longer at full thrust;
# a throttled flight burns longer, so the bound then holds with room to spare) or to
# TIME_HIGH_FACTOR times it (the load not enforced)
SPEED_MARGIN = 0.1
TIME_LOW_SHARE = 0.1
TIME_HIGH_FACTOR = 2.0


@dataclass(frozen=True)
class Controls:
    """Alpha table [deg] at the steering's relative-velocity nodes and the MECO velocity."""

    alpha_table_deg: tuple[float, ...]
    meco_velocity_fps: float


@dataclass(frozen=True)
class Limits:
    """A case's NLP bounds (alpha [deg], MECO inertial speed [ft/s], MECO time [s]), its
    target box and the first guess of its controls (the alpha table [deg], None: not given,
    and the MECO inertial speed [ft/s])."""

    alpha_deg: Range
    meco_velocity_fps: Range
    meco_time_s: Range
    box: Box
    guess_alpha_deg: tuple[float, ...] | None
    guess_meco_velocity_fps: float


THESIS_NOMINAL = Controls(C.ALPHA_TABLE_NOMINAL_DEG, C.MECO_VELOCITY_NOMINAL_FPS)
THESIS_LIMITS = Limits(
    C.ALPHA_RANGE_DEG,
    C.MECO_VELOCITY_RANGE_FPS,
    C.MECO_TIME_RANGE_S,
    THESIS_BOX,
    THESIS_NOMINAL.alpha_table_deg,
    THESIS_NOMINAL.meco_velocity_fps,
)


def box_of(case: Case) -> Box:
    """The case's target box: its resolved mission's ranges on its planet."""
    if case.definition is None:
        return THESIS_BOX
    f = results.frame_of(case)
    ranges = (f.perigee_nmi, f.apogee_nmi, f.altitude_gd_ft, f.flight_path_i_deg)
    return Box(
        tuple(r[0] for r in ranges),
        tuple(r[1] for r in ranges),
        tuple(float(v) for v in case.planet_numbers().vector()),
    )


def limits_of(case: Case) -> Limits:
    """The NLP limits of a case (module docstring)."""
    if case.definition is None:
        return THESIS_LIMITS
    d = case.definition.resolved()
    steering = d.mission.steering
    start = estimates.start_state(d.planet, d.mission.initial_state)
    v_guess = steering.meco_velocity_i_guess_fps or insertion_velocity_i_fps(
        d.planet, d.mission.target, start
    )
    bounds = steering.nlp_bounds
    if isinstance(bounds, UserBounds):
        alpha, speed, time = (
            bounds.alpha_range_deg,
            bounds.meco_velocity_i_range_fps,
            bounds.meco_time_range_s,
        )
    else:
        alpha, speed, time = _mission_bounds(case, d, start)
    return Limits(alpha, speed, time, box_of(case), steering.alpha_guess_deg, v_guess)


def _mission_bounds(
    case: Case, d: Definition, start: estimates.StartState
) -> tuple[Range, Range, Range]:
    """Bounds of kind "mission" (the constants above) for the case's mass and thrust."""
    t = d.mission.target
    assert t.perigee_altitude_range_nmi and t.apogee_altitude_range_nmi and t.altitude_gd_range_ft
    surface = estimates.surface_radius_ft(d.planet, start.r_eci_ft)
    speeds = [
        estimates.orbit_speed_fps(
            d.planet.mu_ft3_s2,
            d.planet.radius_mean_ft + rp_nmi * FT_PER_NMI,
            d.planet.radius_mean_ft + ra_nmi * FT_PER_NMI,
            surface + h_ft,
        )
        for rp_nmi in t.perigee_altitude_range_nmi
        for ra_nmi in t.apogee_altitude_range_nmi
        for h_ft in t.altitude_gd_range_ft
    ]
    v = case.vehicle_numbers()
    # weight flow at the start's throttle [lb/s]: thrust / Isp, the Isp as flow_ratio carries it
    flow = (
        v.vacuum_thrust_total_lbf
        * case.thrust_multiplier
        * v.throttle_initial
        * v.flow_ratio
        / v.isp_reference_s
    )
    floor, _ = case.guards()
    burn_s = (case.weight_lb - floor) / flow
    high = 1.0 if d.vehicle.propellant_limit_enforced else TIME_HIGH_FACTOR
    return (
        (-ALPHA_HALF_RANGE_DEG, ALPHA_HALF_RANGE_DEG),
        ((1.0 - SPEED_MARGIN) * min(speeds), (1.0 + SPEED_MARGIN) * max(speeds)),
        (TIME_LOW_SHARE * burn_s, high * burn_s),
    )
