"""The closed-loop driver every guidance method flies: the "actual" vehicle between guidance
cycles, and the flight result.

The outer loop (thesis 4.2.1, last paragraph): the case's true multipliers and atmosphere
(`case.parameters()`), the pitch-steered flight model (`flight.pitch_model`: the command is the
relative pitch theta_R, the body's elevation above the local horizontal), RK4 at `step_s`, each
guidance cycle's command held (`fly_for`) or sampled at the middle of each RK4 step
(`fly_law`), MECO located inside the step at which the inertial velocity reaches the MECO
velocity command, the segments flown concatenated into a FlightResult (`segments_result`).
pc, pc-optimal, nn and peg run their own guidance loops on these.

The guidance-law contract (`fly_guidance_law`): a guidance law is a function
`law(state: NavigatedState, time_s: float) -> Command`, called once per guidance cycle (every
`guidance_interval_s`, from t = 0) with the navigated state at the start of the cycle; its
`Command` (relative pitch [rad] and MECO velocity command [ft/s]) is held over the cycle. The
driver owns the rest: the events (the cycle schedule, the end of the flight), the cutoff (MECO
exactly at the commanded inertial velocity, inside an RK4 step; at once if the vehicle is
already faster), the guidance history (one entry per cycle) and the failures (GuidanceFailed
for a non-finite command, or an end other than MECO). A law may keep state between the calls
of one flight (a closure or an object); a fresh law flies each case.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.models import constants as C
from sim_core.models import orbit
from sim_core.models.aero import AeroTables
from sim_core.sim import flight, results
from sim_core.sim.case import Case

# outer-loop segments: (states (n, 8), pitch [rad] held over the segment, or one per state)
Segment = tuple[np.ndarray, float | np.ndarray]
_OUT = {name: i for i, name in enumerate(flight.OUTPUT_NAMES)}


class GuidanceFailed(Exception):
    """The guidance could not guide this case; `reason` says why, `details` (JSON-able) what
    the failed flight's details keep (e.g. `sim_core.sim.results.HANDOVER_KEY`)."""

    def __init__(self, reason: str, details: dict[str, Any] | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.details = dict(details or {})

    def __reduce__(self) -> tuple[Any, ...]:  # pickled whole (the default keeps only args)
        return (type(self), (self.reason, self.details))


def ended_before_meco(
    case: Case, end: str, x: np.ndarray, where: str = "", details: dict[str, Any] | None = None
) -> GuidanceFailed:
    """The failure of a flight of `case` that ended by `end` (an END_REASONS entry other than
    MECO, as the user reads it: `flight.end_reason`) at the state x, `where` appended."""
    reason = flight.end_reason(end, case.propellant_enforced())
    return GuidanceFailed(f"vehicle ended by {reason} at t = {float(x[7]):.1f} s{where}", details)


@cache
def _outer_step(aero: AeroTables | None = None) -> tuple[ca.Function, ca.Function]:
    """The pitch model's guarded RK4 step and MECO location, compiled (outer loop)."""
    model = flight.pitch_model(aero)
    return model.step_c, model.meco_c


def fly_law(
    x: np.ndarray,
    pitch_of_t: Callable[[float], float],
    duration_s: float,
    v_meco_fps: float,
    p: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
) -> tuple[np.ndarray, np.ndarray, str]:
    """Outer loop over duration_s with the pitch pitch_of_t(t) [rad] held over each RK4 step
    at its mid-time; stops at MECO or any end. -> (states incl. x, pitch per state [rad],
    end)."""
    step, meco = _outer_step(aero)
    mult, atm = p
    n = max(1, math.ceil(duration_s / step_s - 1e-9))
    h = duration_s / n
    states = [np.asarray(x, dtype=float)]
    pitches: list[float] = []
    xk = states[0]
    for _ in range(n):
        pitch = float(pitch_of_t(float(xk[7]) + 0.5 * h))
        pitches.append(pitch)
        x_next, code = step(xk, pitch, v_meco_fps, mult, atm, h)
        code = int(code)
        if code:
            reason = flight.END_REASONS[code - 1]
            if reason == "meco":
                x_m = np.asarray(meco(xk, pitch, v_meco_fps, mult, atm, h)[0]).ravel()
                reason = flight.meco_check(x_m, v_meco_fps)
                if reason == "meco":
                    states.append(x_m)
                    pitches.append(pitch)
            return np.vstack(states), np.array([pitches[0], *pitches])[: len(states)], reason
        xk = np.asarray(x_next).ravel()
        states.append(xk)
    return np.vstack(states), np.array([pitches[0], *pitches]), ""


def fly_for(
    x: np.ndarray,
    pitch_rad: float,
    duration_s: float,
    v_meco_fps: float,
    p: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
) -> tuple[np.ndarray, str]:
    """Outer loop: hold the pitch for duration_s (RK4 steps of at most step_s), stopping at
    MECO (v_I = v_meco) or any other end. -> (states incl. x, end reason or '')."""
    states, _, end = fly_law(x, lambda _t: pitch_rad, duration_s, v_meco_fps, p, step_s, aero)
    return states, end


def segments_result(
    method: str,
    segments: list[Segment],
    end: str,
    p: tuple[ca.DM, ca.DM],
    aero: AeroTables | None,
    log: list[dict[str, Any]],
    step_s: float,
    t_start: float,
    frame: results.SummaryFrame = results.THESIS_FRAME,
) -> results.FlightResult:
    """Concatenate the outer-loop segments (each one's first state is the previous one's
    last) into a FlightResult judged in `frame` (`results.frame_of(case)`); histories with
    the pitch held in each segment, or flown at each state (`fly_law`'s pitches)."""
    model = flight.pitch_model(aero)
    states, hists = [], []
    for k, (s, pitch) in enumerate(segments):
        if isinstance(pitch, np.ndarray):  # one per state (`fly_law`)
            s, pitch = (s, pitch) if k == 0 else (s[1:], pitch[1:])
            sp = pitch[None, :]
        else:
            s = s if k == 0 else s[1:]
            sp = np.array([pitch])
        if len(s) == 0:
            continue
        states.append(s)
        hists.append(model.histories(s, sp, p))  # type: ignore[arg-type]
    raw = flight.RawFlight(np.vstack(states), end)
    hist = np.vstack(hists)
    return results.flight_result(
        method,
        raw,
        hist,
        time.perf_counter() - t_start,
        {"step_s": step_s, "guidance": log},
        frame,
    )


# --- the guidance-law contract (module docstring) ---------------------------------------------
@dataclass(frozen=True)
class NavigatedState:
    """What a guidance law knows at the start of a cycle: the navigated state (inertial axes,
    ECI at t = 0) and the quantities derived from it; apsides of the osculating orbit above
    the mean radius `radius_mean_ft` (thesis eq. 3.1; NaN perigee and infinite apogee when
    it is not bound)."""

    time_s: float
    position_ft: tuple[float, float, float]
    velocity_fps: tuple[float, float, float]
    weight_lb: float
    radius_ft: float
    velocity_i_fps: float
    flight_path_i_deg: float
    altitude_gd_ft: float
    velocity_r_fps: float
    flight_path_r_deg: float
    dynamic_pressure_psf: float
    mach: float
    perigee_altitude_nmi: float
    apogee_altitude_nmi: float
    radius_mean_ft: float = C.RE_MEAN_FT
    mu_ft3_s2: float = C.MU_FT3_S2


@dataclass(frozen=True)
class Command:
    """One guidance cycle's command: the relative pitch theta_R [rad] held over the cycle and
    the MECO velocity command [ft/s] (MECO when the inertial velocity reaches it; inf: none
    yet). `note` (optional) goes into the cycle's guidance-history entry."""

    pitch_rad: float
    meco_velocity_fps: float = math.inf
    note: str = ""


GuidanceLaw = Callable[[NavigatedState, float], Command]
GUIDANCE_INTERVAL_S = 1.0  # the default guidance cycle of `fly_guidance_law`


def navigate(x: np.ndarray, p: tuple[ca.DM, ca.DM], aero: AeroTables | None) -> NavigatedState:
    """The NavigatedState of state x (8) under the case parameters p."""
    out = flight.pitch_model(aero).histories(x[None, :], np.zeros((1, 1)), p)[0]  # type: ignore[arg-type]
    aps = orbit.apsides(x[0:3], x[3:6])
    return NavigatedState(
        time_s=float(x[7]),
        position_ft=(float(x[0]), float(x[1]), float(x[2])),
        velocity_fps=(float(x[3]), float(x[4]), float(x[5])),
        weight_lb=float(x[6]),
        radius_ft=float(np.linalg.norm(x[0:3])),
        velocity_i_fps=float(np.linalg.norm(x[3:6])),
        flight_path_i_deg=float(out[_OUT["flight_path_i_deg"]]),
        altitude_gd_ft=float(out[_OUT["altitude_gd_ft"]]),
        velocity_r_fps=float(out[_OUT["velocity_r_fps"]]),
        flight_path_r_deg=float(out[_OUT["flight_path_r_deg"]]),
        dynamic_pressure_psf=float(out[_OUT["dynamic_pressure_psf"]]),
        mach=float(out[_OUT["mach"]]),
        perigee_altitude_nmi=aps.perigee_altitude_ft / C.FT_PER_NMI,
        apogee_altitude_nmi=aps.apogee_altitude_ft / C.FT_PER_NMI,
    )


def fly_guidance_law(
    case: Case,
    law: GuidanceLaw,
    method: str,
    step_s: float = 1.0,
    aero: AeroTables | None = None,
    guidance_interval_s: float = GUIDANCE_INTERVAL_S,
) -> results.FlightResult:
    """Fly `case` with `law` (module docstring: the contract) -> FlightResult `method`.

    details["guidance"]: one entry per cycle: time_s, pitch_command_deg,
    meco_velocity_command_fps (None: no command yet), note (if the law gave one).
    Raises GuidanceFailed for a non-finite pitch or a NaN MECO command, or an end other
    than MECO (the time limit included)."""
    if not (np.isfinite(step_s) and 0.01 <= step_s <= 10.0):
        raise ValueError("step_s: must be within 0.01..10 s")
    if not (np.isfinite(guidance_interval_s) and step_s <= guidance_interval_s <= 100.0):
        raise ValueError("guidance_interval_s: must be within step_s..100 s")
    t_start = time.perf_counter()
    p_true = flight.split_parameters(case.parameters())
    x = case.initial_state()
    segments: list[Segment] = []
    log: list[dict[str, Any]] = []
    end = ""
    for _ in range(math.ceil(flight.TIME_LIMIT_S / guidance_interval_s) + 1):
        t = float(x[7])
        cmd = law(navigate(x, p_true, aero), t)
        pitch, v_meco = float(cmd.pitch_rad), float(cmd.meco_velocity_fps)
        if not math.isfinite(pitch) or math.isnan(v_meco):
            raise GuidanceFailed(f"the law's command at t = {t:.1f} s is not finite: {cmd}")
        entry: dict[str, Any] = {
            "time_s": t,
            "pitch_command_deg": math.degrees(pitch),
            "meco_velocity_command_fps": v_meco if math.isfinite(v_meco) else None,
        }
        log.append(entry | ({"note": cmd.note} if cmd.note else {}))
        if v_meco <= float(np.linalg.norm(x[3:6])):  # already faster: MECO now
            segments.append((x[None, :], pitch))
            end = "meco"
            break
        states, end = fly_for(x, pitch, guidance_interval_s, v_meco, p_true, step_s, aero)
        segments.append((states, pitch))
        x = states[-1]
        if end:
            break
    else:
        end = "time_limit"
    if end != "meco":
        raise ended_before_meco(case, end, x)
    return segments_result(method, segments, end, p_true, aero, log, step_s, t_start)
