"""The predictor-corrector's inner loop, the "guidance computer" (thesis 4.2.1): prediction
of the event sequence (`sequence`) and its targeting.

NOMINAL models only (100% thrust and aero, the planet's nominal atmosphere, no wind): the
nominal case of the mission (`aim.Aim`), a run-time input of the compiled functions that the
caller never sets to the case's true conditions. One build serves every definition of the same
aero structure and target form (`Aim.round_form`).

Targeting: the flight path angle range (0.05-60 deg) is an inequality, and with the apsides
and altitude fixed the MECO flight path angle is determined (the radius fixes it on the
ascending branch): it is a check, not a fourth equation. That leaves 3 equations in 4
unknowns, the one-parameter family of solutions the thesis' NPSOL targeting chose from by
staying near its start point. We square the system the same way, explicitly: the 4th
equation keeps the solution on the hyperplane through the warm start orthogonal to the null
direction n0 of the scaled Jacobian at the warm start, n0 . (u - u0) = 0 (u: the scaled
controls z / Z_SCALE). To first order that is the minimum-norm correction of the warm start;
it makes the step unique and lets a plain damped Newton method (`damped_newton`, shared with
nn's closing re-target) with exact CasADi Jacobians converge quadratically. Line search on
the residual norm; fallback: an IPOPT feasibility solve (closest scaled controls to the warm
start meeting the targets within the bounds).

Warm starts: the first from the optimum of the event sequence from the nominal initial state
(`nominal_solution`: IPOPT, maximum injected weight, solved once per process); pitch bounds
+-PITCH_BOUND_DEG of the warm start, c2 within [one interval, time-to-go - one interval]
(`default_bounds`).
"""

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.methods.ipopt_options import ipopt_options
from sim_core.methods.pc.aim import Aim, aim_of
from sim_core.methods.pc.sequence import (
    ARMIJO,
    CONVERGED_STATUSES,
    IPOPT_MAX_ITERATIONS,
    IPOPT_TOLERANCE,
    LINE_SEARCH_HALVINGS,
    N_SEG1,
    N_SEG2,
    N_SEG3,
    N_TARGETED,
    N_Z,
    NEWTON_MAX_ITERATIONS,
    NEWTON_TOLERANCE,
    PITCH_BOUND_DEG,
    PITCH_LIMITS_DEG,
    T3_MIN_S,
    W_SCALE_LB,
    WEIGHT,
    Z_SCALE,
)
from sim_core.models import constants as C
from sim_core.models import targets
from sim_core.models.aero import AeroTables
from sim_core.models.atmosphere import profile
from sim_core.models.dynamics import ALTITUDE, N_SCALARS, N_STATE, PLANET, atmosphere_at
from sim_core.models.planet_numbers import PlanetNumbers
from sim_core.sim import flight
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import GuidanceFailed
from sim_core.sim.rk4 import rk4_step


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
    """The guidance computer's compiled functions (thesis 4.2.1), on the nominal models and
    targets of `aim`.

    predict(x, theta0, dtg, z, mult, atm) -> states at every RK4 node (8 x (1 + N_SEG1 +
    N_SEG2 + N_SEG3)); evaluate(x, theta0, dtg, z, mult, atm) -> (the four targets of
    x_end, their first three's d / dz, x_end, energy after segment 2 and at the end,
    minimum altitude). z = (c1 [rad], c2 [s], c3 [rad], t3 [s]); (mult, atm) the nominal
    case's parameters (`flight.split_parameters`).
    """

    def __init__(self, aero: AeroTables | None, aim: Aim) -> None:
        self.model = flight.pitch_model(aero)
        self.aim = aim
        self.nominal = (ca.DM(aim.scalars), ca.DM(aim.tables))
        self.values, self.scale = np.array(aim.values), np.array(aim.scale)
        self._fixed = np.r_[aim.values, aim.scale, aim.scalars, aim.tables]  # NLP params' tail
        # with sim_core's code, what determines the compiled functions
        key = self.model.key + (" round" if aim.round_form else "")
        self.predict = codegen.compiled_function("pc_predict", self._predict_fn, key)
        self.evaluate = codegen.compiled_function("pc_evaluate", self._evaluate_fn, key)
        opts = ipopt_options(IPOPT_MAX_ITERATIONS, NEWTON_TOLERANCE)
        # IPOPT on the scaled controls u = z / Z_SCALE; p = `nlp_parameters`
        self.feasibility, _ = codegen.compiled_nlpsol(
            "pc_feasibility", self._feasibility_nlp, opts, key, lambda: self._feasibility_nlp(True)
        )
        # the same residual constraints as the feasibility NLP: its Jacobian's library
        self.optimal, _ = codegen.compiled_nlpsol(
            "pc_sequence_optimum",
            self._optimal_nlp,
            opts,
            key,
            lambda: self._optimal_nlp(True),
            jac_g_of="pc_feasibility",
        )
        self._last: tuple[bytes, Evaluation] | None = None  # eval's last (inputs, prediction)

    def _aimed(self, x: Any, mult: Any) -> Any:
        """The four targets of a state on the nominal planet, in the aim's form."""
        aim = targets.ROUND_TARGETS if self.aim.round_form else targets.PLANET_TARGETS
        return aim(x, mult[PLANET])

    def _graph(self) -> tuple[list[Any], list[str], list[Any], Any, Any]:
        """(args, names, RK4 nodes, state after segment 2, end state) from symbols."""
        x0 = ca.MX.sym("x", N_STATE)
        theta0 = ca.MX.sym("theta0")
        dtg = ca.MX.sym("dtg")
        z = ca.MX.sym("z", N_Z)
        mult = ca.MX.sym("mult", N_SCALARS)
        atm = ca.MX.sym("atm", profile.N_PARAMETERS)
        nodes: list[Any] = [x0]
        x2, x3 = self._sequence(x0, theta0, dtg, z, mult, atm, nodes)
        args = [x0, theta0, dtg, z, mult, atm]
        return args, ["x", "theta0", "dtg", "z", "mult", "atm"], nodes, x2, x3

    def _predict_fn(self) -> ca.Function:
        args, names, nodes, _, _ = self._graph()
        return ca.Function("pc_predict", args, [ca.horzcat(*nodes)], names, ["states"])

    def _evaluate_fn(self) -> ca.Function:
        args, names, nodes, x2, x3 = self._graph()
        mult = args[4]
        g = self._aimed(x3, mult)
        alt_min = ca.mmin(ca.vertcat(*[ALTITUDE(n) for n in nodes]))
        mu = PlanetNumbers.symbolic(mult[PLANET]).mu_ft3_s2

        def energy(xx: Any) -> Any:
            return 0.5 * ca.dot(xx[3:6], xx[3:6]) - mu / ca.norm_2(xx[0:3])

        return ca.Function(
            "pc_evaluate",
            args,
            [g, ca.jacobian(g[:N_TARGETED], args[3]), x3, energy(x2), energy(x3), alt_min],
            names,
            ["g", "jac", "x_end", "energy_seg2", "energy_end", "altitude_min"],
        )

    def _residual(self, step_function: bool = False) -> tuple[Any, Any, Any, Any]:
        """(u, p, scaled residual, end state) of the sequence in the scaled controls."""
        u = ca.MX.sym("u", N_Z)
        p = ca.MX.sym("p", N_P)
        x0, theta0, dtg = p[:N_STATE], p[N_STATE], p[N_STATE + 1]
        values, scale = p[_VALUES], p[_SCALE]
        mult, atm = p[_MULT], p[_MULT.stop :]
        _, xe = self._sequence(x0, theta0, dtg, u * Z_SCALE, mult, atm, [], step_function)
        res = (self._aimed(xe, mult)[:N_TARGETED] - values) / scale
        return u, p, res, xe

    def nlp_parameters(
        self, x: np.ndarray, theta0: float, dtg: float, u_ref: np.ndarray
    ) -> np.ndarray:
        """The NLPs' parameters: (x, theta0, dtg, u_ref, target values, scales, mult, atm)."""
        return np.concatenate([x, (theta0, dtg), u_ref, self._fixed])

    def _feasibility_nlp(self, step_function: bool = False) -> dict[str, Any]:
        u, p, res, _ = self._residual(step_function)
        return {"x": u, "p": p, "f": ca.sumsqr(u - p[_U_REF]), "g": res}

    def _optimal_nlp(self, step_function: bool = False) -> dict[str, Any]:
        u, p, res, xe = self._residual(step_function)
        return {"x": u, "p": p, "f": -xe[WEIGHT] / W_SCALE_LB, "g": res}

    def _sequence(
        self,
        x: Any,
        theta0: Any,
        dtg: Any,
        z: Any,
        mult: Any,
        atm: Any,
        nodes: list[Any],
        step_function: bool = False,
    ) -> tuple[Any, Any]:
        """(state after segment 2, end state) of the event sequence; appends every RK4 node.
        `step_function`: through the RK4 step function (`FlightModel.rk4`), whose second
        derivatives are small C (the NLPs' Hessians), else the steps written out."""

        def seg(xs: Any, pitch: Any, duration: Any, n: int) -> Any:
            def f(xx: Any) -> Any:
                return self.model.rhs(xx, pitch, mult, atmosphere_at(xx, atm, mult))

            for _ in range(n):
                if step_function:
                    xs = self.model.rk4(xs, pitch, duration / n, mult, atm)
                else:
                    xs = rk4_step(f, xs, duration / n)
                nodes.append(xs)
            return xs

        x2 = seg(seg(x, theta0, dtg, N_SEG1), z[0], z[1], N_SEG2)
        return x2, seg(x2, z[2], z[3], N_SEG3)

    def eval(self, x: np.ndarray, theta0: float, dtg: float, z: np.ndarray) -> Evaluation:
        """Numbers of one prediction (see `Evaluation`). The last one is kept: the guess
        check and Newton's first iterate predict from the same point every interval (a
        third of pc's evaluations)."""
        key = np.r_[x, theta0, dtg, z].tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        g, jac, xe, e2, e3, hmin = self.evaluate(x, theta0, dtg, z, *self.nominal)
        g = np.asarray(g).ravel()
        r = (g[:N_TARGETED] - self.values) / self.scale
        j = np.asarray(jac) * Z_SCALE[None, :] / self.scale[:, None]
        xe = np.asarray(xe).ravel()
        for a in (g, r, j, xe):
            a.setflags(write=False)  # shared by the callers of a repeated prediction
        ev = Evaluation(g, r, j, xe, float(e2), float(e3), float(hmin))
        self._last = (key, ev)
        return ev


# the NLPs' parameter layout (`InnerLoop.nlp_parameters`)
_U_REF = slice(N_STATE + 2, N_STATE + 2 + N_Z)
_VALUES = slice(_U_REF.stop, _U_REF.stop + N_TARGETED)
_SCALE = slice(_VALUES.stop, _VALUES.stop + N_TARGETED)
_MULT = slice(_SCALE.stop, _SCALE.stop + N_SCALARS)
N_P = _MULT.stop + profile.N_PARAMETERS


def inner_loop(aero: AeroTables | None = None, aim: Aim | None = None) -> InnerLoop:
    """The inner loop on `aim` (default: the thesis'), built once per process."""
    return _inner_loop(aero, aim or aim_of(Case(), aero))


@cache
def _inner_loop(aero: AeroTables | None, aim: Aim) -> InnerLoop:
    return InnerLoop(aero, aim)


def predict_states(
    x: np.ndarray,
    theta0_rad: float,
    dtg_s: float,
    z: np.ndarray,
    aero: AeroTables | None = None,
    aim: Aim | None = None,
) -> np.ndarray:
    """The inner loop's predicted trajectory (n, 8) from x: theta0 for dtg, c1 for c2, c3 for
    t3 (z = (c1 [rad], c2 [s], c3 [rad], t3 [s])), on nominal models only."""
    il = inner_loop(aero, aim)
    return np.asarray(il.predict(x, theta0_rad, dtg_s, z, *il.nominal)).T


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


def solution(
    ev: Evaluation, z: np.ndarray, dtg_s: float, iterations: int, method: str, recoveries: list[str]
) -> Solution:
    """The Solution of a converged, acceptable prediction `ev` of controls z."""
    return Solution(
        True,
        z,
        ev.g,
        float(np.linalg.norm(ev.x_end[3:6])),
        float(dtg_s + z[1] + z[3]),
        iterations,
        method,
        recoveries,
    )


@dataclass
class Bounds:
    """Bounds on z = (c1 [rad], c2 [s], c3 [rad], t3 [s])."""

    lo: np.ndarray
    hi: np.ndarray

    def clip(self, z: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(z, self.lo), self.hi)


def default_bounds(z_warm: np.ndarray, dtg_s: float, time_max_s: float) -> Bounds:
    """Thesis 4.2.1: pitch +-PITCH_BOUND_DEG about the warm start, c2 from one interval to the
    time-to-go minus one interval, t3 at least T3_MIN_S, each time at most time_max_s."""
    lim_lo, lim_hi = (a * C.DEG for a in PITCH_LIMITS_DEG)
    b = PITCH_BOUND_DEG * C.DEG
    rest = float(z_warm[1] + z_warm[3])  # time-to-go after the current interval
    c2_lo = min(dtg_s, 0.5 * rest)  # near the end the two segments share what is left
    c2_hi = max(rest - dtg_s, c2_lo)
    lo = np.array([max(z_warm[0] - b, lim_lo), c2_lo, max(z_warm[2] - b, lim_lo), T3_MIN_S])
    hi = np.array([min(z_warm[0] + b, lim_hi), c2_hi, min(z_warm[2] + b, lim_hi), time_max_s])
    return Bounds(lo, hi)


class NewtonResult(NamedTuple):
    """A damped Newton solve: converged, the last iterate (the caller's variables, e.g. z =
    (c1 [rad], c2 [s], c3 [rad], t3 [s])), its prediction, iterations, why not converged."""

    converged: bool
    z: np.ndarray
    evaluation: Evaluation
    iterations: int
    note: str


# v -> (its prediction, F(v), dF/dv): the system, its first n_targeted rows the targets
NewtonSystem = Callable[[np.ndarray], tuple[Evaluation, np.ndarray, np.ndarray]]
# (v, Newton step, step length) -> the trial point (projected on the caller's bounds)
NewtonTrial = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


def damped_newton(
    system: NewtonSystem, trial: NewtonTrial, v: np.ndarray, n_targeted: int
) -> NewtonResult:
    """Damped Newton on F(v) = 0 from v: the step halved (LINE_SEARCH_HALVINGS at most) until
    |F| falls by the Armijo factor; converged when the first n_targeted rows of F (the
    targets) are all below NEWTON_TOLERANCE, within NEWTON_MAX_ITERATIONS."""
    ev, F, J = system(v)
    if not ev.finite:
        return NewtonResult(False, v, ev, 0, "nan prediction")
    for it in range(1, NEWTON_MAX_ITERATIONS + 1):
        if np.max(np.abs(F[:n_targeted])) < NEWTON_TOLERANCE:
            return NewtonResult(True, v, ev, it - 1, "")
        try:
            dv = -np.linalg.solve(J, F)
        except np.linalg.LinAlgError:
            return NewtonResult(False, v, ev, it, "singular Jacobian")
        f0 = float(np.linalg.norm(F))
        alpha = 1.0
        for _ in range(LINE_SEARCH_HALVINGS):
            v_try = trial(v, dv, alpha)
            ev_try, F_try, J_try = system(v_try)
            if ev_try.finite and np.linalg.norm(F_try) <= (1.0 - ARMIJO * alpha) * f0:
                break
            alpha *= 0.5
        else:
            return NewtonResult(False, v, ev, it, "line search failed")
        v, ev, F, J = v_try, ev_try, F_try, J_try
    ok = bool(np.max(np.abs(F[:n_targeted])) < NEWTON_TOLERANCE)
    return NewtonResult(ok, v, ev, NEWTON_MAX_ITERATIONS, "" if ok else "no convergence")


def newton(
    il: InnerLoop, x: np.ndarray, theta0: float, dtg: float, z0: np.ndarray, bounds: Bounds
) -> NewtonResult:
    """Damped Newton on the square system [r(u); n0 . (u - u0)] = 0 in u = z / Z_SCALE
    (module docstring), exact Jacobians, backtracking on |F|, projected on the bounds."""
    z = bounds.clip(z0)
    u0 = z / Z_SCALE
    ev = il.eval(x, theta0, dtg, z)
    if not ev.finite:
        return NewtonResult(False, z, ev, 0, "nan prediction")
    n0 = np.linalg.svd(ev.jac)[2][-1]

    def system(zz: np.ndarray) -> tuple[Evaluation, np.ndarray, np.ndarray]:
        e = ev if zz is z else il.eval(x, theta0, dtg, zz)
        return e, np.r_[e.r, n0 @ (zz / Z_SCALE - u0)], np.vstack([e.jac, n0])

    def trial(zz: np.ndarray, du: np.ndarray, alpha: float) -> np.ndarray:
        return bounds.clip((zz / Z_SCALE + alpha * du) * Z_SCALE)

    return damped_newton(system, trial, z, N_TARGETED)


class IpoptResult(NamedTuple):
    """An IPOPT solve of the inner loop: converged, z = (c1 [rad], c2 [s], c3 [rad], t3 [s]),
    iterations, IPOPT's return status."""

    converged: bool
    z: np.ndarray
    iterations: int
    status: str


def ipopt(
    il: InnerLoop,
    solver: ca.Function,
    x: np.ndarray,
    theta0: float,
    dtg: float,
    z0: np.ndarray,
    bounds: Bounds,
) -> IpoptResult:
    """IPOPT on the scaled controls (feasibility: closest to z0; or maximum weight), `solver`
    one of il's NLPs."""
    u0 = bounds.clip(z0) / Z_SCALE
    sol = solver(
        x0=u0,
        p=il.nlp_parameters(x, theta0, dtg, u0),
        lbx=bounds.lo / Z_SCALE,
        ubx=bounds.hi / Z_SCALE,
        lbg=-IPOPT_TOLERANCE,
        ubg=IPOPT_TOLERANCE,
    )
    st = solver.stats()
    z = np.asarray(sol["x"]).ravel() * Z_SCALE
    status = st["return_status"]
    return IpoptResult(status in CONVERGED_STATUSES, z, int(st["iter_count"]), status)


def rejection(ev: Evaluation, aim: Aim) -> str:
    """'' if a converged prediction is acceptable, else why not (FPA check, bound orbit)."""
    if ev.energy_end >= 0.0:
        return "hyperbolic orbit"
    if ev.g[3] < aim.flight_path_min_deg:
        return f"flight path angle {ev.g[3]:.3f} deg below the eq. 4.9 range"
    return ""


def wide_bounds(time_max_s: float) -> Bounds:
    """The absolute limits of z: PITCH_LIMITS_DEG on both pitches, T3_MIN_S..time_max_s on both
    times (the nominal optimum's and a re-plan's search space)."""
    lo, hi = (a * C.DEG for a in PITCH_LIMITS_DEG)
    return Bounds(
        np.array([lo, T3_MIN_S, lo, T3_MIN_S]), np.array([hi, time_max_s, hi, time_max_s])
    )


def nominal_solution(aero: AeroTables | None = None, aim: Aim | None = None) -> Solution:
    """The optimum of the event sequence from the nominal initial state (thesis 4.2.1: the
    first initial guesses), maximum injected weight with the targets met; solved once."""
    return _nominal_solution(aero, aim or aim_of(Case(), aero))


@cache
def _nominal_solution(aero: AeroTables | None, aim: Aim) -> Solution:
    il = inner_loop(aero, aim)
    x0 = np.array(aim.start)
    bounds = wide_bounds(aim.time_max_s)
    opt = ipopt(il, il.optimal, x0, 0.0, 0.0, np.array(aim.nominal_guess), bounds)
    ev = il.eval(x0, 0.0, 0.0, opt.z)
    if not opt.converged or rejection(ev, aim):
        raise GuidanceFailed(f"nominal inner-loop optimum: {opt.status} {rejection(ev, aim)}")
    return solution(ev, opt.z, 0.0, opt.iterations, "ipopt optimum", [])
