"""The predictor-corrector's outer loop (thesis 4.2.1, last paragraph): the "actual" vehicle
flown between guidance solves, and the flight result.

The case's true multipliers and atmosphere (`case.parameters()`), the pitch-steered flight
model, RK4 at `step_s`, one guidance interval (GUIDANCE_INTERVAL_EARLY_S before
INTERVAL_SWITCH_TIME_S, then GUIDANCE_INTERVAL_LATE_S) at the current pitch command, so the
inner loop's computation is modelled as one interval of latency, as in the thesis.

Warm starts (thesis 4.2.1): the previous interval's solution shifted by one interval
(c2 -= dtg); when c2 runs out (below one interval) c3 is promoted to the first segment
(c1 = c3, the remaining time split in two). A guidance interval without a solution holds the
previous solution (shifted); MAX_FAILED_INTERVALS in a row raise GuidanceFailed.

Closing (thesis: "until a user-defined time-to-go minimum"): once the predicted time-to-go
falls below MIN_TIME_TO_GO_S the outer loop flies the last solution's remaining sequence,
the last segment at pitch c3 until the inertial velocity reaches c4 (MECO).

`fly_law`, `fly_for` and `segments_result` are the outer loop of every guidance method
(pc-optimal, nn, peg). Guidance history (FlightResult.details["guidance"]): see `fly_pc`.
"""

import math
import time
from collections.abc import Callable
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.methods.pc.inner_loop import nominal_solution
from sim_core.methods.pc.recovery import solve_interval
from sim_core.methods.pc.sequence import (
    MAX_FAILED_INTERVALS,
    MAX_INTERVALS,
    MIN_TIME_TO_GO_S,
    GuidanceFailed,
    guidance_interval,
)
from sim_core.models.aero import AeroTables
from sim_core.sim import flight, results
from sim_core.sim.case import Case

# outer-loop segments: (states (n, 8), pitch [rad] held over the segment, or one per state)
Segment = tuple[np.ndarray, float | np.ndarray]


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


def shift_warm_start(z: np.ndarray, dtg_s: float) -> tuple[np.ndarray, str]:
    """Warm start for the next interval: the previous solution one interval later (c2 -= dtg);
    when c2 runs out, c3 is promoted to the first segment (the known pitfall)."""
    c1, c2, c3, t3 = z
    c2 -= dtg_s
    if c2 < dtg_s:
        rest = c2 + t3
        return np.array([c3, 0.5 * rest, c3, 0.5 * rest]), "c2 ran out: c3 promoted to c1"
    return np.array([c1, c2, c3, t3]), ""


def fly_pc(case: Case, step_s: float = 1.0, aero: AeroTables | None = None) -> results.FlightResult:
    """Fly `case` with predictor-corrector guidance (thesis 4.2) -> FlightResult "pc".

    details["guidance"]: one entry per guidance interval (time_s, state (the outer-loop state
    the inner loop started from), pitch_command_deg (flown during the interval),
    guidance_interval_s, predicted_time_to_go_s, predicted_meco_velocity_fps, controls
    (c1 deg, c2 s, c3 deg, t3 s), iterations, solve_time_s, method, recoveries).
    Raises GuidanceFailed when the inner loop fails irrecoverably or the vehicle ends
    before MECO.
    """
    if not (np.isfinite(step_s) and 0.01 <= step_s <= 10.0):
        raise ValueError("step_s: must be within 0.01..10 s")
    nom = nominal_solution(aero)  # built once per process; not in wall_time_s
    t_start = time.perf_counter()
    p_true = flight.split_parameters(case.parameters())  # the "actual" vehicle (outer loop)
    z_warm, _ = shift_warm_start(nom.z, guidance_interval(0.0))
    segments, log, end = pc_loop(
        case.initial_state(), float(nom.z[0]), z_warm, nom.c4_fps, p_true, step_s, aero
    )
    x = segments[-1][0][-1]
    if end != "meco":
        raise GuidanceFailed(f"vehicle ended by {end} at t = {float(x[7]):.1f} s")
    return segments_result("pc", segments, end, p_true, aero, log, step_s, t_start)


def pc_loop(
    x: np.ndarray,
    theta: float,
    z_warm: np.ndarray,
    c4: float,
    p_true: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
) -> tuple[list[Segment], list[dict[str, Any]], str]:
    """The guidance loop of `fly_pc` from state x: theta [rad] is flown during the first
    interval, z_warm warm-starts its solve, c4 [ft/s] is the MECO velocity until a solution
    gives one. -> (outer-loop segments (states, pitch), guidance history, end reason)."""
    segments: list[Segment] = []
    log: list[dict[str, Any]] = []
    failed = 0
    end = ""
    for _ in range(MAX_INTERVALS):
        t = float(x[7])
        dtg = guidance_interval(t)
        t0 = time.perf_counter()
        sol = solve_interval(x, theta, dtg, z_warm, aero)
        entry: dict[str, Any] = {
            "time_s": t,
            "state": x.tolist(),
            "pitch_command_deg": math.degrees(theta),
            "guidance_interval_s": dtg,
            "iterations": sol.iterations,
            "solve_time_s": time.perf_counter() - t0,
            "method": sol.method,
            "recoveries": list(sol.recoveries),
        }
        if sol.ok:
            failed = 0
            z, c4 = sol.z, sol.c4_fps
        else:
            failed += 1
            entry["recoveries"].append(f"no solution ({sol.reason}): previous solution held")
            if failed >= MAX_FAILED_INTERVALS:
                raise GuidanceFailed(
                    f"inner loop failed {failed} intervals in a row at t = {t:.1f} s: {sol.reason}"
                )
            z = z_warm
        tgo = dtg + z[1] + z[3]
        entry |= {
            "predicted_time_to_go_s": float(tgo),
            "predicted_meco_velocity_fps": c4,
            "controls": [math.degrees(z[0]), float(z[1]), math.degrees(z[2]), float(z[3])],
        }
        log.append(entry)
        if tgo < MIN_TIME_TO_GO_S:
            # closing: fly the remaining sequence, the last segment to MECO at c4
            for pitch, dur in ((theta, dtg), (float(z[0]), float(z[1]))):
                states, end = fly_for(x, pitch, dur, c4, p_true, step_s, aero)
                segments.append((states, pitch))
                x = states[-1]
                if end:
                    break
            if not end:
                model = flight.pitch_model(aero)
                raw = model.fly(x, np.array([z[2]]), c4, p_true, step_s)
                segments.append((raw.states, float(z[2])))
                end = raw.end_reason
            break
        states, end = fly_for(x, theta, dtg, c4, p_true, step_s, aero)
        segments.append((states, theta))
        x = states[-1]
        if end:
            break
        theta = float(z[0])
        z_warm, note = shift_warm_start(z, guidance_interval(float(x[7])))
        if note:
            entry["recoveries"].append(note)
    else:
        end = "time_limit"
    return segments, log, end


def segments_result(
    method: str,
    segments: list[Segment],
    end: str,
    p: tuple[ca.DM, ca.DM],
    aero: AeroTables | None,
    log: list[dict[str, Any]],
    step_s: float,
    t_start: float,
) -> results.FlightResult:
    """Concatenate the outer-loop segments (each one's first state is the previous one's
    last) into a FlightResult; histories with the pitch held in each segment, or flown at
    each state (`fly_law`'s pitches)."""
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
    )
