"""NN guidance with the shipped model (sim_core/data/nn_model_default.json): it loads and
records the thesis definition's digest, flies the nominal within 0.1% of the optimum, and each
addition works."""

from pathlib import Path

import numpy as np
import pytest

from sim_core.definition import load
from sim_core.methods import pc
from sim_core.methods.nn import guidance as nn_guidance
from sim_core.methods.nn.model import load_model
from sim_core.methods.pc import GuidanceFailed
from sim_core.methods.pc.aim import aim_of
from sim_core.sim import closed_loop, flight
from sim_core.sim.case import Case

NOMINAL_OPTIMUM_LB = 50413.8  # README: the nominal optimum at 1 s (stand-in aero)


@pytest.fixture(scope="module")
def model():
    return load_model(nn_guidance.DEFAULT_MODEL_PATH)


def test_shipped_model_records_the_thesis_definition(model):
    assert model.definition_sha256 == load("thesis-tsto").digest
    assert model.meta["cases_converged"] >= 100 and model.meta["seed"] == 431
    assert model.meta["nominal_optimum_weight_lb"] == pytest.approx(NOMINAL_OPTIMUM_LB, abs=1.0)
    for net in model.nets.values():
        assert all(v < 1.0 for v in net.validation_rms[:1])  # pitch within a degree


def test_nominal_flight_within_a_tenth_of_a_percent_of_the_optimum_and_in_the_box(model):
    r = nn_guidance.fly_nn(Case(), model)
    s = r.summary
    assert s.end_reason == "meco" and s.in_target_box
    assert abs(s.injected_weight_lb - NOMINAL_OPTIMUM_LB) < 1e-3 * NOMINAL_OPTIMUM_LB
    phases = [e["phase"] for e in r.details["guidance"]]
    assert phases[0] == "net1" and phases[-1] == "retarget" and "handover" not in phases


def test_thesis_variant_reaches_orbit_near_the_optimum(model):
    r = nn_guidance.fly_nn(Case(), model, options=nn_guidance.THESIS, method="nn-thesis")
    s = r.summary
    assert r.method == "nn-thesis" and s.end_reason == "meco"
    assert abs(s.perigee_altitude_nmi - 50.0) < 0.5 and abs(s.apogee_altitude_nmi - 100.0) < 0.5
    assert abs(s.injected_weight_lb - NOMINAL_OPTIMUM_LB) < 1e-3 * NOMINAL_OPTIMUM_LB
    assert [e["phase"] for e in r.details["guidance"]][-1] == "closing"


def test_tube_distance_small_on_the_nominal_path_and_large_off_it(model):
    r = nn_guidance.fly_nn(Case(), model)
    distances = [e["domain"] for e in r.details["guidance"] if "domain" in e]
    assert len(distances) > 200 and max(distances) < 0.1  # (training samples start 0-10 s in)
    f = nn_guidance.features(Case().initial_state(), Case().planet_numbers().vector())
    far = f[:4] + np.array([0.0, 400_000.0, 0.0, 0.0])  # 400 kft above any training state
    assert model.tube.distance(far) > nn_guidance.DOMAIN_LIMIT


def test_closing_retarget_meets_the_apsides_from_ten_seconds_out(model):
    r = nn_guidance.fly_nn(Case(), model, options=nn_guidance.THESIS)
    h = r.history
    t = np.asarray(h.time_s)
    j = int(np.searchsorted(t, t[-1] - 10.0))
    x = np.r_[h.position_eci_ft[j], h.velocity_eci_fps[j], h.weight_lb[j], t[j]]
    rt = nn_guidance.retarget(x, np.radians(h.pitch_r_deg[j]), t[-1] - t[j])
    assert rt.ok and rt.iterations >= 1
    assert 5.0 < rt.duration_s < 15.0 and 25_000.0 < rt.v_meco_fps < 26_000.0
    assert 374_000.0 < rt.altitude_ft < 381_000.0


def test_far_out_of_domain_case_is_handed_to_pc_optimal():
    """A 4-sigma initial state (high, fast, shallow) that leaves the thesis' 1-sigma training
    tube: the thesis' NN drifts off (outside the box), the guard hands it to pc-optimal at
    net 1's first command (cut by the feasibility check), which takes it into the box over
    1,100 lb heavier than the predictor-corrector after 10 s of cuts did (the rule before:
    50,393 lb); the run says when and to which method."""
    model = load_model(nn_guidance.model_path("thesis-1sigma"))
    assert model.meta["sigma_scale"] == 1.0
    case = Case(altitude_gd_ft=175_000.0, velocity_r_fps=6_500.0, flight_path_r_deg=2.5)
    thesis = nn_guidance.fly_nn(case, model, options=nn_guidance.THESIS)
    assert not thesis.summary.in_target_box
    r = nn_guidance.fly_nn(case, model)
    g = r.details["guidance"]
    first = next(e for e in g if e.get("phase") == "handover")
    # the first cue: net 1's first command is cut, before the state leaves the tube
    assert first["handover_cause"] == "feasibility" and first["time_s"] == 0.0
    assert first["domain"] < nn_guidance.DOMAIN_LIMIT
    assert first["handover_to"] == "pc-optimal"
    assert first["handover_solve"]["status"] == "Solve_Succeeded"
    assert r.summary.end_reason == "meco" and r.summary.in_target_box
    assert r.summary.injected_weight_lb > 51_000.0
    assert r.details[nn_guidance.HANDOVER_KEY] == first["time_s"]


DATA = Path(__file__).parents[2] / "data"


def _state_at(r, t_s):
    """The flight's state (position, velocity, weight, time) at time t_s [s] of its history."""
    h = r.history
    j = int(np.searchsorted(np.asarray(h.time_s), t_s - 1e-6))
    return np.r_[h.position_eci_ft[j], h.velocity_eci_fps[j], h.weight_lb[j], h.time_s[j]]


def _case17_on_the_fit(model, t_s):
    """Stress case 17 flown on the nominal's pitch fit (no guard) -> (its state at t_s [s],
    the fit's pitch there [rad], the case's true parameters)."""
    case = Case.model_validate_json(
        (DATA / "nn_stress_seed1_case17_of256_handover_late_low.json").read_text()
    )
    fit_flown = nn_guidance.fly_nn(case, model, options=nn_guidance.NNOptions(domain_guard=False))
    a, b, c, d = model.pitch_fit_deg
    theta = np.radians(((a * t_s + b) * t_s + c) * t_s + d)
    return _state_at(fit_flown, t_s), theta, flight.split_parameters(case.parameters())


def test_replan_takes_pc_into_the_box_from_a_late_far_off_state(model):
    """Stress case 17 (seed 1 of 256, 4-sigma corner): flown on the nominal's pitch fit once
    net 1's commands were cut (from t = 166 s), the vehicle left the tube at t = 234 s,
    282 kft, 1 deg; the guard handed it to pc warm-started from its nominal solution
    advanced to that time, and pc failed 3 intervals in a row ("newton: line search failed;
    ipopt: Infeasible_Problem_Detected"): the way up needs 38 deg then -35 deg of pitch, far
    outside +-15 deg of that warm start. From the re-plan (the sequence's optimum from the
    state, `pc.replan`) pc flies into the box."""
    x, theta, p_true = _case17_on_the_fit(model, 234.0)
    nom = pc.nominal_solution()
    dtg = pc.guidance_interval(234.0, aim_of(Case()))
    rest = max(nom.z[1] + nom.z[3] - (234.0 + dtg), 2.0 * dtg)
    old = np.array([nom.z[2], 0.5 * rest, nom.z[2], 0.5 * rest])  # the old warm start
    with pytest.raises(GuidanceFailed, match="intervals in a row"):
        pc.pc_loop(x, theta, old, nom.c4_fps, p_true, 1.0, None)
    z, note = pc.replan(x, theta, dtg, old)
    assert note == "re-plan: sequence optimum" and np.degrees(z[0]) > 30.0
    segments, log, end = pc.pc_loop(x, theta, z, nom.c4_fps, p_true, 1.0, None)
    r = closed_loop.segments_result("nn", segments, end, p_true, None, log, 1.0, 0.0)
    assert end == "meco" and r.summary.in_target_box


def test_long_feasibility_cuts_hand_over_and_save_the_weight(model):
    """Stress case 62: from t = 90 s net 1's commands are cut by the feasibility check (more
    than 10 deg off the nominal's pitch fit) and the vehicle flies the fit open loop, inside
    net 1's tube, until the tube caught it at t = 178 s: 46,984 lb, 7,178 lb below
    pc-optimal's 54,162 lb on the case. The first cut now hands over, to pc-optimal (after
    10 s of cuts, to pc: 54,178 lb)."""
    case = Case.model_validate_json(
        (DATA / "nn_stress_seed1_case62_of256_feasibility_handover.json").read_text()
    )
    r = nn_guidance.fly_nn(case, model)
    handover = next(e for e in r.details["guidance"] if e.get("phase") == "handover")
    assert handover["handover_cause"] == "feasibility" and handover["domain"] < 1.0
    assert r.details[nn_guidance.HANDOVER_KEY] == pytest.approx(90.0)
    assert handover["handover_to"] == "pc-optimal"
    assert r.summary.in_target_box and r.summary.injected_weight_lb > 54_300.0


@pytest.mark.slow  # pc flown from t = 260 s until 3 intervals fail, ~25 s: `make test-slow`
def test_hand_over_falls_back_to_pc_when_pc_optimal_finds_no_first_law(model):
    """Stress case 17 flown on the nominal's pitch fit to t = 260 s (no guard): from there
    pc-optimal's first solve is infeasible even with wide pitch bounds, so the hand-over goes
    to the predictor-corrector from its re-plan, and says so; this late, pc cannot reach the
    box either (its inner loop fails 3 intervals in a row), which the error names."""
    x, theta, p_true = _case17_on_the_fit(model, 260.0)
    log: list[dict] = [{"phase": "handover"}]
    with pytest.raises(GuidanceFailed, match="intervals in a row"):
        nn_guidance._hand_over(x, theta, p_true, 1.0, None, aim_of(Case()), [], log)
    assert log[0]["handover_to"] == "pc"
    assert log[0]["handover_solve"]["status"] == "Infeasible_Problem_Detected"
    assert log[0]["replan"].startswith("re-plan: ")
