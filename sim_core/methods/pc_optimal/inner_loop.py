"""pc-optimal's inner loop (not in the thesis): the guidance computer of pc (`pc.inner_loop`:
the nominal models and targets of the mission's `pc.aim.Aim`, run-time inputs of the compiled
functions) maximizing the injected weight over a piecewise-linear pitch law instead of
targeting pc's three-segment sequence.

The inner problem: after the current interval, pitch linear in time between OPT_N_NODES
equally spaced nodes [rad] over the remaining burn time T [s] (a variable; MECO velocity =
|v(T)| a result), maximum injected weight [lb] subject to the eq. 4.9 ranges shrunk by
OPT_RANGE_MARGIN of their half-widths (room for the outer loop's departures from the nominal
models).

Solving it (README, "pc-optimal"): IPOPT with exact Hessian (`OptimalInnerLoop.solve`)
every reoptimize_every-th interval; between, the previous optimum shifted by one interval is
corrected by Newton steps on the KKT system of its active constraints with the Lagrangian
Hessian of the last IPOPT optimum (`OptimalInnerLoop.retarget`: a few constraint Jacobians,
no Hessian), which meets the active ranges again and keeps the law stationary to first order.
IPOPT takes over whenever those steps fail (active set changed, step too long, no
convergence).

Guess check: with the apsides and the altitude inside their ranges, the MECO flight path angle
is fixed up to its sign, so the feasible set has an ascending branch (MECO before apogee, eq.
4.9's flight path angle range) and a descending one, which no continuous path inside the
other ranges connects. A guess predicting MECO on the descending side (e.g. the nominal law
from a high, shallow start) leads IPOPT's restoration phase to the point of local
infeasibility there ("Infeasible_Problem_Detected"); such a guess is first biased up in pitch
until it predicts the ascending side (`ascending_guess`).
"""

from functools import cache, cached_property
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.methods.ipopt_options import ipopt_options
from sim_core.methods.pc.aim import LAW_NODES, Aim, aim_of
from sim_core.methods.pc.homotopy import homotopy
from sim_core.methods.pc.sequence import (
    CONVERGED_STATUSES,
    N_SEG1,
    PITCH_LIMITS_DEG,
    PITCH_SCALE_RAD,
    W_SCALE_LB,
    WEIGHT,
)
from sim_core.models import constants as C
from sim_core.models import targets
from sim_core.models.aero import AeroTables
from sim_core.models.atmosphere import profile
from sim_core.models.dynamics import N_SCALARS, N_STATE, PLANET, atmosphere_at
from sim_core.sim import flight
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import GuidanceFailed
from sim_core.sim.rk4 import STAGE_TIMES, rk4_staged

OPT_N_NODES = LAW_NODES
OPT_N_STEPS = 40  # RK4 steps of T / OPT_N_STEPS, a multiple of OPT_N_NODES - 1
# fraction of each eq. 4.9 half-width kept free (perigee, apogee, altitude, FPA): the apsides
# miss by ~0.005 nmi at MECO from inner/outer discretization differences, the altitude by < 1 ft
OPT_RANGE_MARGIN = np.array([0.9, 0.9, 0.05, 0.0])
OPT_G_SCALE = np.array([1.0, 1.0, 1000.0, 1.0])  # nmi, nmi, kft, deg
# ... in the round form (`Aim.round_form`) the second target, (a e / 100 ft)^2, is scaled by
# the width of its range instead: its multiplier then compares with the others' in the
# active-set test of `retarget` (unscaled, a few hundred units wide, it was 1e-3 of the mean
# altitude's and read as inactive, and every Newton step was too long)
OPT_PITCH_BOUND_DEG = 15.0  # +- about the warm start
OPT_T_MIN_S = 1.0  # shortest burn of the law (the longest: the aim's time_max_s)
OPT_IPOPT_MAX_ITERATIONS = 200
OPT_WARM_OPTIONS: dict[str, object] = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    "ipopt.mu_init": 1e-5,
}
# --- Newton re-targeting (README, "pc-optimal") ----------------------------------------------
OPT_NEWTON_MAX_ITERATIONS = 4
OPT_NEWTON_TOLERANCE = 1e-4  # active-constraint residual, scaled (1e-4 nmi: 1/45 of the margin)
OPT_NEWTON_MAX_STEP = 0.5  # scaled: 5 deg of pitch, 50 s of T; longer -> IPOPT
# active constraint: |lam_g| above this fraction of the largest (IPOPT leaves ~1e-8 on the
# inactive flight path angle range, ~1e-3 on the active ones)
OPT_ACTIVE_MULTIPLIER_RATIO = 1e-3
# --- guess check (module docstring) -------------------------------------------------------------
OPT_GUESS_FPA_DEG = 0.5  # a descending guess is biased up until it predicts this MECO FPA
OPT_GUESS_BIAS_DEG = (1.0, 2.0, 4.0, 8.0, 16.0)  # tried in turn (the last one if none does)

_FPA = 3


def _stage_weights(n_steps: int, n_nodes: int) -> np.ndarray:
    """Weights (n_steps, 4 stages, n_nodes) of the node values in the pitch at each RK4 stage
    of a piecewise-linear law over [0, T] sampled at RK4 steps of T / n_steps."""
    w = np.zeros((n_steps, len(STAGE_TIMES), n_nodes))
    for j in range(n_steps):
        for k, c in enumerate(STAGE_TIMES):
            s = (j + c) / n_steps * (n_nodes - 1)
            i = min(int(s), n_nodes - 2)
            w[j, k, i] = i + 1 - s
            w[j, k, i + 1] = s - i
    return w


def law_pitch(nodes_rad: np.ndarray, T_s: float, tau_s: float) -> float:
    """Pitch [rad] of the piecewise-linear law at tau [s] after its start (held beyond T)."""
    grid = np.linspace(0.0, T_s, len(nodes_rad))
    return float(np.interp(tau_s, grid, nodes_rad))


def shift_law(u: np.ndarray, dt_s: float) -> np.ndarray:
    """The law (nodes [rad], T [s]) restarted dt later: re-sampled on the shorter span."""
    nodes, T = u[:-1], float(u[-1])
    T_new = max(T - dt_s, OPT_T_MIN_S)
    tau = dt_s + np.linspace(0.0, T_new, len(nodes))
    return np.r_[[law_pitch(nodes, T, t) for t in tau], T_new]


class LawSolve(NamedTuple):
    """One solve of the inner problem: converged, the law (nodes [rad], T [s]), the predicted
    end state (N_STATE: position [ft], velocity [ft/s], weight [lb], time [s]), iterations, the
    IPOPT status or Newton's note."""

    converged: bool
    law: np.ndarray
    end_state: np.ndarray
    iterations: int
    status: str


class OptimalInnerLoop:
    """Inner loop of pc-optimal on the nominal models and targets of `aim`: variables (node
    pitches [rad] / PITCH_SCALE_RAD, T / T_SCALE_S), parameters (`parameters`: x, pitch at
    the start and end of the current interval [rad], dtg [s], warm start u_ref, the nominal
    case's parameters), IPOPT with exact Hessian; Newton re-targeting between optima
    (`retarget`)."""

    T_SCALE_S = 100.0

    def __init__(self, aero: AeroTables | None, aim: Aim) -> None:
        self.model = flight.pitch_model(aero)
        self.aim = aim
        # with sim_core's code, what determines the compiled functions
        key = self.model.key + (" round" if aim.round_form else "")
        self.end = codegen.compiled_function("pco_end", self._end_fn, key)
        lo = np.array(aim.lower)
        hi = np.array(aim.upper)
        half = 0.5 * (hi - lo)
        self.g_scale = OPT_G_SCALE.copy()
        if aim.round_form:
            self.g_scale[1] = hi[1] - lo[1]
        self.lbg = (lo + OPT_RANGE_MARGIN * half) / self.g_scale
        self.ubg = (hi - OPT_RANGE_MARGIN * half) / self.g_scale
        self._fixed = np.r_[self.g_scale, aim.scalars, aim.tables]  # `parameters`' tail
        opts = ipopt_options(
            OPT_IPOPT_MAX_ITERATIONS,
            1e-6,
            acceptable_iter=4,
            acceptable_tol=1e-3,
            acceptable_obj_change_tol=1e-7,
        )
        self.solver, _ = codegen.compiled_nlpsol(
            "pco_optimum", self._nlp, opts, key, self._hess_nlp
        )
        # warm-started variant: the previous interval's multipliers (primal-dual warm start)
        self.warm_solver, _ = codegen.compiled_nlpsol(
            "pco_optimum", self._nlp, opts | OPT_WARM_OPTIONS, key, self._hess_nlp
        )
        # the solver's compiled derivatives, for the Newton re-targeting
        self.jac_g = self.solver.get_function("nlp_jac_g")  # (u, p) -> (g, dg/du)
        self.grad_f = self.solver.get_function("nlp_grad_f")  # (u, p) -> (f, df/du)
        self.hess_l = self.solver.get_function("nlp_hess_l")  # (u, p, lam_f, lam_g) -> triu
        self.lam_g: np.ndarray | None = None  # multipliers of the last optimum (or Newton)
        self.hessian: np.ndarray | None = None  # Lagrangian Hessian at the last IPOPT optimum

    @cached_property
    def _graph(self) -> tuple[Any, Any, Any, Any]:
        """(u, p, end state, TARGETS of it) as MX, the RK4 steps written out (built only when
        a library is missing)."""
        return self._build_graph(step_function=False)

    @cached_property
    def _step_graph(self) -> tuple[Any, Any, Any, Any]:
        """The same through the staged RK4 step function (`FlightModel.rk4_staged`), for the
        Lagrangian Hessian (small C)."""
        return self._build_graph(step_function=True)

    def _build_graph(self, step_function: bool) -> tuple[Any, Any, Any, Any]:
        n_u = OPT_N_NODES + 1
        u = ca.MX.sym("u", n_u)
        p = ca.MX.sym("p", _N_FIXED + N_SCALARS + profile.N_PARAMETERS)
        x0, pa, pb, dtg = p[:N_STATE], p[N_STATE], p[N_STATE + 1], p[N_STATE + 2]
        mult = p[_N_FIXED : _N_FIXED + N_SCALARS]
        atm = p[_N_FIXED + N_SCALARS :]
        nodes = u[:OPT_N_NODES] * PITCH_SCALE_RAD
        T = u[OPT_N_NODES] * self.T_SCALE_S

        def step(xx: Any, h: Any, pitches: list[Any]) -> Any:
            if step_function:
                return self.model.rk4_staged(xx, ca.horzcat(*pitches), h, mult, atm)

            def f(xs: Any, stage: int) -> Any:
                return self.model.rhs(xs, pitches[stage], mult, atmosphere_at(xs, atm, mult))

            return rk4_staged(f, xx, h)

        x = x0
        for j in range(N_SEG1):
            x = step(x, dtg / N_SEG1, [pa + (pb - pa) * (j + c) / N_SEG1 for c in STAGE_TIMES])
        w = _stage_weights(OPT_N_STEPS, OPT_N_NODES)
        for j in range(OPT_N_STEPS):
            stages = [ca.dot(ca.DM(w[j, k]), nodes) for k in range(len(STAGE_TIMES))]
            x = step(x, T / OPT_N_STEPS, stages)
        aim = targets.ROUND_TARGETS if self.aim.round_form else targets.PLANET_TARGETS
        return u, p, x, aim(x, mult[PLANET])

    def _end_fn(self) -> ca.Function:
        u, p, x, g = self._graph
        return ca.Function("pco_end", [u, p], [x, g])

    def _nlp(self, step_function: bool = False) -> dict[str, Any]:
        u, p, x, g = self._step_graph if step_function else self._graph
        g_scale = p[_G_SCALE] if self.aim.round_form else OPT_G_SCALE
        return {"x": u, "p": p, "f": -x[WEIGHT] / W_SCALE_LB, "g": g / g_scale}

    def _hess_nlp(self) -> dict[str, Any]:
        return self._nlp(step_function=True)

    def parameters(
        self, x: np.ndarray, pa: float, pb: float, dtg: float, u_ref: np.ndarray
    ) -> np.ndarray:
        """The NLP's parameters (class docstring; the g scale's slots are read in the round
        form only)."""
        return np.concatenate([x, (pa, pb, dtg), u_ref, self._fixed])

    def scaled(self, law: np.ndarray) -> np.ndarray:
        """The NLP variables u of a law (nodes [rad], T [s])."""
        return np.r_[law[:-1] / PITCH_SCALE_RAD, law[-1] / self.T_SCALE_S]

    def law(self, u: np.ndarray) -> np.ndarray:
        """The law (nodes [rad], T [s]) of NLP variables u."""
        return np.r_[u[:-1] * PITCH_SCALE_RAD, u[-1] * self.T_SCALE_S]

    def _bounds(self, law: np.ndarray, wide: bool) -> tuple[np.ndarray, np.ndarray]:
        b = (PITCH_LIMITS_DEG[1] - PITCH_LIMITS_DEG[0] if wide else OPT_PITCH_BOUND_DEG) * C.DEG
        lim = np.array(PITCH_LIMITS_DEG) * C.DEG
        lo = np.r_[np.maximum(law[:-1] - b, lim[0]) / PITCH_SCALE_RAD, OPT_T_MIN_S / self.T_SCALE_S]
        hi = np.r_[
            np.minimum(law[:-1] + b, lim[1]) / PITCH_SCALE_RAD, self.aim.time_max_s / self.T_SCALE_S
        ]
        return lo, hi

    def predict(
        self, x: np.ndarray, pa: float, pb: float, dtg: float, law: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(end state, TARGETS of it) of a law from x (nominal models)."""
        u = self.scaled(law)
        xe, g = self.end(u, self.parameters(x, pa, pb, dtg, u))
        return np.asarray(xe).ravel(), np.asarray(g).ravel()

    def solve(
        self,
        x: np.ndarray,
        pa: float,
        pb: float,
        dtg: float,
        law: np.ndarray,
        wide: bool = False,
        warm: bool = False,
    ) -> LawSolve:
        """IPOPT -> LawSolve (law: nodes [rad], T [s]); `warm`:
        start from the last multipliers too. A converged solve stores its multipliers and the
        Lagrangian Hessian there for `retarget`."""
        lo, hi = self._bounds(law, wide)
        u0 = np.minimum(np.maximum(self.scaled(law), lo), hi)
        pp = self.parameters(x, pa, pb, dtg, u0)
        solver = self.solver
        kw: dict[str, Any] = {}
        if warm and self.lam_g is not None:
            solver = self.warm_solver
            kw = {"lam_x0": np.zeros(len(u0)), "lam_g0": self.lam_g}
        sol = solver(x0=u0, p=pp, lbx=lo, ubx=hi, lbg=self.lbg, ubg=self.ubg, **kw)
        st = solver.stats()
        uu = np.asarray(sol["x"]).ravel()
        xe = np.asarray(self.end(uu, pp)[0]).ravel()
        ok = st["return_status"] in CONVERGED_STATUSES and bool(np.all(np.isfinite(xe)))
        if ok:
            self.lam_g = np.asarray(sol["lam_g"]).ravel()
            self.refresh_hessian(x, pa, pb, dtg, self.law(uu))
        return LawSolve(ok, self.law(uu), xe, int(st["iter_count"]), str(st["return_status"]))

    def refresh_hessian(
        self, x: np.ndarray, pa: float, pb: float, dtg: float, law: np.ndarray
    ) -> None:
        """The Lagrangian Hessian (dense, symmetric) at `law` with the current multipliers."""
        assert self.lam_g is not None
        u = self.scaled(law)
        h = np.asarray(self.hess_l(u, self.parameters(x, pa, pb, dtg, u), 1.0, self.lam_g))
        self.hessian = h + h.T - np.diag(np.diag(h))

    def retarget(
        self, x: np.ndarray, pa: float, pb: float, dtg: float, law: np.ndarray
    ) -> LawSolve:
        """Newton on the KKT system of the last optimum's active constraints, with its
        Lagrangian Hessian: min 1/2 du' H du + grad_f' du s.t. J_A du = bound_A - g_A, from
        `law` -> LawSolve (status: "newton", or why not converged). Fails (for IPOPT to take
        over) when the active set changes, a step is longer than OPT_NEWTON_MAX_STEP or a
        bound is crossed."""
        if self.lam_g is None or self.hessian is None:
            return LawSolve(False, law, np.full(N_STATE, np.nan), 0, "no optimum to re-target from")
        lam = self.lam_g
        active = np.abs(lam) > OPT_ACTIVE_MULTIPLIER_RATIO * np.max(np.abs(lam))
        upper = lam > 0.0  # CasADi: lam_g > 0 on an upper bound, < 0 on a lower one
        bound = np.where(upper, self.ubg, self.lbg)[active]
        lo, hi = self._bounds(law, False)
        u = self.scaled(law)
        pp = self.parameters(x, pa, pb, dtg, u)
        n_u, n_a = len(u), int(active.sum())
        kkt = np.zeros((n_u + n_a, n_u + n_a))
        kkt[:n_u, :n_u] = self.hessian
        grad = np.asarray(self.grad_f(u, pp)[1]).ravel()  # weight: (nearly) linear in T
        for it in range(1, OPT_NEWTON_MAX_ITERATIONS + 1):
            g, jac = (np.asarray(a) for a in self.jac_g(u, pp))
            g = g.ravel()
            ja = jac[active]
            kkt[:n_u, n_u:] = ja.T
            kkt[n_u:, :n_u] = ja
            step = np.linalg.solve(kkt, np.r_[-grad, bound - g[active]])
            du, lam_a = step[:n_u], step[n_u:]
            if not np.all(np.isfinite(step)) or np.max(np.abs(du)) > OPT_NEWTON_MAX_STEP:
                return LawSolve(False, law, np.full(N_STATE, np.nan), it, "newton step too long")
            if np.any(np.where(upper[active], lam_a < 0.0, lam_a > 0.0)):
                return LawSolve(False, law, np.full(N_STATE, np.nan), it, "active set changed")
            u = u + du
            if np.any(u < lo) or np.any(u > hi):
                return LawSolve(
                    False, law, np.full(N_STATE, np.nan), it, "pitch or time bound reached"
                )
            xe, g_new = (np.asarray(a).ravel() for a in self.end(u, pp))
            g_new = g_new / self.g_scale
            resid = np.max(np.abs(g_new[active] - bound)) if n_a else 0.0
            inside = np.all(g_new >= self.lbg - OPT_NEWTON_TOLERANCE) and np.all(
                g_new <= self.ubg + OPT_NEWTON_TOLERANCE
            )
            if not np.all(np.isfinite(xe)):
                return LawSolve(False, law, xe, it, "nan prediction")
            if resid < OPT_NEWTON_TOLERANCE and inside:
                self.lam_g = np.zeros_like(lam)
                self.lam_g[active] = lam_a
                return LawSolve(True, self.law(u), xe, it, "newton")
            if not inside and resid < OPT_NEWTON_TOLERANCE:
                return LawSolve(False, law, xe, it, "an inactive range was crossed")
        return LawSolve(False, law, np.full(N_STATE, np.nan), it, "newton: no convergence")


# the NLP's parameter layout before the nominal case's (`OptimalInnerLoop.parameters`)
_G_SCALE = slice(N_STATE + 3 + OPT_N_NODES + 1, N_STATE + 3 + OPT_N_NODES + 1 + len(OPT_G_SCALE))
_N_FIXED = _G_SCALE.stop


def optimal_inner_loop(aero: AeroTables | None = None, aim: Aim | None = None) -> OptimalInnerLoop:
    """pc-optimal's inner loop on `aim` (default: the thesis'), built once per process."""
    return _optimal_inner_loop(aero, aim or aim_of(Case(), aero))


@cache
def _optimal_inner_loop(aero: AeroTables | None, aim: Aim) -> OptimalInnerLoop:
    return OptimalInnerLoop(aero, aim)


def ascending_guess(
    il: OptimalInnerLoop, x: np.ndarray, pa: float, pb: float, dtg: float, law: np.ndarray
) -> tuple[np.ndarray, str]:
    """Guess check (module docstring): a law predicting MECO below the flight path
    angle range (the descending branch) is biased up in pitch (all nodes, OPT_GUESS_BIAS_DEG in
    turn) until it predicts OPT_GUESS_FPA_DEG. -> (law, recovery note or '')."""
    fpa = il.predict(x, pa, pb, dtg, law)[1][_FPA]
    if not (np.isfinite(fpa) and fpa < il.aim.flight_path_min_deg):
        return law, ""

    for bias_deg in OPT_GUESS_BIAS_DEG:
        biased = np.r_[law[:-1] + bias_deg * C.DEG, law[-1]]
        if il.predict(x, pa, pb, dtg, biased)[1][_FPA] >= OPT_GUESS_FPA_DEG:
            break
    return biased, (
        f"guess predicted MECO FPA {fpa:.3f} deg (descending branch): pitch "
        f"biased up {bias_deg:.0f} deg"
    )


def optimize_interval(
    il: OptimalInnerLoop,
    x: np.ndarray,
    pa: float,
    pb: float,
    dtg: float,
    law: np.ndarray,
    warm: bool,
    reference: np.ndarray | None = None,
) -> tuple[LawSolve, list[str]]:
    """IPOPT on one interval with the guess check and retries (no multiplier warm start; a
    homotopy from `reference`, a state `law` is an optimum from (`pc.homotopy`; the nominal
    start on the first interval), if given; then wide pitch bounds) -> (the last solve, its
    iterations the total; recoveries)."""
    guess = law
    law, note = ascending_guess(il, x, pa, pb, dtg, law)
    recoveries = [note] if note else []
    res = il.solve(x, pa, pb, dtg, law, warm=warm and not note)
    its = res.iterations
    if not res.converged and warm and not note:
        recoveries.append(f"{res.status}: retried without the multiplier warm start")
        res = il.solve(x, pa, pb, dtg, law)
        its += res.iterations
    if not res.converged and reference is not None:
        solves: list[LawSolve] = []

        def solve(xs: np.ndarray, lw: np.ndarray) -> tuple[bool, np.ndarray, LawSolve]:
            solves.append(il.solve(xs, pa, pb, dtg, lw))
            return solves[-1].converged, solves[-1].law, solves[-1]

        found, n = homotopy(solve, reference, x, guess)
        its += sum(r.iterations for r in solves)
        recoveries.append(
            f"{res.status}: homotopy from the reference state, "
            + (f"solved in {n} solves" if found else f"no solution in {n} solves")
        )
        res = found or res
    if not res.converged:
        recoveries.append(f"{res.status}: retried with wide pitch bounds")
        res = il.solve(x, pa, pb, dtg, law, wide=True)
        its += res.iterations
    return res._replace(iterations=its), recoveries


def nominal_law(aero: AeroTables | None = None, aim: Aim | None = None) -> np.ndarray:
    """The optimum of the pitch law from the nominal initial state (first warm start):
    nodes [rad] and T [s]."""
    return nominal_optimum(aero, aim)[0]


def nominal_optimum(
    aero: AeroTables | None = None, aim: Aim | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nominal law, its multipliers, its Lagrangian Hessian), solved once per process."""
    return _nominal_optimum(aero, aim or aim_of(Case(), aero))


@cache
def _nominal_optimum(
    aero: AeroTables | None, aim: Aim
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    il = optimal_inner_loop(aero, aim)
    guess = np.array(aim.law_guess)
    x0 = np.array(aim.start)
    res = il.solve(x0, guess[0], guess[0], 0.0, guess)
    if not res.converged:
        res = il.solve(x0, guess[0], guess[0], 0.0, guess, wide=True)
    if not res.converged:
        raise GuidanceFailed(f"nominal pc-optimal inner-loop optimum: {res.status}")
    assert il.lam_g is not None and il.hessian is not None
    return res.law, il.lam_g.copy(), il.hessian.copy()
