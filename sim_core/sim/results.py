"""Results of one flight: the MECO summary and the time histories (units in every name)."""

from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from sim_core.models import constants as C
from sim_core.models.orbit import apsides
from sim_core.models.propulsion import propellant_split_lb
from sim_core.sim.case import Case
from sim_core.sim.flight import OUTPUT_NAMES, RawFlight, end_reason

# eq. 4.9 tolerances: a value inside [low - tol, high + tol] is accepted, as NPSOL does
TOL_APSIS_NMI = 0.01
TOL_ALTITUDE_FT = 1000.0
TOL_FLIGHT_PATH_DEG = 0.01
# details key of a flight, done or failed, that its method handed over part-way to another one
# (the NN's domain guard, to pc-optimal or pc): the time of the hand-over [s]
HANDOVER_KEY = "domain_guard_handover_time_s"
_T = TypeVar("_T")


class MecoSummary(BaseModel):
    """End state of a flight (thesis 4.1.1's reported figures) and the eq. 4.9 check."""

    model_config = ConfigDict(frozen=True)

    end_reason: str
    meco_time_s: float
    injected_weight_lb: float
    propellant_fraction: float
    fuel_remaining_lb: float
    oxidizer_remaining_lb: float
    perigee_altitude_nmi: float
    apogee_altitude_nmi: float
    altitude_gd_ft: float
    flight_path_i_deg: float
    velocity_i_fps: float
    latitude_gd_deg: float
    longitude_deg: float
    in_target_box: bool

    @property
    def reached_meco(self) -> bool:
        return self.end_reason == "meco"


class TrajectoryHistory(BaseModel):
    """Time histories, one list per signal, sampled at every integration step and at MECO."""

    model_config = ConfigDict(frozen=True)

    time_s: list[float]
    position_eci_ft: list[list[float]]
    velocity_eci_fps: list[list[float]]
    altitude_gd_ft: list[float]
    latitude_gd_deg: list[float]
    longitude_deg: list[float]
    velocity_r_fps: list[float]
    azimuth_r_deg: list[float]
    flight_path_r_deg: list[float]
    velocity_i_fps: list[float]
    azimuth_i_deg: list[float]
    flight_path_i_deg: list[float]
    pitch_r_deg: list[float]
    alpha_deg: list[float]
    dynamic_pressure_psf: list[float]
    mach: list[float]
    throttle: list[float]
    thrust_lb: list[float]
    sensed_accel_g: list[float]
    weight_lb: list[float]
    gimbal_deg: list[float]
    cd: list[float]
    cl: list[float]
    cm: list[float]


@dataclass(frozen=True)
class SummaryFrame:
    """What a summary is judged in: the planet's (mu [ft^3/s^2], mean radius [ft]) for the
    apsides (None: the thesis' literals), the target's ranges (eq. 4.9) with tolerances, and
    whether the vehicle enforces its propellant load (its weight-floor end reads
    "propellant_depleted", `flight.end_reason`)."""

    planet: tuple[float, float] | None
    perigee_nmi: tuple[float, float]
    apogee_nmi: tuple[float, float]
    altitude_gd_ft: tuple[float, float]
    flight_path_i_deg: tuple[float, float]
    apsis_tolerance_nmi: float
    altitude_tolerance_ft: float
    flight_path_tolerance_deg: float
    propellant_enforced: bool = False


THESIS_FRAME = SummaryFrame(
    None,
    C.TARGET_PERIGEE_NMI,
    C.TARGET_APOGEE_NMI,
    C.TARGET_ALTITUDE_GD_FT,
    C.TARGET_FLIGHT_PATH_I_DEG,
    TOL_APSIS_NMI,
    TOL_ALTITUDE_FT,
    TOL_FLIGHT_PATH_DEG,
)


def frame_of(case: Case) -> SummaryFrame:
    """The summary frame of a case: its definition's planet and resolved target (the
    thesis' without one)."""
    if case.definition is None:
        return THESIS_FRAME
    d = case.definition.resolved()
    t = d.mission.target
    return SummaryFrame(
        (d.planet.mu_ft3_s2, d.planet.radius_mean_ft),
        _given(t.perigee_altitude_range_nmi),
        _given(t.apogee_altitude_range_nmi),
        _given(t.altitude_gd_range_ft),
        _given(t.flight_path_i_range_deg),
        _given(t.apsis_tolerance_nmi),
        _given(t.altitude_tolerance_ft),
        _given(t.flight_path_tolerance_deg),
        case.propellant_enforced(),
    )


def _given(value: _T | None) -> _T:
    """A resolved target's value (every default filled in)."""
    assert value is not None
    return value


def in_target_box(
    perigee_nmi: float,
    apogee_nmi: float,
    altitude_ft: float,
    fpa_deg: float,
    frame: SummaryFrame = THESIS_FRAME,
) -> bool:
    """Inside the ranges of eq. 4.9 (the frame's), widened by their tolerances."""
    f = frame
    checks = (
        (perigee_nmi, f.perigee_nmi, f.apsis_tolerance_nmi),
        (apogee_nmi, f.apogee_nmi, f.apsis_tolerance_nmi),
        (altitude_ft, f.altitude_gd_ft, f.altitude_tolerance_ft),
        (fpa_deg, f.flight_path_i_deg, f.flight_path_tolerance_deg),
    )
    return all(lo - tol <= v <= hi + tol for v, (lo, hi), tol in checks)


def summarize(raw: RawFlight, hist: np.ndarray, frame: SummaryFrame = THESIS_FRAME) -> MecoSummary:
    """MECO summary from the last state of a flight and its output row, judged in `frame`."""
    x = raw.states[-1]
    out = dict(zip(OUTPUT_NAMES, hist[-1], strict=True))
    aps = apsides(x[0:3], x[3:6], frame.planet)
    per = aps.perigee_altitude_ft / C.FT_PER_NMI
    apo = aps.apogee_altitude_ft / C.FT_PER_NMI
    used = raw.states[0, 6] - x[6]
    fuel, oxid = propellant_split_lb(used)
    return MecoSummary(
        end_reason=end_reason(raw.end_reason, frame.propellant_enforced),
        meco_time_s=float(x[7]),
        injected_weight_lb=float(x[6]),
        propellant_fraction=float(used / raw.states[0, 6]),
        fuel_remaining_lb=float(fuel),
        oxidizer_remaining_lb=float(oxid),
        perigee_altitude_nmi=float(per),
        apogee_altitude_nmi=float(apo),
        altitude_gd_ft=float(out["altitude_gd_ft"]),
        flight_path_i_deg=float(out["flight_path_i_deg"]),
        velocity_i_fps=float(out["velocity_i_fps"]),
        latitude_gd_deg=float(out["latitude_gd_deg"]),
        longitude_deg=float(out["longitude_deg"]),
        in_target_box=bool(
            raw.end_reason == "meco"
            and aps.bound
            and in_target_box(per, apo, out["altitude_gd_ft"], out["flight_path_i_deg"], frame)
        ),
    )


def history(raw: RawFlight, hist: np.ndarray) -> TrajectoryHistory:
    """Time histories from the flight's states and output rows."""
    cols = {name: hist[:, i].tolist() for i, name in enumerate(OUTPUT_NAMES)}
    return TrajectoryHistory(
        position_eci_ft=raw.states[:, 0:3].tolist(),
        velocity_eci_fps=raw.states[:, 3:6].tolist(),
        **cols,
    )


class FlightResult(BaseModel):
    """One method's flight of one case: summary, histories, and method-specific details."""

    model_config = ConfigDict(frozen=True)

    method: str
    summary: MecoSummary
    history: TrajectoryHistory
    wall_time_s: float
    details: dict[str, object] = {}  # method-specific; HANDOVER_KEY if it handed over


def flight_result(
    method: str,
    raw: RawFlight,
    hist: np.ndarray,
    wall_time_s: float,
    details: dict[str, object],
    frame: SummaryFrame = THESIS_FRAME,
) -> FlightResult:
    """The standard result of any method from its flown states and output rows, its summary
    judged in `frame` (`frame_of(case)`)."""
    return FlightResult(
        method=method,
        summary=summarize(raw, hist, frame),
        history=history(raw, hist),
        wall_time_s=wall_time_s,
        details=details,
    )
