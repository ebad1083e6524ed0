"""pc-optimal: the predictor-corrector whose nominal-only inner loop maximizes injected weight."""

from pathlib import Path

import numpy as np
import pytest

from sim_core.methods import pc_optimal as pco
from sim_core.methods.optimize import optimize_case
from sim_core.methods.pc import GuidanceFailed
from sim_core.methods.pc.sequence import MAX_FAILED_INTERVALS, MIN_TIME_TO_GO_S
from sim_core.methods.pc_optimal import outer_loop
from sim_core.methods.pc_optimal.inner_loop import (
    OPT_G_SCALE,
    OPT_GUESS_FPA_DEG,
    OPT_NEWTON_TOLERANCE,
    OptimalInnerLoop,
)
from sim_core.models import constants as C
from sim_core.sim import flight
from sim_core.sim.case import Case

# bench_guidance --cases 100, case 38 (seed 1, US76): a high, shallow start (143 kft, 5.3 deg)
# on which the inner NLP was infeasible at t = 0, 5, 10 s before the guess check
DESCENDING_GUESS_CASE = (
    Path(__file__).parents[2] / "data" / "bench_guidance_seed1_case38_of100.json"
)
THREE_SIGMA = Case(
    thrust_multiplier=0.955,
    cd_multiplier=1.3,
    cl_multiplier=1.3,
    altitude_gd_ft=105000.0,
    velocity_r_fps=5625.0,
    flight_path_r_deg=3.75,
)
DISPERSED = Case(thrust_multiplier=0.95, cd_multiplier=1.4, cl_multiplier=1.4)
# centaur-gto campaign case 10 (seed 0, 100 cases, Table 5.1 about its mission): a 9.0 deg start
SHALLOW_CENTAUR_CASE = (
    Path(__file__).parents[2] / "data" / "pc_centaur_gto_seed0_case10_of100_shallow_start.json"
)
LATE_S = 16.0  # failing every solve whose warm start has less time-to-go: the 3rd is under 10 s
NOMINAL_GAP_LB = 5.0


@pytest.fixture(scope="module")
def nominal_optimal():
    return pco.fly_pc_optimal(Case())


def _descending_case() -> Case:
    return Case.model_validate_json(DESCENDING_GUESS_CASE.read_text())


def test_nominal_pc_optimal_within_a_few_lb_of_the_optimum(nominal_optimal):
    s = nominal_optimal.summary
    assert nominal_optimal.method == "pc-optimal"
    assert s.reached_meco and s.in_target_box
    opt = optimize_case(Case())
    assert opt.converged and opt.flight is not None
    gap = opt.flight.summary.injected_weight_lb - s.injected_weight_lb
    assert abs(gap) < NOMINAL_GAP_LB
    log = nominal_optimal.details["guidance"]
    assert all(not e["recoveries"] for e in log)


def test_nominal_intervals_are_newton_retargeted(nominal_optimal):
    """From the nominal optimum, no interval of the nominal flight needs IPOPT: the Newton
    re-targeting meets the active ranges again (predicted end inside the shrunk ranges)."""
    il = pco.optimal_inner_loop()
    log = nominal_optimal.details["guidance"]
    assert {e["method"] for e in log} == {"newton"}
    for e in log[:: len(log) // 5]:
        t_law = e["predicted_time_to_go_s"] - e["guidance_interval_s"]
        law = np.r_[np.radians(e["law_deg"]), t_law]
        pa = np.radians(e["pitch_command_deg"])
        pb = pa + np.radians(e["pitch_rate_command_deg_s"]) * e["guidance_interval_s"]
        _, g = il.predict(np.array(e["state"]), pa, pb, e["guidance_interval_s"], law)
        tol = OPT_NEWTON_TOLERANCE
        assert np.all(g / OPT_G_SCALE >= il.lbg - tol)
        assert np.all(g / OPT_G_SCALE <= il.ubg + tol)


def test_descending_guess_is_the_cause_of_the_infeasible_case():
    """Issue 17: from the case's initial state the shifted nominal law predicts MECO past
    apogee (flight path angle below the range); IPOPT from it stops at the point of local
    infeasibility on that branch, while the guess check's pitch bias leads it to the optimum."""
    il = pco.optimal_inner_loop()
    x = _descending_case().initial_state()
    law0 = pco.nominal_law()
    dtg = 5.0
    pa, pb = (pco.law_pitch(law0[:-1], law0[-1], t) for t in (0.0, dtg))
    law = pco.shift_law(law0, dtg)
    assert il.predict(x, pa, pb, dtg, law)[1][3] < C.TARGET_FLIGHT_PATH_I_DEG[0]
    ok, _, xe, _, status = il.solve(x, pa, pb, dtg, law)
    assert not ok and status == "Infeasible_Problem_Detected"
    guess, note = pco.ascending_guess(il, x, pa, pb, dtg, law)
    assert note.startswith("guess predicted MECO FPA")
    assert il.predict(x, pa, pb, dtg, guess)[1][3] >= OPT_GUESS_FPA_DEG
    ok, sol, xe, _, status = il.solve(x, pa, pb, dtg, guess)
    assert ok, status
    g = il.predict(x, pa, pb, dtg, sol)[1] / OPT_G_SCALE
    assert np.all(g >= il.lbg - 1e-6) and np.all(g <= il.ubg + 1e-6)


def test_descending_guess_case_flies_into_the_box():
    r = pco.fly_pc_optimal(_descending_case())
    assert r.summary.reached_meco and r.summary.in_target_box
    assert any("descending branch" in rec for rec in r.details["guidance"][0]["recoveries"])


@pytest.mark.slow
def test_shallow_centaur_start_is_solved_by_homotopy():
    """From the 9.0 deg start the shifted nominal law sinks through the surface in its
    prediction; IPOPT from it and from wide bounds ran out of iterations at t = 0, 5, 10 s.
    The first solve is now carried from the nominal start by homotopy."""
    case = Case.model_validate_json(SHALLOW_CENTAUR_CASE.read_text())
    r = pco.fly_pc_optimal(case, aero=case.aero_tables())
    assert r.summary.in_target_box
    first = r.details["guidance"][0]
    assert any("homotopy from the reference state, solved" in x for x in first["recoveries"])


def test_failures_due_to_close_fly_the_held_law_to_meco(monkeypatch):
    """MAX_FAILED_INTERVALS failed intervals in a row end a flight unless the held law is due
    to close (time-to-go under MIN_TIME_TO_GO_S): closing solves nothing more (centaur-gto
    case 76 failed that way at t = 875 s, 7.5 s to go, the inner NLP infeasible)."""
    retarget, optimize = OptimalInnerLoop.retarget, outer_loop.optimize_interval

    def late(dtg, law):
        return dtg + law[-1] < LATE_S

    def failing_retarget(self, x, pa, pb, dtg, law):
        res = retarget(self, x, pa, pb, dtg, law)
        return res._replace(converged=False, status="failed by the test") if late(dtg, law) else res

    def failing_optimize(il, x, pa, pb, dtg, law, *args):
        res, recs = optimize(il, x, pa, pb, dtg, law, *args)
        return (
            (res._replace(converged=False, status="failed by the test"), recs)
            if late(dtg, law)
            else (res, recs)
        )

    monkeypatch.setattr(OptimalInnerLoop, "retarget", failing_retarget)
    monkeypatch.setattr(outer_loop, "optimize_interval", failing_optimize)
    r = pco.fly_pc_optimal(Case())
    held = [e for e in r.details["guidance"] if any("failed by" in x for x in e["recoveries"])]
    assert len(held) == MAX_FAILED_INTERVALS
    assert held[-1]["predicted_time_to_go_s"] < MIN_TIME_TO_GO_S
    assert r.summary.end_reason == "meco"


def test_three_sigma_pc_optimal_in_box_or_clear_failure():
    try:
        r = pco.fly_pc_optimal(THREE_SIGMA)
    except GuidanceFailed as exc:
        assert exc.reason
        return
    assert r.summary.in_target_box


def test_pc_optimal_inner_loop_is_nominal(nominal_optimal):
    """The inner loop's prediction from a logged state equals the nominal-model integration
    of the same pitch law (held-pitch steps, fine step) closely, and differs from the
    dispersed-model one."""
    x = np.array(nominal_optimal.details["guidance"][10]["state"])
    law = pco.nominal_law()
    x_pred, _ = pco.optimal_inner_loop().predict(x, law[0], law[0], 0.0, law)
    model = flight.pitch_model()
    fine = 0.25
    ends = []
    for p in (Case().parameters(), DISPERSED.parameters()):
        mult, atm = flight.split_parameters(p)
        xk = x.copy()
        n = round(law[-1] / fine)
        h = law[-1] / n
        for k in range(n):
            pitch = pco.law_pitch(law[:-1], law[-1], (k + 0.5) * h)
            xk = np.asarray(model.step(xk, pitch, 1e9, mult, atm, h)[0]).ravel()
        ends.append(xk)
    nominal_miss = abs(ends[0][6] - x_pred[6])
    true_miss = abs(ends[1][6] - x_pred[6])
    assert nominal_miss < 0.1 * true_miss


def test_flights_do_not_depend_on_the_previous_one(nominal_optimal):
    """The inner loop's multipliers and Hessian are reset at every flight (determinism)."""
    pco.fly_pc_optimal(_descending_case())
    again = pco.fly_pc_optimal(Case())
    assert again.summary.injected_weight_lb == nominal_optimal.summary.injected_weight_lb
