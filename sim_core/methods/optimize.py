"""Per-case trajectory optimization (thesis 4.1, 5.2): maximum injected weight, solved for a
case without a person (the strategies below) on the NLP of `sim_core.methods.table_nlp`.

Controls: the 10 angle-of-attack table values at the steering's nodes and the inertial MECO
velocity; constraints: the ranges of eq. 4.9 on the MECO state. Bounds, ranges and the first
guess are the case's (`table_limits.limits_of`; the thesis': -25..50 deg, 23..29 kft/s,
Table 4.1), and a case of another definition starts from that definition's nominal optimum.

One departure from POST2's bookkeeping, for smoothness: the NLP carries the MECO time t_f
instead of the MECO velocity as its 11th variable and flies a fixed number N of RK4 steps of
t_f / N (about the nominal step, 10 s by default); the MECO velocity |v_I(t_f)| is then a
result, bounded to 23..29 kft/s by a constraint and reported as the control. With a fixed
step and a fractional last step instead, the end state has a kink each time MECO crosses a
step boundary, and IPOPT cycles there.

Robustness without a person (what thesis 5.2 did by hand for 42 of 500 cases):

1. warm start from the nominal optimum, full bounds;
2. the thesis' fix: alpha bounds tightened to +-10 deg of the nominal;
3. the thesis' other fix: target first (closest feasible controls), then optimize from there;
4. homotopy: walk the case parameters from nominal to the case, adapting the step;
5. where none settles at the 10 s step though the targeter finds feasible controls (IPOPT
   cycling between the kinks of the step's end state, a few lb apart on 4-sigma stress
   cases), all of it again on the NLP at half the step, whose kinks are smaller (on
   CasADi's virtual machine, not compiled: `TableProblem.compiled`).

A solve counts only if IPOPT reports success (or its acceptable level, for the model's
piecewise-linear tables) and its end state meets eq. 4.9. A 10 s-step optimum misses eq. 4.9
when re-flown at 1 s, so the solution is refined by defect correction: the NLP is re-solved
with its constraints shifted by the measured (1 s re-flight - NLP) difference until the 1 s
re-flight meets the ranges. The thesis' "non-optimal" trap (a feasible solution some 600 lb
worse, fig. 5.3) is detected by comparing the weight with the nominal optimum's first-order
prediction for this case (the envelope theorem on the nominal's multipliers): a shortfall over
NON_OPTIMAL_MARGIN_LB runs the other strategies and keeps the best. Where the re-flight still
misses, a Gauss-Newton polish on the check-step flight itself (`polish`, with the miss).

The NLP itself (variables, constraints, its compiled solvers and targeter) is
`sim_core.methods.table_nlp`; the check-step miss and polish, on plain arrays, are
`sim_core.methods.polish`.
"""

import io
import time
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from sim_core.compiled import disk_cache
from sim_core.definition.loading import digest
from sim_core.methods import polish
from sim_core.methods.polish import REFINE_TOLERANCE
from sim_core.methods.table_limits import Controls, Limits, limits_of
from sim_core.methods.table_nlp import (
    DEFAULT_STEP_S,
    N_ALPHA,
    W_SCALE_LB,
    TableProblem,
    nlp_parameters,
    problem,
)
from sim_core.models import targets
from sim_core.models.aero import AeroTables
from sim_core.models.dynamics import N_STATE
from sim_core.sim import flight, results
from sim_core.sim.case import Case

NON_OPTIMAL_MARGIN_LB = 150.0
HOMOTOPY_FIRST_STEP = 0.25
HOMOTOPY_MIN_STEP = 1.0 / 64.0
HOMOTOPY_MAX_SOLVES = 16
FINE_STEP_FACTOR = 0.5  # the NLP step of `optimize_case`'s second try, as a part of dt_s
REFINE_ITERATIONS = 4
STALL_ITERATIONS = 20  # a run out of iterations accepted if stalled over these (`_stalled`)
STALL_WEIGHT_LB = 1.0  # ... within this weight
# ... and its last iterate feasible to this (scaled constraint violation: nmi, kft, deg; the
# end-state check of `consider` to 1e-4 and the 1 s refinement follow)
STALL_INFEASIBILITY = 1e-4


@dataclass
class Attempt:
    """One IPOPT solve: strategy, outcome, iterations, wall time."""

    strategy: str
    status: str
    success: bool
    iterations: int
    wall_time_s: float
    injected_weight_lb: float = float("nan")
    infeasibility: float = float("nan")  # the last iterate's (IPOPT's inf_pr, scaled units)


@dataclass
class Optimum:
    """The outcome of `optimize_case`: converged or not, and why."""

    converged: bool
    reason: str
    controls: Controls
    flight: results.FlightResult | None
    injected_weight_step_lb: float  # at the optimization step
    residuals: dict[str, float]  # distance outside the eq. 4.9 ranges at 1 s (0 = inside)
    attempts: list[Attempt] = field(default_factory=list)
    iterations: int = 0
    solve_time_s: float = 0.0
    predicted_weight_lb: float = float("nan")
    suspect_non_optimal: bool = False


@dataclass(frozen=True)
class NominalOptimum:
    """The nominal optimum and its sensitivities, the warm start of every case."""

    z: np.ndarray
    controls: Controls
    weight_lb: float
    p: np.ndarray
    dweight_dp: np.ndarray
    bias_1s: np.ndarray  # 1 s re-flight minus NLP targets at the nominal optimum


def nominal_optimum(
    aero: AeroTables | None = None, dt_s: float = DEFAULT_STEP_S, case: Case | None = None
) -> NominalOptimum:
    """The nominal optimum of the case's definition (none: the thesis'): solved once, then
    read from the disk cache (`sim_core.compiled.disk_cache`, keyed by the sources, library
    versions, aero tables, step and the definition's digest) by every process."""
    definition = None if case is None else case.definition
    if definition is None:
        return _nominal_optimum(aero, dt_s, None)
    key = digest(definition)
    if key not in _DEFINITIONS:
        _DEFINITIONS[key] = Case.nominal(definition)
    return _nominal_optimum(aero, dt_s, key)


_DEFINITIONS: dict[str, Case] = {}  # digest -> the nominal case of that definition


@cache
def _nominal_optimum(aero: AeroTables | None, dt_s: float, key: str | None) -> NominalOptimum:
    nominal = Case() if key is None else _DEFINITIONS[key]
    parts: tuple[object, ...] = (aero.digest if aero else "standin", float(dt_s))
    return disk_cache.cached(
        "nominal_optimum",
        parts if key is None else (*parts, key),
        lambda: _solve_nominal(aero, dt_s, nominal),
        _encode_nominal,
        _decode_nominal,
    )


def _encode_nominal(nom: NominalOptimum) -> bytes:
    buf = io.BytesIO()
    np.savez(
        buf,
        z=nom.z,
        alpha_table_deg=nom.controls.alpha_table_deg,
        meco_velocity_fps=nom.controls.meco_velocity_fps,
        weight_lb=nom.weight_lb,
        p=nom.p,
        dweight_dp=nom.dweight_dp,
        bias_1s=nom.bias_1s,
    )
    return buf.getvalue()


def _decode_nominal(payload: bytes) -> NominalOptimum:
    a = np.load(io.BytesIO(payload), allow_pickle=False)
    controls = Controls(
        tuple(float(x) for x in a["alpha_table_deg"]), float(a["meco_velocity_fps"])
    )
    return NominalOptimum(
        a["z"], controls, float(a["weight_lb"]), a["p"], a["dweight_dp"], a["bias_1s"]
    )


def _solve_nominal(aero: AeroTables | None, dt_s: float, nominal: Case) -> NominalOptimum:
    """Solve the nominal case from its first guess (the thesis' Table 4.1; targeting first
    if needed)."""
    lim = limits_of(nominal)
    prob = problem(aero, dt_s, lim.box.round)
    p = nlp_parameters(nominal)
    bounds = prob.bounds(lim)
    z0 = prob.z_from(first_guess(prob, p, lim), p[N_STATE:-4], p[:N_STATE])
    z, stats, lam_g, _ = prob.solve("optimize", z0, p, bounds, lim)
    if not stats["success"]:
        z_t, _, _, _ = prob.solve("target", z0, p, bounds, lim)
        z, stats, lam_g, _ = prob.solve("optimize", z_t, p, bounds, lim)
    if not stats["success"]:
        raise RuntimeError(f"nominal optimization failed: {stats['return_status']}")
    c, xf = prob.controls(z, p)
    raw = prob.model.fly(
        p[:N_STATE], np.radians(c.alpha_table_deg), c.meco_velocity_fps, p[N_STATE:-4], 1.0
    )
    bias = prob.targets(raw.states[-1], lim) - prob.targets(xf, lim)
    return NominalOptimum(z, c, float(xf[6]), p, prob.weight_sensitivity(z, p, lam_g), bias)


GUESS_ALPHAS_DEG = tuple(float(a) for a in range(-40, 45, 5))  # `first_guess`'s tables


def first_guess(prob: TableProblem, p: np.ndarray, lim: Limits) -> Controls:
    """The limits' first guess; without a table, the constant table among GUESS_ALPHAS_DEG
    (within the alpha bounds) whose flight at the NLP's step reaches MECO closest to the box
    (each target's miss in units of its range's width, or of 1 nmi, 1,000 ft, 1 deg where
    the range is a point)."""
    if lim.guess_alpha_deg is not None:
        return Controls(lim.guess_alpha_deg, lim.guess_meco_velocity_fps)
    width = np.maximum(np.subtract(lim.box.upper, lim.box.lower), [1.0, 1.0, 1000.0, 1.0])
    best: tuple[float, float] | None = None
    for a in GUESS_ALPHAS_DEG:
        if not lim.alpha_deg[0] <= a <= lim.alpha_deg[1]:
            continue
        raw = prob.model.fly(
            p[:N_STATE],
            np.radians([a] * N_ALPHA),
            lim.guess_meco_velocity_fps,
            p[N_STATE:-4],
            prob.dt_s,
        )
        if raw.end_reason != "meco":
            continue
        g = lim.box.values(raw.states[-1])
        miss = float(np.linalg.norm(np.array(list(lim.box.residuals(g).values())) / width))
        if best is None or miss < best[0]:
            best = (miss, a)
    alpha = 0.0 if best is None else best[1]
    return Controls((alpha,) * N_ALPHA, lim.guess_meco_velocity_fps)


def optimize_case(
    case: Case,
    aero: AeroTables | None = None,
    dt_s: float = DEFAULT_STEP_S,
    check_step_s: float = 1.0,
    start: Controls | None = None,
) -> Optimum:
    """Optimize one case; converged only if the `check_step_s` re-flight meets eq. 4.9.
    Where that fails at dt_s though the targeter finds feasible controls, the case is solved
    again at FINE_STEP_FACTOR * dt_s (`_finer_step_may_help`); its attempts follow dt_s's."""
    opt = _optimize_at(case, aero, dt_s, check_step_s, start)
    fine_s = FINE_STEP_FACTOR * dt_s
    if opt.converged or fine_s < check_step_s or not _finer_step_may_help(opt):
        return opt
    fine = _optimize_at(case, aero, fine_s, check_step_s, start)
    for step_s, attempts in ((dt_s, opt.attempts), (fine_s, fine.attempts)):
        for a in attempts:
            a.strategy = f"{step_s:g} s step: {a.strategy}"
    fine.attempts = opt.attempts + fine.attempts
    fine.iterations += opt.iterations
    fine.solve_time_s += opt.solve_time_s
    return fine


def _finer_step_may_help(opt: Optimum) -> bool:
    """Whether a failed `_optimize_at` had feasible controls (an optimum whose re-flight
    missed, or a solve of the case itself, not a homotopy step short of it, that converged or
    ended on an iterate feasible to STALL_INFEASIBILITY): then IPOPT ran out of iterations
    cycling between the kinks of the step's end state (alpha-table hinges and the 3 g
    throttle-down crossing RK4 stages as the controls move; at 4 sigma its iterates are ~4 lb
    and a dual infeasibility of ~5e-2 apart: stress seed 1 of 256, case 16,
    tests/data/optimize_stress_seed1_case16_of256.json), which a finer step shrinks. An
    unreachable orbit has no feasible controls at any step."""
    return opt.flight is not None or any(
        a.success or a.infeasibility <= STALL_INFEASIBILITY
        for a in opt.attempts
        if not a.strategy.startswith("homotopy") or a.strategy == f"homotopy {1.0:.3f}"
    )


def _optimize_at(
    case: Case,
    aero: AeroTables | None,
    dt_s: float,
    check_step_s: float,
    start: Controls | None,
) -> Optimum:
    """`optimize_case` at one NLP step dt_s [s]: the strategies, then the re-flight."""
    t_start = time.perf_counter()
    lim = limits_of(case)
    prob = problem(aero, dt_s, lim.box.round)
    nom = nominal_optimum(aero, dt_s, case)
    # start with the nominal's 1 s defect correction: usually one refinement less
    p = nlp_parameters(case, nom.bias_1s if check_step_s == 1.0 else None)
    case_p = flight.split_parameters(p[N_STATE:-4])
    x0 = p[:N_STATE]
    predicted = nom.weight_lb + float(nom.dweight_dp @ (p - nom.p))
    z_start = nom.z if start is None else prob.z_from(start, case_p, x0)
    attempts: list[Attempt] = []
    best: tuple[float, np.ndarray] | None = None

    def run(
        strategy: str,
        solver: str,
        z0: np.ndarray,
        pp: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray],
    ) -> tuple[np.ndarray, bool]:
        z, stats, _, wall = prob.solve(solver, z0, pp, bounds, lim)
        status = str(stats["return_status"])
        ok = bool(stats["success"])
        if not ok and _stalled(stats):
            ok, status = True, status + " (stalled at a kink, feasible: accepted)"
        inf_pr = (stats.get("iterations") or {}).get("inf_pr") or [float("nan")]
        a = Attempt(strategy, status, ok, int(stats["iter_count"]), wall)
        a.infeasibility = float(inf_pr[-1])
        attempts.append(a)
        return z, ok

    def consider(z: np.ndarray) -> bool:
        """Record z if its end state meets the ranges; True if it is good enough."""
        nonlocal best
        _, xf = prob.controls(z, p)
        g = prob.targets(xf, lim) + p[-len(targets.NAMES) :]  # as the NLP saw them
        if not np.all(np.isfinite(xf)) or prob.target_miss(g, lim) > 1e-4:
            attempts[-1].success = False
            attempts[-1].status += " (end state outside eq. 4.9)"
            return False
        w = float(xf[6])
        attempts[-1].injected_weight_lb = w
        if best is None or w > best[0]:
            best = (w, z)
        return w >= predicted - NON_OPTIMAL_MARGIN_LB

    full = prob.bounds(lim)
    strategies = (
        lambda: run("warm start, full bounds", "optimize", z_start, p, full),
        lambda: run(
            "alpha bounds +-10 deg", "optimize", z_start, p, prob.bounds(lim, nom.controls)
        ),
        lambda: _target_then_optimize(run, z_start, p, full),
        lambda: _homotopy(run, nom, p, full),
    )
    for strategy in strategies:
        z, ok = strategy()
        if ok and consider(z):
            break
    solve_time = time.perf_counter() - t_start
    if best is None:
        why = "; ".join(f"{a.strategy}: {a.status}" for a in attempts)
        return Optimum(
            False,
            "no strategy converged: " + why,
            prob.controls(z_start, p)[0],
            None,
            float("nan"),
            {},
            attempts,
            sum(a.iterations for a in attempts),
            solve_time,
            predicted,
        )
    w_step, z_best = best
    z_ref, raw_check = _refine(prob, run, z_best, p, case_p, x0, check_step_s, lim)
    controls, _ = prob.controls(z_ref, p)
    if raw_check.end_reason == "meco" and not polish.inside(raw_check, lim.box):
        t_polish = time.perf_counter()
        u, raw_check, steps = polish.polish(
            prob.model,
            x0,
            case_p,
            np.r_[controls.alpha_table_deg, controls.meco_velocity_fps],
            raw_check,
            check_step_s,
            lim.box,
        )
        controls = Controls(tuple(float(a) for a in u[:N_ALPHA]), float(u[N_ALPHA]))
        ok = polish.inside(raw_check, lim.box)
        attempts.append(
            Attempt(
                f"polish at {check_step_s:g} s (Gauss-Newton)",
                "inside eq. 4.9" if ok else "outside eq. 4.9",
                ok,
                steps,
                time.perf_counter() - t_polish,
            )
        )
    g_check = lim.box.values(raw_check.states[-1])
    fl = _flight_result(prob.model, case_p, controls, raw_check, check_step_s, case)
    inside = fl.summary.in_target_box
    reason = (
        "converged"
        if inside
        else (f"{check_step_s:g} s re-flight outside the eq. 4.9 box after refinement")
    )
    return Optimum(
        converged=inside,
        reason=reason,
        controls=controls,
        flight=fl,
        injected_weight_step_lb=w_step,
        residuals=lim.box.residuals(g_check),
        attempts=attempts,
        iterations=sum(a.iterations for a in attempts),
        solve_time_s=time.perf_counter() - t_start,
        predicted_weight_lb=predicted,
        suspect_non_optimal=w_step < predicted - NON_OPTIMAL_MARGIN_LB,
    )


def _target_then_optimize(
    run: Any, z0: np.ndarray, p: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, bool]:
    z_t, ok = run("target (feasibility)", "target", z0, p, bounds)
    if not ok:
        return z_t, False
    z, ok = run("target, then optimize", "optimize", z_t, p, bounds)
    return z, ok


def _homotopy(
    run: Any, nom: NominalOptimum, p: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, bool]:
    """Walk the parameters from nominal to the case: the step doubles after a success and
    halves after a failure (from HOMOTOPY_FIRST_STEP down to HOMOTOPY_MIN_STEP). The halving
    is of the step taken (clipped at the case), so no failed solve is repeated as is."""
    z, lam, step = nom.z, 0.0, HOMOTOPY_FIRST_STEP
    for _ in range(HOMOTOPY_MAX_SOLVES):
        target = min(1.0, lam + step)
        z_new, ok = run(
            f"homotopy {target:.3f}", "optimize", z, nom.p + target * (p - nom.p), bounds
        )
        if ok:
            z, lam, step = z_new, target, 2.0 * step
            if lam >= 1.0:
                return z, True
        else:
            step = 0.5 * (target - lam)
            if step < HOMOTOPY_MIN_STEP:
                break
    return z, False


def _refine(
    prob: TableProblem,
    run: Any,
    z: np.ndarray,
    p: np.ndarray,
    case_p: Any,
    x0: np.ndarray,
    check_step_s: float,
    lim: Limits,
) -> tuple[np.ndarray, flight.RawFlight]:
    """Defect correction: shift the NLP's constraints by the check-step miss and re-solve."""
    raw = None
    for k in range(REFINE_ITERATIONS + 1):
        c, xf = prob.controls(z, p)
        raw = prob.model.fly(
            x0, np.radians(c.alpha_table_deg), c.meco_velocity_fps, case_p, check_step_s
        )
        g_c = lim.box.values(raw.states[-1])
        miss = np.array(list(lim.box.residuals(g_c).values()))
        if raw.end_reason != "meco" or np.all(miss <= REFINE_TOLERANCE) or k == REFINE_ITERATIONS:
            break
        bias = prob.targets(raw.states[-1], lim) - prob.targets(xf, lim)
        pb = p.copy()
        pb[-len(targets.NAMES) :] = bias
        z_new, ok = run(f"refine at {check_step_s:g} s", "optimize", z, pb, prob.bounds(lim))
        if not ok:
            break
        z = z_new
    assert raw is not None
    return z, raw


def _stalled(stats: dict[str, Any]) -> bool:
    """Whether IPOPT ran out of iterations cycling at a kink rather than failing: over its
    last STALL_ITERATIONS iterates the weight moved less than STALL_WEIGHT_LB and the last one
    is feasible. The 10 s NLP has derivative jumps (the 3 g throttle-down and MECO change
    steps as the controls move); where the optimum sits on one, IPOPT alternates between two
    iterates whose dual infeasibility straddles the acceptable level (1.28e-2 and 9.85e-3
    against 1e-2 on thesis campaign seed 1 of 1,000, case 193:
    tests/data/optimize_kink_seed1_case193_of1000.json), so it never sees the 4 acceptable
    iterates in a row it needs, though both are feasible and 0.1 lb apart. The end state is
    still checked against eq. 4.9 (`consider`) and refined at 1 s like any solution."""
    it = stats.get("iterations") or {}
    obj, inf_pr = it.get("obj") or [], it.get("inf_pr") or []
    if stats.get("return_status") != "Maximum_Iterations_Exceeded" or len(obj) < STALL_ITERATIONS:
        return False
    last = np.asarray(obj[-STALL_ITERATIONS:]) * W_SCALE_LB
    return bool(np.ptp(last) <= STALL_WEIGHT_LB and inf_pr[-1] <= STALL_INFEASIBILITY)


def _flight_result(
    model: flight.FlightModel,
    case_p: Any,
    c: Controls,
    raw: flight.RawFlight,
    step_s: float,
    case: Case,
) -> results.FlightResult:
    sp = np.radians(c.alpha_table_deg)
    hist = model.histories(raw.states, sp, case_p)
    return results.flight_result(
        "optimize",
        raw,
        hist,
        0.0,
        {
            "alpha_table_deg": list(c.alpha_table_deg),
            "meco_velocity_command_fps": c.meco_velocity_fps,
            "step_s": step_s,
        },
        results.frame_of(case),
    )
