"""The predictor-corrector's outer loop (thesis 4.2.1, last paragraph): the "actual" vehicle
flown between guidance solves, and the flight result.

The case's true multipliers and atmosphere (`case.parameters()`), the pitch-steered flight
model, RK4 at `step_s`, one guidance interval (GUIDANCE_INTERVAL_EARLY_S before
the aim's switch time, then GUIDANCE_INTERVAL_LATE_S) at the current pitch command, so the
inner loop's computation is modelled as one interval of latency, as in the thesis.

Warm starts (thesis 4.2.1): the previous interval's solution shifted by one interval
(c2 -= dtg); when c2 runs out (below one interval) c3 is promoted to the first segment
(c1 = c3, the remaining time split in two); the first, the nominal solution, falls back on a
homotopy from the nominal initial state (`recovery`). A guidance interval without a solution
holds the previous solution (shifted); MAX_FAILED_INTERVALS in a row raise GuidanceFailed,
unless the held solution is due to close (below MIN_TIME_TO_GO_S): closing solves nothing
more, so it flies the held solution to MECO as it would a converged one.

Closing (thesis: "until a user-defined time-to-go minimum"): once the predicted time-to-go
falls below MIN_TIME_TO_GO_S the outer loop flies the last solution's remaining sequence,
the last segment at pitch c3 until the inertial velocity reaches c4 (MECO).

The outer loop itself (`fly_for`, `segments_result`) is the closed-loop driver every guidance
method shares (`sim_core.sim.closed_loop`). Guidance history (FlightResult.details["guidance"]):
see `fly_pc`.
"""

import math
import time
from typing import Any

import casadi as ca
import numpy as np

from sim_core.methods.pc.aim import Aim, aim_of
from sim_core.methods.pc.inner_loop import nominal_solution
from sim_core.methods.pc.recovery import solve_interval
from sim_core.methods.pc.sequence import (
    MAX_FAILED_INTERVALS,
    MAX_INTERVALS,
    MIN_TIME_TO_GO_S,
    guidance_interval,
)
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
    aim = aim_of(case, aero)  # the mission's nominal models and targets
    nom = nominal_solution(aero, aim)  # built once per process; not in wall_time_s
    t_start = time.perf_counter()
    p_true = flight.split_parameters(case.parameters())  # the "actual" vehicle (outer loop)
    z_warm, _ = shift_warm_start(nom.z, guidance_interval(0.0, aim))
    x0 = case.initial_state()
    segments, log, end = pc_loop(
        x0, float(nom.z[0]), z_warm, nom.c4_fps, p_true, step_s, aero, aim, np.array(aim.start)
    )
    x = segments[-1][0][-1]
    if end != "meco":
        raise ended_before_meco(case, end, x)
    frame = results.frame_of(case)
    return segments_result("pc", segments, end, p_true, aero, log, step_s, t_start, frame)


def pc_loop(
    x: np.ndarray,
    theta: float,
    z_warm: np.ndarray,
    c4: float,
    p_true: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
    aim: Aim | None = None,
    reference: np.ndarray | None = None,
) -> tuple[list[Segment], list[dict[str, Any]], str]:
    """The guidance loop of `fly_pc` from state x: theta [rad] is flown during the first
    interval, z_warm warm-starts its solve, c4 [ft/s] is the MECO velocity until a solution
    gives one; `aim` the mission (default: the thesis'); `reference`: a state z_warm solves
    from, the first solve's homotopy start (`solve_interval`). -> (outer-loop segments
    (states, pitch), guidance history, end reason)."""
    aim = aim or aim_of(Case(), aero)
    segments: list[Segment] = []
    log: list[dict[str, Any]] = []
    failed = 0
    end = ""
    for _ in range(MAX_INTERVALS):
        t = float(x[7])
        dtg = guidance_interval(t, aim)
        t0 = time.perf_counter()
        sol = solve_interval(x, theta, dtg, z_warm, aero, aim, reference)
        reference = None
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
            z = z_warm
        tgo = dtg + z[1] + z[3]
        if failed >= MAX_FAILED_INTERVALS and tgo >= MIN_TIME_TO_GO_S:
            raise GuidanceFailed(
                f"inner loop failed {failed} intervals in a row at t = {t:.1f} s: {sol.reason}"
            )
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
        z_warm, note = shift_warm_start(z, guidance_interval(float(x[7]), aim))
        if note:
            entry["recoveries"].append(note)
    else:
        end = "time_limit"
    return segments, log, end
