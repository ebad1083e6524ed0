"""Per-case optimization: the nominal optimum, its optimality, failures, the bound.

References: thesis 4.1.1 Table 4.1 (alpha falling from 30.24 to -15.12 deg; 50,435 lb) and
eq. 4.9. The stand-in aero database differs from CBAERO, so the table shape and weight are
checked to tolerances, not digits.
"""

from pathlib import Path

import numpy as np
import pytest

from sim_core.methods import optimize, table_nlp
from sim_core.methods.free_control import optimize_free
from sim_core.methods.table_limits import THESIS_LIMITS
from sim_core.models import targets
from sim_core.models.targets import THESIS_BOX
from sim_core.sim.case import Case


@pytest.fixture(scope="module")
def nominal() -> optimize.Optimum:
    return optimize.optimize_case(Case())


def test_nominal_converges_inside_the_ranges(nominal):
    assert nominal.converged, nominal.reason
    s = nominal.flight.summary
    assert s.end_reason == "meco"
    # the 1 s re-flight is inside eq. 4.9's ranges to the refinement tolerance
    assert all(
        v <= tol
        for v, tol in zip(nominal.residuals.values(), optimize.REFINE_TOLERANCE, strict=True)
    )
    assert 50.0 - 1e-3 <= s.perigee_altitude_nmi <= 50.01 + 1e-3
    assert 100.0 - 1e-3 <= s.apogee_altitude_nmi <= 100.01 + 1e-3
    assert 375000.0 - 1.0 <= s.altitude_gd_ft <= 380000.0
    assert s.flight_path_i_deg >= 0.05
    assert s.in_target_box


def test_nominal_alpha_table_has_the_thesis_shape(nominal):
    a = np.array(nominal.controls.alpha_table_deg)
    thesis = np.array([30.24, 26.93, 23.37, 22.13, 20.84, 14.81, 4.70, -3.84, -9.83, -15.12])
    assert 25.0 <= a[0] <= 35.0 and -20.0 <= a[-1] <= -10.0
    assert np.all(np.diff(a) < 0.5)  # falls (almost) monotonically, like Table 4.1
    assert np.max(np.abs(a - thesis)) < 5.0
    assert abs(nominal.flight.summary.injected_weight_lb - 50435.0) < 500.0
    assert 23000.0 <= nominal.controls.meco_velocity_fps <= 29000.0


@pytest.mark.parametrize(("node", "delta_deg"), [(0, 1.0), (5, -1.0), (9, 1.0)])
def test_optimum_is_a_real_optimum(nominal, node, delta_deg):
    """Fix one table value off its optimum, re-optimize the rest: never more weight."""
    prob = table_nlp.problem()
    p = table_nlp.nlp_parameters(Case())
    nom = optimize.nominal_optimum()
    z0 = nom.z.copy()
    z0[node] += np.radians(delta_deg)
    lo, hi = prob.bounds(THESIS_LIMITS)
    lo[node] = hi[node] = z0[node]
    z, stats, _, _ = prob.solve("optimize", z0, p, (lo, hi), THESIS_LIMITS)
    assert stats["success"], stats["return_status"]
    _, xf = prob.controls(z, p)
    g = np.asarray(targets.TARGETS(xf)).ravel()
    assert max(THESIS_BOX.residuals(g).values()) < 1e-4  # re-targeted
    assert xf[6] <= nom.weight_lb + 0.01


def test_free_control_optimum_is_never_below_the_table(nominal):
    free = optimize_free(Case(), table=nominal)
    assert free.converged, free.status
    assert free.injected_weight_lb >= free.table_weight_lb - 0.5
    assert max(THESIS_BOX.residuals(np.array(list(free.targets.values()))).values()) < 1e-4
    print(f"parameterization gap: {free.gap_lb:.1f} lb")


@pytest.mark.slow  # 19 IPOPT solves, ~25 s: `make test-slow`
def test_unreachable_orbit_fails_clearly_and_quickly(nominal):
    out = optimize.optimize_case(Case(thrust_multiplier=0.5))
    assert not out.converged
    assert out.reason and "converge" in out.reason
    assert out.flight is None and out.attempts  # no solution is reported, every try is listed
    assert not any(a.success for a in out.attempts if not a.strategy.startswith("homotopy"))
    # quickly: a bounded number of solves (the strategies, the homotopy's budget), each
    # capped in iterations (timing is bench/'s, not a test's)
    assert len(out.attempts) <= 4 + optimize.HOMOTOPY_MAX_SOLVES


TWO_CYCLE_CASES = sorted(
    (Path(__file__).parents[2] / "data").glob("optimize_refine_two_cycle_*.json")
)


@pytest.mark.parametrize("path", TWO_CYCLE_CASES, ids=lambda p: p.stem.rsplit("_", 2)[-2])
def test_refinement_two_cycle_cases_converge_in_the_box(path):
    """Thesis campaign seed 1, cases 74 and 99: the defect correction alternates between two
    solutions, each 1 s re-flight 0.01-0.1 nmi outside the apsis ranges; the Gauss-Newton
    polish on the 1 s flight brings it inside (eq. 4.9) at about the case's optimum."""
    case = Case.model_validate_json(path.read_text())
    opt = optimize.optimize_case(case)
    assert opt.converged, opt.reason
    assert opt.flight.summary.in_target_box
    refines = [a for a in opt.attempts if a.strategy.startswith("refine")]
    assert len(refines) == optimize.REFINE_ITERATIONS, "the refinement alone settles now"
    polish = opt.attempts[-1]
    assert polish.strategy.startswith("polish") and polish.success, polish
    # the polish costs next to nothing: within 10 lb of the weight at the optimization step
    assert opt.flight.summary.injected_weight_lb == pytest.approx(
        opt.injected_weight_step_lb, abs=10.0
    )


KINK_CASE = Path(__file__).parents[2] / "data" / "optimize_kink_seed1_case193_of1000.json"


def _ipopt_stats(status: str, obj: list[float], inf_pr: list[float]) -> dict:
    return {"return_status": status, "iterations": {"obj": obj, "inf_pr": inf_pr}}


def test_stalled_means_out_of_iterations_cycling_feasibly():
    """The two iterates IPOPT alternated between on the kink case (seed 1 of 1,000, case 193:
    scaled objective -4.8373682 / -4.8373817, 0.1 lb apart) are a stall; a run still moving,
    one ending infeasible, and one that stopped for another reason are not."""
    cycle = [-4.8373682, -4.8373817] * 75
    feasible = [0.0] * 150
    assert optimize._stalled(_ipopt_stats("Maximum_Iterations_Exceeded", cycle, feasible))
    moving = [-4.83 - 1e-3 * k for k in range(150)]  # 10 lb per iteration
    assert not optimize._stalled(_ipopt_stats("Maximum_Iterations_Exceeded", moving, feasible))
    infeasible = [0.0] * 149 + [5e-2]
    assert not optimize._stalled(_ipopt_stats("Maximum_Iterations_Exceeded", cycle, infeasible))
    assert not optimize._stalled(_ipopt_stats("Infeasible_Problem_Detected", cycle, feasible))
    assert not optimize._stalled(_ipopt_stats("Maximum_Iterations_Exceeded", cycle[:5], [0.0] * 5))


def test_the_kink_case_converges_in_the_box():
    """IPOPT runs out of iterations on this case's NLP in every strategy (a kink: which of
    the cycling iterates it ends on flips with last-bit changes); it converges in the box."""
    opt = optimize.optimize_case(Case.model_validate_json(KINK_CASE.read_text()))
    assert opt.converged, opt.reason
    assert opt.flight.summary.in_target_box


STRESS_CASE = Path(__file__).parents[2] / "data" / "optimize_stress_seed1_case16_of256.json"


@pytest.mark.slow
def test_a_stress_case_cycling_at_the_10s_step_converges_at_5s():
    """Stress preset (4-sigma corners) seed 1 of 256, case 16 (drag high, the rest low): at
    the 10 s step IPOPT cycles between kinks ~5 lb apart in every strategy; the targeter
    finds feasible controls, so the case is solved again at 5 s, where it converges in the
    box (each 5 s strategy at the same optimum, 36,668 lb). ~25 s."""
    opt = optimize.optimize_case(Case.model_validate_json(STRESS_CASE.read_text()))
    assert opt.converged, opt.reason
    assert opt.flight.summary.in_target_box
    coarse = [a for a in opt.attempts if a.strategy.startswith("10 s step: ")]
    fine = [a for a in opt.attempts if a.strategy.startswith("5 s step: ")]
    assert coarse and not any(a.success for a in coarse if "optimize" in a.strategy)
    assert fine[0].strategy == "5 s step: warm start, full bounds" and fine[0].success
    assert opt.flight.summary.injected_weight_lb == pytest.approx(36668.0, abs=20.0)


NAN_CASE = Path(__file__).parents[2] / "data" / "optimize_stress_seed1_case34_of256.json"


def test_a_stress_start_over_3g_gives_ipopt_finite_derivatives():
    """Stress preset seed 1 of 256, case 34 (95,000 ft, 6,500 ft/s, CL x 1.4: q ~ 870 psf):
    the aero force alone is over 3 g at the start, so the throttle is 0 there; its
    derivatives must be finite, or IPOPT stops at its first iterate with
    Invalid_Number_Detected in every strategy from the warm start (the case then failed)."""
    prob = table_nlp.problem()
    nom = optimize.nominal_optimum()
    case = Case.model_validate_json(NAN_CASE.read_text())
    p = table_nlp.nlp_parameters(case, nom.bias_1s)
    _, stats, _, _ = prob.solve(
        "optimize", nom.z, p, prob.bounds(THESIS_LIMITS, nom.controls), THESIS_LIMITS
    )
    assert stats["return_status"] != "Invalid_Number_Detected"
    assert stats["iter_count"] > 0
