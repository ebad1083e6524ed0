"""Powered Explicit Guidance (`peg`, `peg-delayed`): the industry's upper-stage guidance as a
baseline, flown by the outer loop of the predictor-corrector.

Outer loop (the shared closed-loop driver, `sim_core.sim.closed_loop`, whose functions it
calls): the case's true conditions, the pitch-steered flight model, RK4 at `step_s`, a guidance
interval of GUIDANCE_INTERVAL_S at a held relative pitch (`closed_loop.fly_for`), MECO inside
the step at the commanded inertial velocity. Every interval a PEG cycle (`peg.cycle.cycle`) is
iterated from the current state; its commanded thrust direction at the middle of the interval is
turned into the relative pitch that points the thrust there: theta_R = asin(i_F . up) + delta,
with up the geodetic vertical at the predicted mid-interval position and delta the engines'
vacuum trim gimbal angle of the case's vehicle (thrust elevation = theta_R - delta; the
thesis': about -0.66 deg, the thrust line through the CG; a vehicle without trim geometry: 0).
The body follows the thrust direction; alpha is what results. The MECO velocity command is the
cycle's |vd|. Once the burn time to go is below FINAL_HOLD_S the last cycle's inertial
direction is held (re-pointed each interval) until MECO.

`peg-delayed`: until the dynamic pressure falls below `delay_dynamic_pressure_psf` the
definition's nominal alpha table is flown (the thesis' Table 4.1; another definition's nominal
optimum, `peg.nominal.alpha_table`), sampled each interval (alpha from the table at the
relative velocity plus the air-relative flight path angle, held for the interval); the PEG
cycles run from staging all the same (converged when they take over), their commands are
flown from then on. A vacuum (or a start above the threshold's dynamic pressure) flies PEG
from the first interval. Air data (dynamic pressure, relative velocity, air-relative flight
path angle) come from the true state, as a vehicle's air-data and navigation systems measure
them.

What the guidance knows (`peg.nominal.PegNominal`, from the case's definition): the nominal
vacuum thrust at the initial throttle, Isp, the acceleration limit, the target, the planet,
the current mass (navigation); not the case's thrust multiplier nor the atmosphere (aero
forces are disturbances it meets by re-cycling).

Failures: a cycle that does not converge keeps the last good command and says so in its
guidance-history entry ("held"); MAX_HELD_CYCLES in a row, or an end other than MECO, raise
GuidanceFailed with the reason.

details["guidance"]: one entry per interval: time_s, phase ("alpha-table", "peg", "final"),
pitch_command_deg, time_to_go_s, vgo_fps, meco_velocity_command_fps, iterations,
converged, error_fps, position_controlled, dynamic_pressure_psf, note.
"""

import math
import time
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.methods.peg import cycle as peg_cycle
from sim_core.methods.peg import nominal as peg_nominal
from sim_core.methods.peg.cycle import Cycle
from sim_core.methods.peg.nominal import PegNominal
from sim_core.models.aero import AeroTables
from sim_core.sim import flight, results
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import (
    GuidanceFailed,
    Segment,
    ended_before_meco,
    fly_for,
    segments_result,
)

GUIDANCE_INTERVAL_S = 1.0
FINAL_HOLD_S = 0.75  # with less burn time to go, the last direction is held to MECO
MAX_HELD_CYCLES = 10  # consecutive non-converged cycles -> GuidanceFailed
MAX_INTERVALS = 1500
DELAY_DYNAMIC_PRESSURE_PSF = 25.0  # peg-delayed: PEG takes over below this dynamic pressure
_OUT = {name: i for i, name in enumerate(flight.OUTPUT_NAMES)}


@dataclass(frozen=True)
class PegOptions:
    """`peg` (delay off) or `peg-delayed` (alpha table until q < the threshold [psf]);
    max_iterations per cycle after the first."""

    delayed: bool = False
    delay_dynamic_pressure_psf: float = DELAY_DYNAMIC_PRESSURE_PSF
    max_iterations: int = peg_cycle.MAX_ITERATIONS

    @property
    def method(self) -> str:
        return "peg-delayed" if self.delayed else "peg"


class PegGuidance:
    """The guidance computer's PEG state across cycles: what it knows of the case
    (`nominal`), the last good cycle (the command), the cycle and state the next one starts
    from, and the count of cycles held."""

    def __init__(self, x0: np.ndarray, options: PegOptions, nominal: PegNominal) -> None:
        self.options = options
        self.nominal = n = nominal
        first = peg_cycle.first_guess(x0, n.target, n.planet, n.first_guess_burn_s)
        c = peg_cycle.cycle(
            x0,
            first,
            n.vehicle,
            n.target,
            n.planet,
            np.zeros(3),
            iterations(peg_cycle.MAX_ITERATIONS_FIRST, n),
            n.vgo_relaxation,
        )
        self.start, self.x_start = (c, x0) if _finite(c) else (first, x0)
        self.good: Cycle | None = c if c.converged else None
        self.held = 0 if c.converged else 1
        self.last = c

    def update(self, x: np.ndarray) -> Cycle:
        """One cycle at state x -> the cycle whose command is flown: this one if it
        converged, else the last good one held (note says so), else (no good one yet) this."""
        n = self.nominal
        dv, _, _ = peg_cycle.navigation(x, self.x_start, 0.0, n.planet)
        c = peg_cycle.cycle(
            x,
            self.start,
            n.vehicle,
            n.target,
            n.planet,
            dv,
            iterations(self.options.max_iterations, n),
            n.vgo_relaxation,
        )
        if _finite(c):
            self.start, self.x_start = c, x
        self.last = c
        if c.converged:
            self.good, self.held = c, 0
            return c
        self.held += 1
        if self.good is None:
            return c
        return peg_cycle.hold(
            self.good,
            x,
            f"not converged in {c.iterations} iterations "
            f"(|vd - vp| = {c.error_fps:.3g} ft/s): last good command held",
        )


def iterations(max_iterations: int, nominal: PegNominal) -> int:
    """A cycle's iteration limit for the nominal's vgo relaxation w: max_iterations / w
    (rounded up; w = 1: max_iterations itself). A relaxed update moves w of the way per
    iteration: the Centaur-class stage (w 0.46) stalled at |vd - vp| ~ 0.05 ft/s, above the
    0.02 ft/s tolerance, with 9 iterations a cycle, and converges with 15."""
    return math.ceil(max_iterations / nominal.vgo_relaxation)


def _finite(c: Cycle) -> bool:
    return bool(np.all(np.isfinite(c.vgo)) and np.all(np.isfinite(c.rp)))


def pitch_for(x: np.ndarray, direction: np.ndarray, dt_s: float, nominal: PegNominal) -> float:
    """Relative pitch [rad] that points the thrust along `direction` (inertial unit vector)
    dt_s after state x: its elevation above the geodetic horizontal there (on the nominal's
    planet), plus the vehicle's trim gimbal angle."""
    _, up, _ = peg_cycle.navigation(x, x, dt_s, nominal.planet)
    return math.asin(max(-1.0, min(1.0, float(direction @ up)))) + nominal.trim_gimbal_rad


def alpha_table_rad(v_r_fps: float, nodes: tuple[float, ...], vals: tuple[float, ...]) -> float:
    """An alpha table (`peg.nominal.alpha_table`: relative-velocity nodes [ft/s], alpha [deg])
    at v_R [ft/s], linear between and beyond nodes -> [rad]."""
    i = min(max(int(np.searchsorted(nodes, v_r_fps)) - 1, 0), len(nodes) - 2)
    s = (v_r_fps - nodes[i]) / (nodes[i + 1] - nodes[i])
    return math.radians(vals[i] + s * (vals[i + 1] - vals[i]))


@cache
def _air_data(aero: AeroTables | None) -> ca.Function:
    return flight.pitch_model(aero).outputs


def air_data(
    x: np.ndarray, p: tuple[ca.DM, ca.DM], aero: AeroTables | None
) -> tuple[float, float, float]:
    """(dynamic pressure [psf], relative velocity [ft/s], air-relative flight path angle
    [rad]) of state x."""
    out = np.asarray(_air_data(aero)(x, 0.0, p[0], p[1])).ravel()
    gamma_air = -math.radians(float(out[_OUT["alpha_deg"]]))  # pitch 0: alpha = -gamma_air
    return float(out[_OUT["dynamic_pressure_psf"]]), float(out[_OUT["velocity_r_fps"]]), gamma_air


def fly_peg(
    case: Case,
    step_s: float = 1.0,
    aero: AeroTables | None = None,
    options: PegOptions = PegOptions(),
) -> results.FlightResult:
    """Fly `case` with PEG -> FlightResult `options.method` (module docstring)."""
    if not (np.isfinite(step_s) and 0.01 <= step_s <= 10.0):
        raise ValueError("step_s: must be within 0.01..10 s")
    if not (
        np.isfinite(options.delay_dynamic_pressure_psf) and options.delay_dynamic_pressure_psf > 0.0
    ):
        raise ValueError("delay_dynamic_pressure_psf: must be a positive number")
    t_start = time.perf_counter()
    p_true = flight.split_parameters(case.parameters())
    x = case.initial_state()
    dtg = GUIDANCE_INTERVAL_S
    segments: list[Segment] = []
    log: list[dict[str, Any]] = []
    nominal = peg_nominal.of_case(case)
    table: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # when first flown
    peg = PegGuidance(x, options, nominal)
    cmd = peg.good or peg.last
    phase = "alpha-table" if options.delayed else "peg"
    end = ""
    for k in range(MAX_INTERVALS):
        t = float(x[7])
        if k and phase != "final":  # the final phase holds the last command
            cmd = peg.update(x)
        if peg.held >= MAX_HELD_CYCLES:
            raise GuidanceFailed(
                f"no converged cycle in {peg.held} cycles in a row at "
                f"t = {t:.1f} s (|vd - vp| = {peg.last.error_fps:.3g} ft/s)"
            )
        q, v_r, gamma_air = air_data(x, p_true, aero)
        if phase == "alpha-table" and q < options.delay_dynamic_pressure_psf:
            phase = "peg"
        if phase == "peg" and peg.good is not None and cmd.tgo_s < FINAL_HOLD_S:
            phase = "final"
        if phase == "alpha-table" or peg.good is None:  # no PEG command (yet)
            table = table or peg_nominal.alpha_table(case, aero)
            pitch, v_meco = alpha_table_rad(v_r, *table) + gamma_air, math.inf
        else:
            pitch = pitch_for(x, cmd.direction(t + 0.5 * dtg), 0.5 * dtg, nominal)
            v_meco = cmd.meco_velocity_fps
        log.append(
            {
                "time_s": t,
                "phase": phase,
                "pitch_command_deg": math.degrees(pitch),
                "time_to_go_s": cmd.tgo_s,
                "vgo_fps": float(np.linalg.norm(cmd.vgo)),
                "meco_velocity_command_fps": v_meco if math.isfinite(v_meco) else None,
                "iterations": peg.last.iterations,
                "converged": peg.last.converged,
                "error_fps": peg.last.error_fps,
                "position_controlled": cmd.position_controlled,
                "dynamic_pressure_psf": q,
                "lambda": cmd.lam.tolist(),
                "lambda_dot_rad_s": cmd.lam_dot.tolist(),
                "t_lambda_s": cmd.t_lambda_s,
                "note": cmd.note,
            }
        )
        states, end = fly_for(x, pitch, dtg, v_meco, p_true, step_s, aero)
        segments.append((states, pitch))
        x = states[-1]
        if end:
            break
    else:
        end = "time_limit"
    if end != "meco":
        raise ended_before_meco(case, end, x)
    return segments_result(
        options.method, segments, end, p_true, aero, log, step_s, t_start, results.frame_of(case)
    )
