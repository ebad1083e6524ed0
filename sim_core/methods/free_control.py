"""The free-control optimum: the reference bound on what any alpha steering can inject.

The problem of `optimize` with the angle of attack free at every node instead of the thesis'
10-node table: direct multiple shooting (states at N + 1 nodes, alpha at each node, linear in
time inside an interval, RK4 over each interval) with free final time, the same dynamics,
the same eq. 4.9 constraints and MECO velocity bounds, maximum injected weight. The gap to the
table optimum is the cost of the thesis' control parameterization (issue: reported per case).
Warm-started from the table optimum's trajectory.
"""

import time
from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.methods.ipopt_options import ipopt_options
from sim_core.methods.optimize import Optimum, optimize_case
from sim_core.models import constants as C
from sim_core.models import targets
from sim_core.models.aero import AeroTables, standin_tables
from sim_core.models.atmosphere import profile
from sim_core.models.dynamics import N_SCALARS, N_STATE, Dynamics, atmosphere_at
from sim_core.sim.case import Case
from sim_core.sim.steering import direct_steering

N_INTERVALS = 100
W_SCALE_LB = 1.0e4
X_SCALE = np.array([2e7, 2e7, 2e7, 2e4, 2e4, 2e4, 1e5, 100.0])


@dataclass
class FreeControlOptimum:
    """Outcome of the free-control problem; `gap_lb` = free - table optimum."""

    converged: bool
    status: str
    injected_weight_lb: float
    table_weight_lb: float
    gap_lb: float
    meco_time_s: float
    alpha_deg: list[float]
    time_s: list[float]
    targets: dict[str, float]
    iterations: int
    solve_time_s: float


class FreeControlProblem:
    """Multiple-shooting NLP for one aero database (built once)."""

    def __init__(self, aero: AeroTables | None) -> None:
        dyn = Dynamics(aero or standin_tables())
        xs = ca.SX.sym("x", N_STATE)
        a_s = ca.SX.sym("a", 1)
        ms = ca.SX.sym("mult", N_SCALARS)
        ys = ca.SX.sym("y", profile.N_CHANNELS)
        rhs = ca.Function(
            "rhs_free", [xs, a_s, ms, ys], [dyn.xdot(xs, direct_steering, a_s, ms, ys)]
        )
        n = N_INTERVALS
        xn = ca.MX.sym("xn", N_STATE, n + 1)  # scaled states
        an = ca.MX.sym("an", n + 1)  # alpha [rad]
        tf = ca.MX.sym("tf")  # [100 s]
        p = ca.MX.sym("p", N_STATE + N_SCALARS + profile.N_PARAMETERS)
        x0, mult = p[:N_STATE], p[N_STATE : N_STATE + N_SCALARS]
        atm = p[N_STATE + N_SCALARS :]
        scale = ca.DM(X_SCALE)
        h = tf * 100.0 / n

        a0s, a1s, hs = ca.MX.sym("a0"), ca.MX.sym("a1"), ca.MX.sym("h")
        xk = ca.MX.sym("xk", N_STATE)
        mk = ca.MX.sym("mk", N_SCALARS)
        atk = ca.MX.sym("atk", profile.N_PARAMETERS)

        def f(x: Any, a: Any) -> Any:
            return rhs(x, a, mk, atmosphere_at(x, atk, mk))

        k1 = f(xk, a0s)
        k2 = f(xk + 0.5 * hs * k1, 0.5 * (a0s + a1s))
        k3 = f(xk + 0.5 * hs * k2, 0.5 * (a0s + a1s))
        k4 = f(xk + hs * k3, a1s)
        step = ca.Function(
            "rk4_free", [xk, a0s, a1s, hs, mk, atk], [xk + hs / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)]
        )
        stepm = step.map(n)
        x_phys = xn * ca.repmat(scale, 1, n + 1)
        nxt = stepm(x_phys[:, :n], an[:n].T, an[1:].T, h, mult, atm)
        defects = (x_phys[:, 1:] - nxt) / ca.repmat(scale, 1, n)
        xf = x_phys[:, n]
        g = ca.vertcat(
            (x_phys[:, 0] - x0) / scale,
            ca.vec(defects),
            targets.TARGETS(xf) / ca.DM([1.0, 1.0, 1000.0, 1.0]),
            ca.norm_2(xf[3:6]) / 1000.0,
        )
        self.n_eq = N_STATE * (n + 1)
        lo_t = np.array(targets.LOWER) / [1.0, 1.0, 1000.0, 1.0]
        hi_t = np.array(targets.UPPER) / [1.0, 1.0, 1000.0, 1.0]
        self.lbg = np.r_[np.zeros(self.n_eq), lo_t, C.MECO_VELOCITY_RANGE_FPS[0] / 1000.0]
        self.ubg = np.r_[np.zeros(self.n_eq), hi_t, C.MECO_VELOCITY_RANGE_FPS[1] / 1000.0]
        w = ca.vertcat(ca.vec(xn), an, tf)
        self.unpack = ca.Function("unpack", [w], [x_phys, an, tf])
        opts = ipopt_options(300, 1e-8)
        nlp: dict[str, Any] = {"x": w, "p": p, "f": -xf[6] / W_SCALE_LB, "g": g}
        self.solver = ca.nlpsol("free_control", "ipopt", nlp, opts)
        self.n_w = w.numel()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        n = N_INTERVALS
        lo = np.r_[
            np.full(N_STATE * (n + 1), -np.inf),
            np.full(n + 1, np.radians(C.ALPHA_RANGE_DEG[0])),
            1.0,
        ]
        hi = np.r_[
            np.full(N_STATE * (n + 1), np.inf),
            np.full(n + 1, np.radians(C.ALPHA_RANGE_DEG[1])),
            6.0,
        ]
        return lo, hi


@cache
def problem(aero: AeroTables | None = None) -> FreeControlProblem:
    return FreeControlProblem(aero)


def optimize_free(
    case: Case, aero: AeroTables | None = None, table: Optimum | None = None
) -> FreeControlOptimum:
    """Free-control optimum of a case, warm-started from its table optimum."""
    t0 = time.perf_counter()
    table = table or optimize_case(case, aero)
    if table.flight is None:
        raise ValueError("free-control optimum needs a converged table optimum to start from")
    prob = problem(aero)
    hist = table.flight.history
    t = np.asarray(hist.time_s)
    n = N_INTERVALS
    tn = np.linspace(0.0, t[-1], n + 1)
    states = np.column_stack(
        [np.interp(tn, t, np.r_[[row[i] for row in hist.position_eci_ft]]) for i in range(3)]
        + [np.interp(tn, t, np.r_[[row[i] for row in hist.velocity_eci_fps]]) for i in range(3)]
        + [np.interp(tn, t, hist.weight_lb), tn]
    )
    alpha0 = np.radians(np.interp(tn, t, hist.alpha_deg))
    w0 = np.r_[(states / X_SCALE).ravel(), alpha0, t[-1] / 100.0]
    p = np.r_[case.initial_state(), case.parameters()]
    lo, hi = prob.bounds()
    sol = prob.solver(x0=w0, p=p, lbx=lo, ubx=hi, lbg=prob.lbg, ubg=prob.ubg)
    st = prob.solver.stats()
    x_phys, an, tf_dm = (np.asarray(v) for v in prob.unpack(sol["x"]))
    tf = float(tf_dm.ravel()[0])
    xf = x_phys[:, -1]
    g = np.asarray(targets.TARGETS(xf)).ravel()
    w_free = float(xf[6])
    w_table = table.flight.summary.injected_weight_lb
    return FreeControlOptimum(
        converged=bool(st["success"]),
        status=str(st["return_status"]),
        injected_weight_lb=w_free,
        table_weight_lb=w_table,
        gap_lb=w_free - w_table,
        meco_time_s=tf * 100.0,
        alpha_deg=np.degrees(an).ravel().tolist(),
        time_s=np.linspace(0.0, tf * 100.0, n + 1).tolist(),
        targets=dict(zip(targets.NAMES, map(float, g), strict=True)),
        iterations=int(st["iter_count"]),
        solve_time_s=time.perf_counter() - t0,
    )
