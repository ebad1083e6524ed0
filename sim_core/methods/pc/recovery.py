"""The predictor-corrector's automatic recovery checks (thesis fig. 4.6) and the solve of one
guidance interval that applies them (`solve_interval`); each recovery is logged.

Checks on the guess, before each solve: third event not reached (energy after segment 2
already above the target orbit's) -> shorter c2 guess; all mass burned -> shorter t3 guess;
hyperbolic orbit -> lower pitch guesses; altitude floor (the aim's, or the
start's altitude if lower: the prediction begins at the current state) -> raise the upper
pitch bound; a NaN prediction -> pitch guesses reset to the nominal solution's.

After Newton: targets met on the descending branch (MECO flight path angle negative: the
vehicle peaked above the target altitude; the two branches lie a few degrees of c3 apart and
a far-off first guess can land on either) -> higher c3 guess. After a failed solve (Newton,
then IPOPT's feasibility fallback), on the bounds: a pitch control stuck on its upper bound
-> raise the upper pitch bound; on its lower bound -> widen it; no convergence otherwise ->
restart from the nominal pitches. MAX_RECOVERIES corrections per interval in all.

Homotopy (not in the thesis): when all that fails on the first interval, whose warm start is
the nominal solution, the solve is carried by continuation from the nominal initial state to
the case's (`homotopy`): a start far from the nominal one can make the nominal pitch program's
prediction dive through the surface and diverge (read as a hyperbolic orbit).

Re-plan (`replan`, not in the thesis): a state far from any warm start (the NN's domain guard
hands over wherever the networks left the vehicle) gets its first warm start from the event
sequence's optimum from that state, IPOPT over the whole control space (`wide_bounds`) from a
few guesses (REPLAN_PITCHES_DEG): the heaviest ascending one, else a descending one, which the
descending-branch recovery above carries across the fold.
Angles [rad] inside, [deg] in the constants' names; times [s]; altitudes [ft].
"""

from dataclasses import replace

import numpy as np

from sim_core.methods.pc.aim import Aim
from sim_core.methods.pc.homotopy import homotopy
from sim_core.methods.pc.inner_loop import (
    Bounds,
    Evaluation,
    InnerLoop,
    Solution,
    default_bounds,
    inner_loop,
    ipopt,
    newton,
    nominal_solution,
    rejection,
    solution,
    wide_bounds,
)
from sim_core.methods.pc.sequence import (
    C2_SHORTEN_FACTOR,
    DESCENDING_C3_RAISE_DEG,
    HYPERBOLIC_PITCH_DROP_DEG,
    MAX_RECOVERIES,
    NEWTON_TOLERANCE,
    PITCH_BOUND_DEG,
    PITCH_BOUND_RAISE_DEG,
    PITCH_LIMITS_DEG,
    T3_MIN_S,
    WEIGHT,
)
from sim_core.models import constants as C
from sim_core.models.aero import AeroTables
from sim_core.models.dynamics import ALTITUDE

# re-plan guesses: (c1, c3) [deg] of the three pitch pairs tried besides the caller's guess
REPLAN_PITCHES_DEG = ((0.0, 0.0), (20.0, 0.0), (0.0, 20.0))


def descending(ev: Evaluation, aim: Aim) -> bool:
    """The targets met on the descending branch: with the apsides and altitude fixed the MECO
    flight path angle is +-gamma (`inner_loop` docstring); negative, the vehicle climbed above
    the target altitude and dives back to it. IPOPT's feasibility fallback ignores the angle
    too, so only a guess on the other side of the fold between the branches helps."""
    return ev.energy_end < 0.0 and ev.g[3] < aim.flight_path_min_deg


def toward_ascending(z: np.ndarray, bounds: Bounds) -> np.ndarray:
    """Descending-branch recovery: the last segment's pitch guess c3 raised (less dive), its
    upper bound with it."""
    z_new = z.copy()
    z_new[2] = min(z[2] + DESCENDING_C3_RAISE_DEG * C.DEG, PITCH_LIMITS_DEG[1] * C.DEG)
    bounds.hi[2] = max(
        bounds.hi[2], min(z_new[2] + PITCH_BOUND_DEG * C.DEG, PITCH_LIMITS_DEG[1] * C.DEG)
    )
    return z_new


def guess_check(
    il: InnerLoop,
    x: np.ndarray,
    theta0: float,
    dtg: float,
    z: np.ndarray,
    bounds: Bounds,
    nominal_z: np.ndarray,
) -> tuple[str, np.ndarray]:
    """Recovery checks on the prediction of a guess (thesis fig. 4.6) -> (recovery or '', the
    corrected guess); may raise the upper pitch bounds in place."""
    ev, aim = il.eval(x, theta0, dtg, z), il.aim
    if not ev.finite:
        return "nan prediction: pitch guesses reset to the nominal solution's", np.array(
            [nominal_z[0], z[1], nominal_z[2], z[3]]
        )
    if ev.energy_seg2 > aim.target_energy_ft2_s2:
        z_new = z.copy()
        z_new[1] *= C2_SHORTEN_FACTOR
        return "third event not reached: shorter c2 guess", z_new
    if ev.x_end[WEIGHT] <= aim.weight_floor_lb:
        z_new = z.copy()
        z_new[3] *= C2_SHORTEN_FACTOR
        return "all mass burned: shorter t3 guess", z_new
    if ev.energy_end >= 0.0:
        drop = HYPERBOLIC_PITCH_DROP_DEG * C.DEG
        return "hyperbolic orbit: lower pitch guesses", z - np.array([drop, 0.0, drop, 0.0])
    # the floor, or the start if lower (a 4-sigma low start at 95,000 ft is no descent)
    if ev.altitude_min_ft < min(aim.altitude_floor_ft, float(ALTITUDE(x))):
        raise_rad = PITCH_BOUND_RAISE_DEG * C.DEG
        bounds.hi[[0, 2]] = np.minimum(bounds.hi[[0, 2]] + raise_rad, PITCH_LIMITS_DEG[1] * C.DEG)
        z_new = z.copy()
        z_new[0] = min(z[0] + raise_rad, bounds.hi[0])
        return "altitude floor: upper pitch bound raised", z_new
    return "", z


def solve_interval(
    x: np.ndarray,
    theta0_rad: float,
    dtg_s: float,
    z_warm: np.ndarray,
    aero: AeroTables | None = None,
    aim: Aim | None = None,
    reference: np.ndarray | None = None,
) -> Solution:
    """The inner loop of one guidance interval (thesis 4.2.1, fig. 4.6): recovery checks on
    the guess, Newton, IPOPT fallback; after a failure, bound recoveries and a retry, up to
    MAX_RECOVERIES corrections in all. Every correction is listed in `recoveries`. `aim`:
    the mission (default: the thesis'). `reference`: a state z_warm solves from (the nominal
    start on the first interval); if all that fails, a homotopy from it to x (`homotopy`),
    each of its solves this one."""
    failed = _solve_interval(x, theta0_rad, dtg_s, z_warm, aero, aim)
    if failed.ok or reference is None:
        return failed
    iterations = [failed.iterations]

    def solve(xs: np.ndarray, z: np.ndarray) -> tuple[bool, np.ndarray, Solution]:
        sol = _solve_interval(xs, theta0_rad, dtg_s, z, aero, aim)
        iterations.append(sol.iterations)
        return sol.ok, sol.z, sol

    sol, solves = homotopy(solve, reference, x, np.array(z_warm, dtype=float))
    if sol is None:
        note = f"homotopy from the reference state: no solution in {solves} solves"
        return replace(failed, recoveries=[*failed.recoveries, note], iterations=sum(iterations))
    note = f"homotopy from the reference state: solved in {solves} solves"
    return replace(
        sol,
        iterations=sum(iterations),
        method=f"homotopy, {sol.method}",
        recoveries=[*failed.recoveries, note, *sol.recoveries],
    )


def _solve_interval(
    x: np.ndarray,
    theta0_rad: float,
    dtg_s: float,
    z_warm: np.ndarray,
    aero: AeroTables | None,
    aim: Aim | None,
) -> Solution:
    """`solve_interval` without the homotopy."""
    il = inner_loop(aero, aim)
    aim = il.aim
    nominal_z = nominal_solution(aero, aim).z
    z_guess = np.array(z_warm, dtype=float)
    bounds = default_bounds(z_guess, dtg_s, aim.time_max_s)
    recoveries: list[str] = []
    iterations = 0
    reason = ""

    def keep_inside(z: np.ndarray) -> np.ndarray:
        z = np.maximum(z, np.array([-np.inf, bounds.lo[1], -np.inf, T3_MIN_S]))
        bounds.lo = np.minimum(bounds.lo, z)
        bounds.hi = np.maximum(bounds.hi, z)
        return z

    while len(recoveries) <= MAX_RECOVERIES:
        rec, z_guess = guess_check(il, x, theta0_rad, dtg_s, z_guess, bounds, nominal_z)
        z_guess = keep_inside(z_guess)
        if rec:
            recoveries.append(rec)
            continue
        nt = newton(il, x, theta0_rad, dtg_s, z_guess, bounds)
        z, ev = nt.z, nt.evaluation
        iterations += nt.iterations
        if nt.converged and not rejection(ev, aim):
            return solution(ev, z, dtg_s, iterations, "newton", recoveries)
        if nt.converged and descending(ev, aim):
            z_guess = toward_ascending(z_guess, bounds)
            recoveries.append(f"{rejection(ev, aim)}: descending branch -> higher c3 guess")
            continue
        fb = ipopt(il, il.feasibility, x, theta0_rad, dtg_s, z_guess, bounds)
        iterations += fb.iterations
        ev_i = il.eval(x, theta0_rad, dtg_s, fb.z)
        if (
            fb.converged
            and ev_i.finite
            and np.max(np.abs(ev_i.r)) < NEWTON_TOLERANCE
            and not rejection(ev_i, aim)
        ):
            return solution(ev_i, fb.z, dtg_s, iterations, "ipopt", recoveries)
        if ev_i.finite:
            z, ev = fb.z, ev_i
        reason = f"newton: {nt.note or rejection(ev, aim)}; ipopt: {fb.status}"
        widen = PITCH_BOUND_RAISE_DEG * C.DEG
        if np.any(np.isclose(z[[0, 2]], bounds.hi[[0, 2]])):
            rec = "pitch at its upper bound: upper pitch bound raised"
            bounds.hi[[0, 2]] = np.minimum(bounds.hi[[0, 2]] + widen, PITCH_LIMITS_DEG[1] * C.DEG)
        elif np.any(np.isclose(z[[0, 2]], bounds.lo[[0, 2]])):
            rec = "pitch at its lower bound: lower pitch bound widened"
            bounds.lo[[0, 2]] = np.maximum(bounds.lo[[0, 2]] - widen, PITCH_LIMITS_DEG[0] * C.DEG)
        else:
            rec = "no convergence: restart from the nominal solution's pitches"
            z_guess = np.array([nominal_z[0], z_guess[1], nominal_z[2], z_guess[3]])
            bounds = default_bounds(z_guess, dtg_s, aim.time_max_s)
        recoveries.append(f"{reason} -> {rec}")
    return Solution(
        False,
        z_guess,
        np.full(4, np.nan),
        float("nan"),
        float("nan"),
        iterations,
        "",
        recoveries,
        reason or "recovery checks exhausted",
    )


def replan(
    x: np.ndarray,
    theta0_rad: float,
    dtg_s: float,
    z_guess: np.ndarray,
    aero: AeroTables | None = None,
    aim: Aim | None = None,
) -> tuple[np.ndarray, str]:
    """A warm start from a far-off state x (module docstring): the event sequence's optimum
    (maximum injected weight, targets met) from z_guess and from REPLAN_PITCHES_DEG with
    z_guess's segment times. -> (z, what was found) ; z_guess itself if no solve converged."""
    il = inner_loop(aero, aim)
    guesses = [np.asarray(z_guess, dtype=float)]
    guesses += [
        np.array([c1 * C.DEG, z_guess[1], c3 * C.DEG, z_guess[3]]) for c1, c3 in REPLAN_PITCHES_DEG
    ]
    ascending: list[tuple[float, np.ndarray]] = []
    descending_z: list[np.ndarray] = []
    for z0 in guesses:
        opt = ipopt(il, il.optimal, x, theta0_rad, dtg_s, z0, wide_bounds(il.aim.time_max_s))
        ev = il.eval(x, theta0_rad, dtg_s, opt.z)
        if not (opt.converged and ev.finite and ev.energy_end < 0.0):
            continue
        if rejection(ev, il.aim):
            descending_z.append(opt.z)
        else:
            ascending.append((float(ev.x_end[WEIGHT]), opt.z))
    if ascending:
        return max(ascending, key=lambda a: a[0])[1], "re-plan: sequence optimum"
    if descending_z:
        return descending_z[0], "re-plan: sequence optimum on the descending branch"
    return np.asarray(z_guess, dtype=float), "re-plan: no optimum, guess kept"
