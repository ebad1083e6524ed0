"""NN guidance with the shipped model (sim_core/data/nn_model_default.json): it loads for this
sim_core version, flies the nominal within 0.1% of the optimum, and each addition works."""

from pathlib import Path

import numpy as np
import pytest

import sim_core
from sim_core.methods.nn import guidance as nn_guidance
from sim_core.methods.nn.model import load_model
from sim_core.sim.case import Case

NOMINAL_OPTIMUM_LB = 50413.8  # README: the nominal optimum at 1 s (stand-in aero)


@pytest.fixture(scope="module")
def model():
    return load_model(nn_guidance.DEFAULT_MODEL_PATH)


def test_shipped_model_matches_this_sim_core(model):
    raw_version = model.to_json()["sim_core_version"]
    assert raw_version == sim_core.__version__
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
    assert phases[0] == "net1" and phases[-1] == "retarget" and "pc" not in phases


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
    f = nn_guidance.features(Case().initial_state())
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


def test_far_out_of_domain_case_is_handed_to_the_predictor_corrector():
    """A 4-sigma initial state (high, fast, shallow) that leaves the thesis' 1-sigma training
    tube: the thesis' NN drifts off (outside the box), the guard hands it to the
    predictor-corrector, which takes it into the box; the run says when."""
    model = load_model(nn_guidance.model_path("thesis-1sigma"))
    assert model.meta["sigma_scale"] == 1.0
    case = Case(altitude_gd_ft=175_000.0, velocity_r_fps=6_500.0, flight_path_r_deg=2.5)
    thesis = nn_guidance.fly_nn(case, model, options=nn_guidance.THESIS)
    assert not thesis.summary.in_target_box
    r = nn_guidance.fly_nn(case, model)
    g = r.details["guidance"]
    first = next(e for e in g if e.get("phase") == "pc")
    assert first["domain"] > nn_guidance.DOMAIN_LIMIT and first["time_s"] > 0.0
    assert r.summary.end_reason == "meco" and r.summary.in_target_box
    assert r.details[nn_guidance.HANDOVER_KEY] == first["time_s"]


DATA = Path(__file__).parents[2] / "data"


@pytest.mark.parametrize(
    ("name", "found"),
    [
        # t = 156 s, above the target altitude and climbing: the optima of the sequence found
        # from there dive onto the target altitude (descending branch); pc's descending-branch
        # recovery takes it across
        ("nn_stress_seed1_case31_of256_handover_descending.json", "descending branch"),
        # t = 234 s, 282 kft, 1 deg: the way up needs 38 deg of pitch then -35 deg, far
        # outside +-15 deg of the nominal's last pitch, the old warm start
        ("nn_stress_seed1_case17_of256_handover_late_low.json", "sequence optimum"),
    ],
)
def test_late_handover_replans_and_flies_into_the_box(model, name, found):
    """Stress preset cases (seed 1 of 256, 4-sigma corners): the domain guard handed the
    flight to pc late, and pc, warm-started from its nominal solution advanced to that time,
    failed 3 intervals in a row ("newton: line search failed; ipopt: Infeasible_Problem_
    Detected"). pc now starts from the event sequence's optimum from the hand-over state."""
    case = Case.model_validate_json((DATA / name).read_text())
    r = nn_guidance.fly_nn(case, model)
    handover = next(e for e in r.details["guidance"] if e.get("phase") == "pc")
    assert handover["time_s"] > 150.0 and found in handover["replan"]
    assert r.summary.end_reason == "meco" and r.summary.in_target_box
