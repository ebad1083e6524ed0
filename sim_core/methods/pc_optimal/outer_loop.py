"""pc-optimal's outer loop (not in the thesis): pc's (`pc.outer_loop` on the shared
closed-loop driver `sim_core.sim.closed_loop`: the case's true conditions, the pitch-steered
flight model, one guidance interval of latency, closing to MECO under MIN_TIME_TO_GO_S of
predicted time-to-go, where a held law is flown to MECO however many solves failed before),
flying the inner loop's pitch law itself,
sampled at the middle of each outer RK4 step, so each interval's command is a pitch [rad] and
a pitch rate [rad/s]. The re-optimization schedule (IPOPT every reoptimize_every-th interval,
Newton re-targeting between; `inner_loop` docstring) is set here.
"""

import math
import time
from typing import Any

import casadi as ca
import numpy as np

from sim_core.methods.pc import guidance_interval
from sim_core.methods.pc.aim import Aim, aim_of
from sim_core.methods.pc.sequence import (
    MAX_FAILED_INTERVALS,
    MAX_INTERVALS,
    MIN_TIME_TO_GO_S,
    WEIGHT,
)
from sim_core.methods.pc_optimal.inner_loop import (
    law_pitch,
    nominal_optimum,
    optimal_inner_loop,
    optimize_interval,
    shift_law,
)
from sim_core.models.aero import AeroTables
from sim_core.sim import flight, results
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import (
    GuidanceFailed,
    Segment,
    ended_before_meco,
    fly_law,
    segments_result,
)

# --- re-optimization schedule (README, "pc-optimal") -----------------------------------------
OPT_REOPTIMIZE_EVERY = 1_000_000  # IPOPT every k-th interval (1: every interval)
OPT_HESSIAN_EVERY = 1_000_000  # Lagrangian Hessian re-evaluated every m-th Newton interval


def fly_pc_optimal(
    case: Case,
    step_s: float = 1.0,
    aero: AeroTables | None = None,
    reoptimize_every: int = OPT_REOPTIMIZE_EVERY,
    hessian_every: int = OPT_HESSIAN_EVERY,
) -> results.FlightResult:
    """Fly `case` with the optimizing predictor-corrector -> FlightResult "pc-optimal".

    reoptimize_every: IPOPT every k-th interval, Newton re-targeting between (1: IPOPT every
    interval); hessian_every: the Newton steps' Hessian re-evaluated every m-th interval. The
    first interval starts from the nominal optimum (law, multipliers, Hessian).

    details["guidance"]: per interval time_s, state, pitch_command_deg (at the start of the
    interval), pitch_rate_command_deg_s, guidance_interval_s, predicted_time_to_go_s,
    predicted_meco_velocity_fps, predicted_weight_lb, law_deg, iterations, solve_time_s,
    method ("ipopt" or "newton"), status, recoveries.
    GuidanceFailed when the inner loop fails irrecoverably or the vehicle ends before MECO.
    """
    if not (np.isfinite(step_s) and 0.01 <= step_s <= 10.0):
        raise ValueError("step_s: must be within 0.01..10 s")
    if reoptimize_every < 1 or hessian_every < 1:
        raise ValueError("reoptimize_every, hessian_every: must be at least 1")
    aim = aim_of(case, aero)  # the mission's nominal models and targets
    il = optimal_inner_loop(aero, aim)
    law, lam_g, hessian = nominal_optimum(aero, aim)  # starts at t = 0; once per process
    il.lam_g, il.hessian = lam_g.copy(), hessian.copy()  # every flight starts the same way
    t_start = time.perf_counter()
    p_true = flight.split_parameters(case.parameters())
    dtg = guidance_interval(0.0, aim)
    pa, pb = law_pitch(law[:-1], law[-1], 0.0), law_pitch(law[:-1], law[-1], dtg)
    segments, log, end = pco_loop(
        case.initial_state(),
        (pa, pb, dtg),
        shift_law(law, dtg),
        p_true,
        step_s,
        aero,
        reoptimize_every,
        hessian_every,
        aim,
        np.array(aim.start),
    )
    if end != "meco":
        x = segments[-1][0][-1]
        raise ended_before_meco(case, end, x)
    frame = results.frame_of(case)
    return segments_result("pc-optimal", segments, end, p_true, aero, log, step_s, t_start, frame)


def pco_loop(
    x: np.ndarray,
    interval: tuple[float, float, float],
    law: np.ndarray,
    p_true: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
    reoptimize_every: int = OPT_REOPTIMIZE_EVERY,
    hessian_every: int = OPT_HESSIAN_EVERY,
    aim: Aim | None = None,
    reference: np.ndarray | None = None,
) -> tuple[list[Segment], list[dict[str, Any]], str]:
    """The guidance loop of `fly_pc_optimal` from state x: interval = (pitch at its start,
    pitch at its end [rad], its length dtg [s]) is flown first, `law` (nodes [rad], T [s],
    starting after it) warm-starts its solve, which re-targets from the inner loop's current
    multipliers and Hessian (`OptimalInnerLoop.lam_g`, `.hessian`: set them first); `aim` the
    mission (default: the thesis'); `reference`: a state `law` is an optimum from, the first
    solve's homotopy start (`optimize_interval`). -> (outer-loop segments (states, pitch per
    state), guidance history, end reason)."""
    il = optimal_inner_loop(aero, aim)
    aim = il.aim
    pa, pb, dtg = interval
    v_meco = float("inf")
    segments: list[Segment] = []
    log: list[dict[str, Any]] = []
    failed = 0
    since_ipopt = since_hessian = 1  # the warm start's optimum: the interval before the first
    end = ""

    for _ in range(MAX_INTERVALS):
        t = float(x[7])
        t0 = time.perf_counter()
        recoveries: list[str] = []
        ok, its, method = False, 0, "newton"
        if since_ipopt < reoptimize_every:
            if since_hessian >= hessian_every:
                il.refresh_hessian(x, pa, pb, dtg, law)
                since_hessian = 0
            ok, sol, xe, its, status = il.retarget(x, pa, pb, dtg, law)
            if not ok:
                recoveries.append(f"{status}: re-optimized")
        if not ok:
            method = "ipopt"
            (ok, sol, xe, its2, status), recs = optimize_interval(
                il, x, pa, pb, dtg, law, bool(log), reference
            )
            its += its2
            recoveries += recs
            since_ipopt = since_hessian = 0
        reference = None
        since_ipopt += 1
        since_hessian += 1
        if ok:
            failed = 0
            law, v_meco = sol, float(np.linalg.norm(xe[3:6]))
        else:
            failed += 1
            recoveries.append(f"no solution ({status}): previous law held")
        tgo = dtg + float(law[-1])
        if failed >= MAX_FAILED_INTERVALS and tgo >= MIN_TIME_TO_GO_S:  # (pc's closing rule)
            raise GuidanceFailed(
                f"pc-optimal inner loop failed {failed} intervals in a row "
                f"at t = {t:.1f} s: {status}"
            )
        log.append(
            {
                "time_s": t,
                "state": x.tolist(),
                "pitch_command_deg": math.degrees(pa),
                "pitch_rate_command_deg_s": math.degrees(pb - pa) / dtg,
                "guidance_interval_s": dtg,
                "predicted_time_to_go_s": tgo,
                "predicted_meco_velocity_fps": v_meco,
                "predicted_weight_lb": float(xe[WEIGHT]),
                "law_deg": np.degrees(law[:-1]).tolist(),
                "iterations": its,
                "solve_time_s": time.perf_counter() - t0,
                "method": method,
                "status": status,
                "recoveries": recoveries,
            }
        )
        t_law = t + dtg
        current = (t, pa, pb, dtg)

        def interval_pitch(tt: float, c: tuple[float, ...] = current) -> float:
            return c[1] + (c[2] - c[1]) * (tt - c[0]) / c[3]

        def law_of_t(tt: float, lw: np.ndarray = law, t_l: float = t_law) -> float:
            return law_pitch(lw[:-1], lw[-1], tt - t_l)

        if tgo < MIN_TIME_TO_GO_S:
            states, pitches, end = fly_law(x, interval_pitch, dtg, v_meco, p_true, step_s, aero)
            segments.append((states, pitches))
            x = states[-1]
            if not end:
                big = 2.0 * float(law[-1]) + MIN_TIME_TO_GO_S  # ends at MECO, v_I = v_meco
                states, pitches, end = fly_law(x, law_of_t, big, v_meco, p_true, step_s, aero)
                segments.append((states, pitches))
                x = states[-1]
            break
        states, pitches, end = fly_law(x, interval_pitch, dtg, v_meco, p_true, step_s, aero)
        segments.append((states, pitches))
        x = states[-1]
        if end:
            break
        dtg = guidance_interval(float(x[7]), aim)
        pa, pb = law_pitch(law[:-1], law[-1], 0.0), law_pitch(law[:-1], law[-1], dtg)
        law = shift_law(law, dtg)
    else:
        end = "time_limit"
    return segments, log, end
