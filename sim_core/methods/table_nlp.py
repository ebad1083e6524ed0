"""The NLP of per-case trajectory optimization (thesis 4.1): maximum injected weight over the
10-node angle-of-attack table and the MECO time, and its targeter (the closest feasible
controls), for one aero database and one integration step.

Controls: the 10 angle-of-attack table values at the steering's nodes and the MECO time t_f
(the MECO velocity |v_I(t_f)| a result, bounded by a constraint: why,
`sim_core.methods.optimize`); constraints: the ranges of eq. 4.9 on the MECO state
(`targets.PLANET_TARGETS` on the case's planet numbers). The bounds, the ranges and the
first guess are the case's (`table_limits.limits_of`: the thesis' -25..50 deg, 23..29 kft/s,
100..600 s and Table 4.1 for its own vehicle), given to each solve, so one compiled NLP serves
every definition of its aero structure. Single shooting through the one flight model's
right-hand side with RK4, so IPOPT gets exact first and second derivatives from CasADi; each
NLP is built and compiled once per (aero database, step) and fed a case as parameters
(`nlp_parameters`). Its fixed step count N is the thesis nominal's at the step, for every
definition: the RK4 step t_f / N follows the case's burn. A box that holds a circular orbit
is aimed at with `targets.ROUND_TARGETS` (`round_form`: a build of its own), whose orbit
targets stay smooth where the eccentricity vanishes. The strategies that solve it for a case
are `sim_core.methods.optimize`.
"""

import time
from functools import cache, cached_property
from typing import Any

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.methods.ipopt_options import ipopt_options
from sim_core.methods.table_limits import THESIS_NOMINAL, Controls, Limits
from sim_core.models import constants as C
from sim_core.models import targets
from sim_core.models.aero import AeroTables
from sim_core.models.atmosphere import profile
from sim_core.models.dynamics import N_SCALARS, N_STATE, PLANET, atmosphere_at
from sim_core.sim import flight
from sim_core.sim.case import Case
from sim_core.sim.rk4 import rk4_step

TIGHT_BOUND_DEG = 10.0  # thesis 5.2: bounds of +-10 deg about the nominal
DEFAULT_STEP_S = 10.0  # the NLP step [s] (compiled; README "Compiled code")
G_SCALE = np.array([1.0, 1.0, 1000.0, 1.0, 1000.0])  # nmi, nmi, kft, deg, kft/s
W_SCALE_LB = 1.0e4
T_SCALE_S = 100.0
N_ALPHA = len(C.ALPHA_NODES_VR_FPS)
N_Z = N_ALPHA + 1
N_G = len(targets.NAMES) + 1
N_P = N_STATE + N_SCALARS + profile.N_PARAMETERS + len(targets.NAMES)


class TableProblem:
    """The NLP of thesis 4.1 for one aero database and one nominal integration step.

    Variables z = (alpha nodes [rad], t_f [100 s]); parameters p = (x0, case scalars,
    atmosphere, constraint bias); constraints g = (TARGETS + bias, |v_f|) scaled by G_SCALE.
    """

    def __init__(self, aero: AeroTables | None, dt_s: float, round_form: bool = False) -> None:
        self.model = flight.table_model(aero)
        self.round_form = round_form
        self.dt_s = dt_s
        # compiled at the default step only (what `ascent build` builds); the finer step of
        # the rare second try runs on CasADi's virtual machine rather than make a run wait
        # minutes for gcc or the cold build pay for what 1,000 thesis cases never use
        self.compiled = dt_s == DEFAULT_STEP_S
        self.n_steps = step_count(dt_s)
        self.key = library_key(self.model.key, dt_s, round_form)
        # The thesis' model is piecewise smooth (linear table interpolation, alpha-table
        # hinges, throttle limit): near an optimum IPOPT can cycle between kinks at a
        # dual infeasibility of ~1e-3 with the objective fixed to 1e-6 (0.05 lb). Accept
        # that level when the constraints hold tightly and the objective has stopped.
        self.opts = ipopt_options(
            150,
            1e-7,
            acceptable_iter=4,
            acceptable_tol=1e-2,
            acceptable_dual_inf_tol=1e-2,
            acceptable_constr_viol_tol=1e-7,
            acceptable_obj_change_tol=1e-6,
        )
        self.end_state = codegen.compiled_function(
            "table_end_state",
            lambda: ca.Function(
                "table_end_state", [self._graph["z"], self._graph["p"]], [self._graph["x"]]
            ),
            self.key,
            compile=self.compiled,
        )
        self.optimizer, self.lagrangian_grad = codegen.compiled_nlpsol(
            "table_opt",
            self._optimize_nlp,
            self.opts,
            self.key,
            self._optimize_hess_nlp,
            self.compiled,
        )
        self._targeter: ca.Function | None = None

    @cached_property
    def _graph(self) -> dict[str, Any]:
        """The NLP's MX graph, the RK4 steps written out: variables z, parameters p, end
        state x, constraints g (built only when a compiled library is missing)."""
        return self._build_graph(step_function=False)

    @cached_property
    def _step_graph(self) -> dict[str, Any]:
        """The same graph through the RK4 step function (`FlightModel.rk4`), for the
        Lagrangian Hessian: small C, compiled in seconds (the written-out graph's Hessian
        took gcc minutes), and faster per call (README, "Compiled code")."""
        return self._build_graph(step_function=True)

    def _build_graph(self, step_function: bool) -> dict[str, Any]:
        z = ca.MX.sym("z", N_Z)
        p = ca.MX.sym("p", N_P)
        x0 = p[:N_STATE]
        mult = p[N_STATE : N_STATE + N_SCALARS]
        atm = p[N_STATE + N_SCALARS : N_STATE + N_SCALARS + profile.N_PARAMETERS]
        bias = p[N_P - len(targets.NAMES) :]
        alpha, h = z[:N_ALPHA], z[N_ALPHA] * T_SCALE_S / self.n_steps

        def f(xx: Any) -> Any:
            return self.model.rhs(xx, alpha, mult, atmosphere_at(xx, atm, mult))

        x = x0
        for _ in range(self.n_steps):
            x = self.model.rk4(x, alpha, h, mult, atm) if step_function else rk4_step(f, x, h)
        aim = targets.ROUND_TARGETS if self.round_form else targets.PLANET_TARGETS
        g = ca.vertcat(aim(x, mult[PLANET]) + bias, ca.norm_2(x[3:6]))
        g = g / G_SCALE
        return {"z": z, "p": p, "x": x, "g": g}

    def _optimize_nlp(self, graph: dict[str, Any] | None = None) -> dict[str, Any]:
        gr = graph or self._graph
        return {"x": gr["z"], "p": gr["p"], "f": -gr["x"][6] / W_SCALE_LB, "g": gr["g"]}

    def _optimize_hess_nlp(self) -> dict[str, Any]:
        return self._optimize_nlp(self._step_graph)

    def _target_nlp(self, graph: dict[str, Any] | None = None) -> dict[str, Any]:
        gr = graph or self._graph
        z_ref = ca.MX.sym("z_ref", N_Z)
        return {
            "x": gr["z"],
            "p": ca.vertcat(gr["p"], z_ref),
            "f": ca.sumsqr(gr["z"] - z_ref),
            "g": gr["g"],
        }

    def _target_hess_nlp(self) -> dict[str, Any]:
        return self._target_nlp(self._step_graph)

    @property
    def targeter(self) -> ca.Function:
        """Feasibility NLP: closest controls to a reference that meet the constraints."""
        if self._targeter is None:
            self._targeter, _ = codegen.compiled_nlpsol(
                "table_target",
                self._target_nlp,
                self.opts,
                self.key,
                self._target_hess_nlp,
                self.compiled,
            )
        return self._targeter

    def z_from(self, c: Controls, case_p: Any, x0: np.ndarray) -> np.ndarray:
        """NLP variables for given controls: the MECO time from a flight at the NLP's step."""
        raw = self.model.fly(
            x0, np.radians(c.alpha_table_deg), c.meco_velocity_fps, case_p, self.dt_s
        )
        return np.r_[np.radians(c.alpha_table_deg), float(raw.states[-1, 7]) / T_SCALE_S]

    def controls(self, z: np.ndarray, p: np.ndarray) -> tuple[Controls, np.ndarray]:
        """(Controls, end state) of NLP variables z for parameters p."""
        xf = np.asarray(self.end_state(z, p)).ravel()
        alpha = tuple(float(a) for a in np.degrees(z[:N_ALPHA]))
        return Controls(alpha, float(np.linalg.norm(xf[3:6]))), xf

    @staticmethod
    def bounds(limits: Limits, center: Controls | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds: the limits' box, or +-TIGHT_BOUND_DEG about `center` within it."""
        lo = np.full(N_ALPHA, limits.alpha_deg[0])
        hi = np.full(N_ALPHA, limits.alpha_deg[1])
        if center is not None:
            a = np.asarray(center.alpha_table_deg)
            lo = np.maximum(lo, a - TIGHT_BOUND_DEG)
            hi = np.minimum(hi, a + TIGHT_BOUND_DEG)
        return (
            np.r_[np.radians(lo), limits.meco_time_s[0] / T_SCALE_S],
            np.r_[np.radians(hi), limits.meco_time_s[1] / T_SCALE_S],
        )

    def targets(self, x: np.ndarray, limits: Limits) -> np.ndarray:
        """The NLP's four targets of a state (8), unbiased, on the limits' planet."""
        box = limits.box
        return box.round_values(x) if self.round_form else box.values(x)

    def target_bounds(self, limits: Limits) -> tuple[np.ndarray, np.ndarray]:
        """The (lower, upper) ranges of `targets`: the box's, in the NLP's form."""
        box = limits.box
        return box.round_bounds() if self.round_form else (np.array(box.lower), np.array(box.upper))

    def target_miss(self, g: np.ndarray, limits: Limits) -> float:
        """The largest distance of `targets` values g outside their ranges (0 inside)."""
        lo, hi = self.target_bounds(limits)
        return float(np.max(np.maximum(lo - g, 0.0) + np.maximum(g - hi, 0.0)))

    def constraint_bounds(self, limits: Limits) -> tuple[np.ndarray, np.ndarray]:
        """The constraints' (lower, upper) bounds, scaled: the targets', then the MECO
        speed."""
        lo, hi = self.target_bounds(limits)
        return (
            np.r_[lo, limits.meco_velocity_fps[0]] / G_SCALE,
            np.r_[hi, limits.meco_velocity_fps[1]] / G_SCALE,
        )

    def solve(
        self,
        solver: str,
        z0: np.ndarray,
        p: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray],
        limits: Limits,
    ) -> tuple[np.ndarray, dict[str, Any], np.ndarray, float]:
        """One IPOPT run -> (z, stats, constraint multipliers, wall time); the constraints'
        ranges are the limits' box and MECO speeds."""
        fn = self.optimizer if solver == "optimize" else self.targeter
        pp = p if solver == "optimize" else np.r_[p, z0]
        lbg, ubg = self.constraint_bounds(limits)
        t0 = time.perf_counter()
        sol = fn(x0=z0, p=pp, lbx=bounds[0], ubx=bounds[1], lbg=lbg, ubg=ubg)
        wall = time.perf_counter() - t0
        return np.asarray(sol["x"]).ravel(), fn.stats(), np.asarray(sol["lam_g"]).ravel(), wall

    def weight_sensitivity(self, z: np.ndarray, p: np.ndarray, lam_g: np.ndarray) -> np.ndarray:
        """d(optimal injected weight)/dp [lb per parameter unit] at an optimum (envelope
        theorem: the gradient in p of the Lagrangian f + lam_g' g)."""
        out = self.lagrangian_grad(z, p, 1.0, lam_g)
        return -W_SCALE_LB * np.asarray(out[3]).ravel()


LIBRARIES = (
    "table_end_state",
    *(f"{nlp}_{part}" for nlp in ("table_opt", "table_target") for part in codegen.NLP_PARTS),
)
"""The compiled libraries of one NLP (`TableProblem`), each keyed by `library_key`."""


def library_key(aero_digest: str, dt_s: float, round_form: bool = False) -> str:
    """What determines the compiled NLP besides sim_core's code: the aero tables' digest, the
    step, the step count and the targets' form."""
    return f"{aero_digest} dt={dt_s!r} n={step_count(dt_s)}" + (" round" if round_form else "")


@cache
def step_count(dt_s: float) -> int:
    """The NLP's fixed RK4 step count at the step dt_s [s]: the thesis nominal's (Table 4.1
    flown on the stand-in aero), for every aero database and definition."""
    nominal = Case()
    raw = flight.table_model().fly(
        nominal.initial_state(),
        np.radians(THESIS_NOMINAL.alpha_table_deg),
        THESIS_NOMINAL.meco_velocity_fps,
        nominal.parameters(),
        dt_s,
    )
    return max(1, round(float(raw.states[-1, 7]) / dt_s))


@cache
def problem(
    aero: AeroTables | None = None, dt_s: float = DEFAULT_STEP_S, round_form: bool = False
) -> TableProblem:
    """The NLP for (aero, step, targets' form), built once per process."""
    return TableProblem(aero, dt_s, round_form)


def nlp_parameters(case: Case, bias: np.ndarray | None = None) -> np.ndarray:
    """The NLP parameter vector of a case: x0, case scalars, atmosphere, constraint bias."""
    b = np.zeros(len(targets.NAMES)) if bias is None else bias
    return np.r_[case.initial_state(), case.parameters(), b]
