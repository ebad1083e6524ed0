"""Predictor-corrector guidance (thesis 4.2): a nominal-model inner loop re-targets the orbit
every guidance interval; the outer loop flies the "actual" vehicle at the held pitch command.

Why one module of ~690 lines: the inner loop, its recovery checks (thesis fig. 4.6) and the
outer loop share the event-sequence definition and its constants; their split into a `pc/`
package is the layout issue's (#13) move, with the rest of sim_core's subpackages.

Outer loop (thesis 4.2.1, last paragraph): the case's true multipliers and atmosphere
(`case.parameters()`), the pitch-steered flight model, RK4 at `step_s`, one guidance interval
(GUIDANCE_INTERVAL_EARLY_S before INTERVAL_SWITCH_TIME_S, then GUIDANCE_INTERVAL_LATE_S) at
the current pitch command, so the inner loop's computation is modelled as one interval of
latency, as in the thesis.

Inner loop (thesis 4.2.1, the "guidance computer"): NOMINAL models only (100% thrust and
aero, US76, no wind), baked into the compiled functions as constants, so it cannot see the
case's true conditions. From the current outer-loop state it predicts the event sequence

1. the current pitch command for dtg (the guidance interval), N_SEG1 RK4 steps;
2. pitch = c1 for c2 seconds, N_SEG2 RK4 steps of c2 / N_SEG2;
3. pitch = c3 for t3 seconds, N_SEG3 RK4 steps of t3 / N_SEG3; MECO at the end, so the
   MECO inertial velocity c4 = |v(end)| is a result.

Carrying t3 instead of c4 (as optimize.py carries t_f) keeps the end state smooth in the
controls: fixed step counts of variable length, no fractional last step. The unknowns are
z = (c1 [rad], c2 [s], c3 [rad], t3 [s]); c4 follows from z.

Targets: eq. 4.9 aimed at the middle of each range (TARGET_VALUES: perigee 50.005 nmi,
apogee 100.005 nmi, geodetic altitude 377,500 ft). The flight path angle range
(0.05-60 deg) is an inequality, and with the apsides and altitude fixed the MECO flight path
angle is determined (the radius fixes it on the ascending branch): it is a check, not a
fourth equation. That leaves 3 equations in 4 unknowns, the one-parameter family of
solutions the thesis' NPSOL targeting chose from by staying near its start point. We square
the system the same way, explicitly: the 4th equation keeps the solution on the hyperplane
through the warm start orthogonal to the null direction n0 of the scaled Jacobian at the
warm start, n0 . (u - u0) = 0 (u: the scaled controls). To first order that is the
minimum-norm correction of the warm start; it makes the step unique and lets a plain damped
Newton method with exact CasADi Jacobians converge quadratically. Line search on the
residual norm; fallback: an IPOPT feasibility solve (closest scaled controls to the warm
start meeting the targets within the bounds).

Warm starts (thesis 4.2.1): the first from the optimum of this event sequence from the
nominal initial state (IPOPT, maximum injected weight, solved once per process), then the
previous interval's solution shifted by one interval (c2 -= dtg). Pitch bounds +-15 deg of
the warm start, c2 within [one interval, time-to-go - one interval]. When c2 runs out (below
one interval) c3 is promoted to the first segment (c1 = c3, the remaining time split in two).

Automatic recovery checks (thesis fig. 4.6), each logged in the guidance history:
third event not reached (energy after segment 2 already above the target orbit's) -> shorter
c2 guess; all mass burned -> shorter t3 guess; hyperbolic orbit -> lower pitch guesses;
altitude floor (INNER_ALTITUDE_FLOOR_FT, or the start's altitude if lower: the prediction
begins at the current state) or a pitch control stuck on its upper bound -> raise
the upper pitch bound; a NaN prediction -> pitch guesses reset to the nominal solution's; a
pitch on its lower bound -> widen it; targets met on the descending branch (MECO flight path
angle negative: the vehicle peaked above the target altitude; the two branches lie a few
degrees of c3 apart and a far-off first guess can land on either) -> higher c3 guess; no
convergence otherwise -> restart from the nominal pitches. The guess is checked before each
solve, the bounds after a failed one. A guidance interval without a solution holds the
previous solution (shifted); MAX_FAILED_INTERVALS in a row raise GuidanceFailed.

Closing (thesis: "until a user-defined time-to-go minimum"): once the predicted time-to-go
falls below MIN_TIME_TO_GO_S the outer loop flies the last solution's remaining sequence,
the last segment at pitch c3 until the inertial velocity reaches c4 (MECO).

"pc-optimal" (not in the thesis, sim_core.methods.pc_optimal) flies the same loops with an
inner loop that maximizes the injected weight over a piecewise-linear pitch law.

Guidance history (FlightResult.details["guidance"]): one entry per interval, see `fly_pc`.
"""

import math
import time
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.models import constants as C
from sim_core.models import targets
from sim_core.models.aero import AeroTables
from sim_core.models.dynamics import ALTITUDE, N_MULT, N_STATE, atmosphere_at
from sim_core.sim import flight, results
from sim_core.sim.case import Case
from sim_core.sim.rk4 import rk4_step

# --- guidance schedule (thesis 4.2.2) ---------------------------------------------------------
GUIDANCE_INTERVAL_EARLY_S = 5.0
GUIDANCE_INTERVAL_LATE_S = 3.0
INTERVAL_SWITCH_TIME_S = 200.0
MIN_TIME_TO_GO_S = 10.0  # below this predicted time-to-go, stop guiding and fly to MECO
MAX_INTERVALS = 400  # safety stop on the guidance loop
MAX_FAILED_INTERVALS = 3  # consecutive intervals without a solution -> GuidanceFailed

# --- inner-loop discretization ----------------------------------------------------------------
N_SEG1 = 2  # RK4 steps over the current guidance interval
N_SEG2 = 20  # RK4 steps of c2 / N_SEG2
N_SEG3 = 20  # RK4 steps of t3 / N_SEG3
N_Z = 4  # (c1, c2, c3, t3)
N_TARGETED = 3  # perigee, apogee, geodetic altitude (eq. 4.9 middles)

# --- targets: the middle of each eq. 4.9 range ------------------------------------------------
TARGET_VALUES = np.array(
    [sum(C.TARGET_PERIGEE_NMI) / 2, sum(C.TARGET_APOGEE_NMI) / 2, sum(C.TARGET_ALTITUDE_GD_FT) / 2]
)
# half-widths of the ranges: the residual scale (|r| = 1 is the edge of the box)
_RANGES = (C.TARGET_PERIGEE_NMI, C.TARGET_APOGEE_NMI, C.TARGET_ALTITUDE_GD_FT)
RESIDUAL_SCALE = np.array([hi - lo for lo, hi in _RANGES]) / 2
# control scale: 10 deg of pitch weighs as much as 10 s of segment time (the gauge metric)
PITCH_SCALE_RAD = 10.0 * C.DEG
TIME_SCALE_S = 10.0
Z_SCALE = np.array([PITCH_SCALE_RAD, TIME_SCALE_S, PITCH_SCALE_RAD, TIME_SCALE_S])
W_SCALE_LB = 1.0e4

# --- Newton --------------------------------------------------------------------------------
NEWTON_TOLERANCE = 1e-2  # max scaled residual (5e-5 nmi on the apsides, 25 ft of altitude)
NEWTON_MAX_ITERATIONS = 12
IPOPT_TOLERANCE = 0.5 * NEWTON_TOLERANCE  # IPOPT's target band, inside Newton's acceptance
LINE_SEARCH_HALVINGS = 8
ARMIJO = 1e-4

# --- bounds and recoveries (thesis 4.2.1, fig. 4.6) --------------------------------------------
PITCH_BOUND_DEG = 15.0  # +- about the warm start
PITCH_LIMITS_DEG = (-60.0, 80.0)  # absolute pitch limits of the inner loop
PITCH_BOUND_RAISE_DEG = 15.0  # altitude-floor recovery: raise the upper pitch bound
HYPERBOLIC_PITCH_DROP_DEG = 5.0  # hyperbolic-orbit recovery: lower the pitch guesses
DESCENDING_C3_RAISE_DEG = 5.0  # descending-branch recovery: raise the last pitch guess
C2_SHORTEN_FACTOR = 0.5  # third-event (and mass) recovery: shorter c2 (t3) guess
T3_MIN_S = 1.0  # shortest last segment
TIME_MAX_S = 600.0  # longest segment
INNER_ALTITUDE_FLOOR_FT = 100_000.0  # inner-loop minimum altitude check
MAX_RECOVERIES = 6
IPOPT_MAX_ITERATIONS = 100  # recovery attempts per guidance interval
NOMINAL_GUESS = (30.0 * C.DEG, 120.0, 5.0 * C.DEG, 155.0)  # start of the nominal solve
CONVERGED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

_WEIGHT = N_STATE - 2


class GuidanceFailed(Exception):
    """The predictor-corrector could not guide this case; `reason` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def guidance_interval(time_s: float) -> float:
    """The guidance interval dtg [s] at trajectory time t (thesis 4.2.2)."""
    return (
        GUIDANCE_INTERVAL_EARLY_S
        if time_s < INTERVAL_SWITCH_TIME_S - 1e-9
        else (GUIDANCE_INTERVAL_LATE_S)
    )


def _target_energy() -> float:
    """Specific energy [ft^2/s^2] of the targeted 50.005 x 100.005 nmi orbit."""
    a = C.RE_MEAN_FT + 0.5 * (TARGET_VALUES[0] + TARGET_VALUES[1]) * C.FT_PER_NMI
    return -C.MU_FT3_S2 / (2.0 * a)


TARGET_ENERGY = _target_energy()


@dataclass
class Evaluation:
    """One inner-loop prediction: targets g (4, TARGETS order), scaled residual r (3) and its
    Jacobian in the scaled controls (3 x 4), end state, energy after segment 2 and at the end
    [ft^2/s^2], minimum altitude [ft]."""

    g: np.ndarray
    r: np.ndarray
    jac: np.ndarray
    x_end: np.ndarray
    energy_seg2: float
    energy_end: float
    altitude_min_ft: float

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.r)) and np.all(np.isfinite(self.jac)))


class InnerLoop:
    """The guidance computer's compiled functions, nominal models baked in (thesis 4.2.1).

    predict(x, theta0, dtg, z) -> states at every RK4 node (8 x (1 + N_SEG1+N_SEG2+N_SEG3));
    evaluate(x, theta0, dtg, z) -> (TARGETS(x_end), d TARGETS[:3] / dz, x_end, energy after
    segment 2, minimum altitude). z = (c1 [rad], c2 [s], c3 [rad], t3 [s]).
    """

    def __init__(self, aero: AeroTables | None) -> None:
        self.model = flight.pitch_model(aero)
        key = self.model.key  # with sim_core's code, what determines the compiled functions
        self.predict = codegen.compiled_function("pc_predict", self._predict_fn, key)
        self.evaluate = codegen.compiled_function("pc_evaluate", self._evaluate_fn, key)
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": IPOPT_MAX_ITERATIONS,
            "ipopt.tol": 1e-8,
            "ipopt.constr_viol_tol": NEWTON_TOLERANCE,
        }
        # IPOPT on the scaled controls u = z / Z_SCALE; p = (x, theta0, dtg, u_ref)
        self.feasibility, _ = codegen.compiled_nlpsol(
            "pc_feasibility", self._feasibility_nlp, opts, key
        )
        self.optimal, _ = codegen.compiled_nlpsol(
            "pc_sequence_optimum", self._optimal_nlp, opts, key
        )

    @staticmethod
    def _nominal() -> tuple[ca.DM, ca.DM]:
        """The guidance computer's knowledge: nominal models only."""
        nominal = Case().parameters()
        return ca.DM(nominal[:N_MULT]), ca.DM(nominal[N_MULT:].tolist())

    def _graph(self) -> tuple[list[Any], list[str], list[Any], Any, Any]:
        """(args, names, RK4 nodes, state after segment 2, end state) from symbols."""
        x0 = ca.MX.sym("x", N_STATE)
        theta0 = ca.MX.sym("theta0")
        dtg = ca.MX.sym("dtg")
        z = ca.MX.sym("z", N_Z)
        nodes: list[Any] = [x0]
        x2, x3 = self._sequence(x0, theta0, dtg, z, *self._nominal(), nodes)
        return [x0, theta0, dtg, z], ["x", "theta0", "dtg", "z"], nodes, x2, x3

    def _predict_fn(self) -> ca.Function:
        args, names, nodes, _, _ = self._graph()
        return ca.Function("pc_predict", args, [ca.horzcat(*nodes)], names, ["states"])

    def _evaluate_fn(self) -> ca.Function:
        args, names, nodes, x2, x3 = self._graph()
        g = targets.TARGETS(x3)
        alt_min = ca.mmin(ca.vertcat(*[ALTITUDE(n) for n in nodes]))

        def energy(xx: Any) -> Any:
            return 0.5 * ca.dot(xx[3:6], xx[3:6]) - C.MU_FT3_S2 / ca.norm_2(xx[0:3])

        return ca.Function(
            "pc_evaluate",
            args,
            [g, ca.jacobian(g[:N_TARGETED], args[3]), x3, energy(x2), energy(x3), alt_min],
            names,
            ["g", "jac", "x_end", "energy_seg2", "energy_end", "altitude_min"],
        )

    def _residual(self) -> tuple[Any, Any, Any, Any]:
        """(u, p, scaled residual, end state) of the sequence in the scaled controls."""
        u = ca.MX.sym("u", N_Z)
        p = ca.MX.sym("p", N_STATE + 2 + N_Z)
        _, xe = self._sequence(
            p[:N_STATE], p[N_STATE], p[N_STATE + 1], u * Z_SCALE, *self._nominal(), []
        )
        res = (targets.TARGETS(xe)[:N_TARGETED] - TARGET_VALUES) / RESIDUAL_SCALE
        return u, p, res, xe

    def _feasibility_nlp(self) -> dict[str, Any]:
        u, p, res, _ = self._residual()
        return {"x": u, "p": p, "f": ca.sumsqr(u - p[N_STATE + 2 :]), "g": res}

    def _optimal_nlp(self) -> dict[str, Any]:
        u, p, res, xe = self._residual()
        return {"x": u, "p": p, "f": -xe[_WEIGHT] / W_SCALE_LB, "g": res}

    def _sequence(
        self, x: Any, theta0: Any, dtg: Any, z: Any, mult: Any, atm: Any, nodes: list[Any]
    ) -> tuple[Any, Any]:
        """(state after segment 2, end state) of the event sequence; appends every RK4 node."""

        def seg(xs: Any, pitch: Any, duration: Any, n: int) -> Any:
            def f(xx: Any) -> Any:
                return self.model.rhs(xx, pitch, mult, atmosphere_at(xx, atm))

            for _ in range(n):
                xs = rk4_step(f, xs, duration / n)
                nodes.append(xs)
            return xs

        x2 = seg(seg(x, theta0, dtg, N_SEG1), z[0], z[1], N_SEG2)
        return x2, seg(x2, z[2], z[3], N_SEG3)

    def eval(self, x: np.ndarray, theta0: float, dtg: float, z: np.ndarray) -> Evaluation:
        """Numbers of one prediction (see `Evaluation`)."""
        g, jac, xe, e2, e3, hmin = self.evaluate(x, theta0, dtg, z)
        g = np.asarray(g).ravel()
        r = (g[:N_TARGETED] - TARGET_VALUES) / RESIDUAL_SCALE
        j = np.asarray(jac) * Z_SCALE[None, :] / RESIDUAL_SCALE[:, None]
        return Evaluation(g, r, j, np.asarray(xe).ravel(), float(e2), float(e3), float(hmin))


@cache
def inner_loop(aero: AeroTables | None = None) -> InnerLoop:
    """The inner loop's compiled functions, built once per process."""
    return InnerLoop(aero)


def predict_states(
    x: np.ndarray, theta0_rad: float, dtg_s: float, z: np.ndarray, aero: AeroTables | None = None
) -> np.ndarray:
    """The inner loop's predicted trajectory (n, 8) from x: theta0 for dtg, c1 for c2, c3 for
    t3 (z = (c1 [rad], c2 [s], c3 [rad], t3 [s])), on nominal models only."""
    return np.asarray(inner_loop(aero).predict(x, theta0_rad, dtg_s, z)).T


@dataclass
class Solution:
    """One inner-loop solve: controls z, predicted end targets, MECO velocity c4 [ft/s],
    time-to-go [s] (from the current time), iterations, recoveries and how it was solved."""

    ok: bool
    z: np.ndarray
    g: np.ndarray
    c4_fps: float
    time_to_go_s: float
    iterations: int = 0
    method: str = ""
    recoveries: list[str] = field(default_factory=list)
    reason: str = ""


@dataclass
class Bounds:
    """Bounds on z = (c1 [rad], c2 [s], c3 [rad], t3 [s])."""

    lo: np.ndarray
    hi: np.ndarray

    def clip(self, z: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(z, self.lo), self.hi)


def default_bounds(z_warm: np.ndarray, dtg_s: float) -> Bounds:
    """Thesis 4.2.1: pitch +-PITCH_BOUND_DEG about the warm start, c2 from one interval to the
    time-to-go minus one interval, t3 at least T3_MIN_S."""
    lim_lo, lim_hi = (a * C.DEG for a in PITCH_LIMITS_DEG)
    b = PITCH_BOUND_DEG * C.DEG
    rest = float(z_warm[1] + z_warm[3])  # time-to-go after the current interval
    c2_lo = min(dtg_s, 0.5 * rest)  # near the end the two segments share what is left
    c2_hi = max(rest - dtg_s, c2_lo)
    lo = np.array([max(z_warm[0] - b, lim_lo), c2_lo, max(z_warm[2] - b, lim_lo), T3_MIN_S])
    hi = np.array([min(z_warm[0] + b, lim_hi), c2_hi, min(z_warm[2] + b, lim_hi), TIME_MAX_S])
    return Bounds(lo, hi)


def _newton(
    il: InnerLoop, x: np.ndarray, theta0: float, dtg: float, z0: np.ndarray, bounds: Bounds
) -> tuple[bool, np.ndarray, Evaluation, int, str]:
    """Damped Newton on the square system [r(u); n0 . (u - u0)] = 0 in u = z / Z_SCALE
    (module docstring), exact Jacobians, backtracking on |F|, projected on the bounds.
    Returns (converged, z, last evaluation, iterations, note)."""
    z = bounds.clip(z0)
    u0 = z / Z_SCALE
    ev = il.eval(x, theta0, dtg, z)
    if not ev.finite:
        return False, z, ev, 0, "nan prediction"
    n0 = np.linalg.svd(ev.jac)[2][-1]

    def fnorm(e: Evaluation, zz: np.ndarray) -> float:
        return float(np.linalg.norm(np.r_[e.r, n0 @ (zz / Z_SCALE - u0)]))

    for it in range(1, NEWTON_MAX_ITERATIONS + 1):
        if np.max(np.abs(ev.r)) < NEWTON_TOLERANCE:
            return True, z, ev, it - 1, ""
        F = np.r_[ev.r, n0 @ (z / Z_SCALE - u0)]
        J = np.vstack([ev.jac, n0])
        try:
            du = -np.linalg.solve(J, F)
        except np.linalg.LinAlgError:
            return False, z, ev, it, "singular Jacobian"
        f0 = float(np.linalg.norm(F))
        alpha = 1.0
        for _ in range(LINE_SEARCH_HALVINGS):
            z_try = bounds.clip((z / Z_SCALE + alpha * du) * Z_SCALE)
            ev_try = il.eval(x, theta0, dtg, z_try)
            if ev_try.finite and fnorm(ev_try, z_try) <= (1.0 - ARMIJO * alpha) * f0:
                break
            alpha *= 0.5
        else:
            return False, z, ev, it, "line search failed"
        z, ev = z_try, ev_try
    ok = bool(np.max(np.abs(ev.r)) < NEWTON_TOLERANCE)
    return ok, z, ev, NEWTON_MAX_ITERATIONS, "" if ok else "no convergence"


def _ipopt(
    il: InnerLoop,
    solver: ca.Function,
    x: np.ndarray,
    theta0: float,
    dtg: float,
    z0: np.ndarray,
    bounds: Bounds,
) -> tuple[bool, np.ndarray, int, str]:
    """IPOPT on the scaled controls (feasibility: closest to z0; or maximum weight)."""
    u0 = bounds.clip(z0) / Z_SCALE
    sol = solver(
        x0=u0,
        p=np.r_[x, theta0, dtg, u0],
        lbx=bounds.lo / Z_SCALE,
        ubx=bounds.hi / Z_SCALE,
        lbg=-IPOPT_TOLERANCE,
        ubg=IPOPT_TOLERANCE,
    )
    st = solver.stats()
    z = np.asarray(sol["x"]).ravel() * Z_SCALE
    return st["return_status"] in CONVERGED_STATUSES, z, int(st["iter_count"]), st["return_status"]


def _accept(ev: Evaluation) -> str:
    """'' if a converged prediction is acceptable, else why not (FPA check, bound orbit)."""
    if ev.energy_end >= 0.0:
        return "hyperbolic orbit"
    if ev.g[3] < C.TARGET_FLIGHT_PATH_I_DEG[0]:
        return f"flight path angle {ev.g[3]:.3f} deg below the eq. 4.9 range"
    return ""


def _descending(ev: Evaluation) -> bool:
    """The targets met on the descending branch: with the apsides and altitude fixed the MECO
    flight path angle is +-gamma (module docstring); negative, the vehicle climbed above the
    target altitude and dives back to it. IPOPT's feasibility fallback ignores the angle too,
    so only a guess on the other side of the fold between the branches helps."""
    return ev.energy_end < 0.0 and ev.g[3] < C.TARGET_FLIGHT_PATH_I_DEG[0]


def _toward_ascending(z: np.ndarray, bounds: Bounds) -> np.ndarray:
    """Descending-branch recovery: the last segment's pitch guess c3 raised (less dive), its
    upper bound with it."""
    z_new = z.copy()
    z_new[2] = min(z[2] + DESCENDING_C3_RAISE_DEG * C.DEG, PITCH_LIMITS_DEG[1] * C.DEG)
    bounds.hi[2] = max(
        bounds.hi[2], min(z_new[2] + PITCH_BOUND_DEG * C.DEG, PITCH_LIMITS_DEG[1] * C.DEG)
    )
    return z_new


def _guess_check(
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
    ev = il.eval(x, theta0, dtg, z)
    if not ev.finite:
        return "nan prediction: pitch guesses reset to the nominal solution's", np.array(
            [nominal_z[0], z[1], nominal_z[2], z[3]]
        )
    if ev.energy_seg2 > TARGET_ENERGY:
        z_new = z.copy()
        z_new[1] *= C2_SHORTEN_FACTOR
        return "third event not reached: shorter c2 guess", z_new
    if ev.x_end[_WEIGHT] <= C.WEIGHT_FLOOR_LB:
        z_new = z.copy()
        z_new[3] *= C2_SHORTEN_FACTOR
        return "all mass burned: shorter t3 guess", z_new
    if ev.energy_end >= 0.0:
        drop = HYPERBOLIC_PITCH_DROP_DEG * C.DEG
        return "hyperbolic orbit: lower pitch guesses", z - np.array([drop, 0.0, drop, 0.0])
    # the floor, or the start if lower (a 4-sigma low start at 95,000 ft is no descent)
    if ev.altitude_min_ft < min(INNER_ALTITUDE_FLOOR_FT, float(ALTITUDE(x))):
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
) -> Solution:
    """The inner loop of one guidance interval (thesis 4.2.1, fig. 4.6): recovery checks on
    the guess, Newton, IPOPT fallback; after a failure, bound recoveries and a retry, up to
    MAX_RECOVERIES corrections in all. Every correction is listed in `recoveries`."""
    il = inner_loop(aero)
    nominal_z = nominal_solution(aero).z
    z_guess = np.array(z_warm, dtype=float)
    bounds = default_bounds(z_guess, dtg_s)
    recoveries: list[str] = []
    iterations = 0
    reason = ""

    def keep_inside(z: np.ndarray) -> np.ndarray:
        z = np.maximum(z, np.array([-np.inf, bounds.lo[1], -np.inf, T3_MIN_S]))
        bounds.lo = np.minimum(bounds.lo, z)
        bounds.hi = np.maximum(bounds.hi, z)
        return z

    while len(recoveries) <= MAX_RECOVERIES:
        rec, z_guess = _guess_check(il, x, theta0_rad, dtg_s, z_guess, bounds, nominal_z)
        z_guess = keep_inside(z_guess)
        if rec:
            recoveries.append(rec)
            continue
        ok, z, ev, its, note = _newton(il, x, theta0_rad, dtg_s, z_guess, bounds)
        iterations += its
        if ok and not _accept(ev):
            return _solution(ev, z, dtg_s, iterations, "newton", recoveries)
        if ok and _descending(ev):
            z_guess = _toward_ascending(z_guess, bounds)
            recoveries.append(f"{_accept(ev)}: descending branch -> higher c3 guess")
            continue
        ok, z_i, its, status = _ipopt(il, il.feasibility, x, theta0_rad, dtg_s, z_guess, bounds)
        iterations += its
        ev_i = il.eval(x, theta0_rad, dtg_s, z_i)
        if ok and ev_i.finite and np.max(np.abs(ev_i.r)) < NEWTON_TOLERANCE and not _accept(ev_i):
            return _solution(ev_i, z_i, dtg_s, iterations, "ipopt", recoveries)
        if ev_i.finite:
            z, ev = z_i, ev_i
        reason = f"newton: {note or _accept(ev)}; ipopt: {status}"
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
            bounds = default_bounds(z_guess, dtg_s)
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


def _solution(
    ev: Evaluation, z: np.ndarray, dtg: float, iterations: int, method: str, recoveries: list[str]
) -> Solution:
    return Solution(
        True,
        z,
        ev.g,
        float(np.linalg.norm(ev.x_end[3:6])),
        float(dtg + z[1] + z[3]),
        iterations,
        method,
        recoveries,
    )


@cache
def nominal_solution(aero: AeroTables | None = None) -> Solution:
    """The optimum of the event sequence from the nominal initial state (thesis 4.2.1: the
    first initial guesses), maximum injected weight with the targets met; solved once."""
    il = inner_loop(aero)
    x0 = Case().initial_state()
    z0 = np.array(NOMINAL_GUESS)
    wide = Bounds(
        np.array([PITCH_LIMITS_DEG[0] * C.DEG, T3_MIN_S, PITCH_LIMITS_DEG[0] * C.DEG, T3_MIN_S]),
        np.array(
            [PITCH_LIMITS_DEG[1] * C.DEG, TIME_MAX_S, PITCH_LIMITS_DEG[1] * C.DEG, TIME_MAX_S]
        ),
    )
    ok, z, its, status = _ipopt(il, il.optimal, x0, 0.0, 0.0, z0, wide)
    ev = il.eval(x0, 0.0, 0.0, z)
    if not ok or _accept(ev):
        raise GuidanceFailed(f"nominal inner-loop optimum: {status} {_accept(ev)}")
    return _solution(ev, z, 0.0, its, "ipopt optimum", [])


@cache
def _outer_step(aero: AeroTables | None = None) -> tuple[ca.Function, ca.Function]:
    """The pitch model's guarded RK4 step and MECO location, compiled (outer loop)."""
    model = flight.pitch_model(aero)
    return model.step_c, model.meco_c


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
    states, _, end = _fly_law(x, lambda _t: pitch_rad, duration_s, v_meco_fps, p, step_s, aero)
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
) -> tuple[list[tuple[np.ndarray, float]], list[dict[str, Any]], str]:
    """The guidance loop of `fly_pc` from state x: theta [rad] is flown during the first
    interval, z_warm warm-starts its solve, c4 [ft/s] is the MECO velocity until a solution
    gives one. -> (outer-loop segments (states, pitch), guidance history, end reason)."""
    segments: list[tuple[np.ndarray, float]] = []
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
    segments: list[tuple[np.ndarray, float]],
    end: str,
    p: tuple[ca.DM, ca.DM],
    aero: AeroTables | None,
    log: list[dict[str, Any]],
    step_s: float,
    t_start: float,
) -> results.FlightResult:
    """Concatenate the outer-loop segments (each one's first state is the previous one's
    last) into a FlightResult; histories with the pitch held in each segment."""
    model = flight.pitch_model(aero)
    states, hists = [], []
    for k, (s, pitch) in enumerate(segments):
        s = s if k == 0 else s[1:]
        if len(s) == 0:
            continue
        states.append(s)
        hists.append(model.histories(s, np.array([pitch]), p))  # type: ignore[arg-type]
    raw = flight.RawFlight(np.vstack(states), end)
    hist = np.vstack(hists)
    return results.flight_result(
        method,
        raw,
        hist,
        time.perf_counter() - t_start,
        {"step_s": step_s, "guidance": log},
    )


def _fly_law(
    x: np.ndarray,
    pitch_of_t: Any,
    duration_s: float,
    v_meco_fps: float,
    p: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
) -> tuple[np.ndarray, np.ndarray, str]:
    """Outer loop over duration_s with the pitch pitch_of_t(t) held over each RK4 step at its
    mid-time; stops at MECO or any end. -> (states incl. x, pitch per state [rad], end)."""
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
