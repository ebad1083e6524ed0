"""Predictor-corrector guidance (thesis 4.2): targets, recovery checks, nominal-only inner loop."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim_core.methods import pc
from sim_core.methods.pc import outer_loop, sequence
from sim_core.methods.pc.aim import aim_of
from sim_core.models import targets
from sim_core.models.atmosphere.profile import ALTITUDE_GRID_FT, us76_profile
from sim_core.sim import flight
from sim_core.sim.case import AtmosphereTable, Case

THREE_SIGMA = Case(
    thrust_multiplier=0.955,
    cd_multiplier=1.3,
    cl_multiplier=1.3,
    altitude_gd_ft=105000.0,
    velocity_r_fps=5625.0,
    flight_path_r_deg=3.75,
)
DATA = Path(__file__).resolve().parents[2] / "data"
DENSITY_FACTOR = 1.6
EAST_WIND_FPS = 150.0


def _dispersed() -> Case:
    """A case far from the nominal models: denser air, an east wind, 5% low thrust, +40% aero."""
    us = us76_profile()
    n = ALTITUDE_GRID_FT.size
    table = AtmosphereTable(
        altitude_gd_ft=ALTITUDE_GRID_FT.tolist(),
        temperature_k=us.temperature_k.tolist(),
        pressure_psf=us.pressure_psf.tolist(),
        density_slug_ft3=(us.density_slug_ft3 * DENSITY_FACTOR).tolist(),
        speed_of_sound_fps=us.speed_of_sound_fps.tolist(),
        wind_north_fps=[0.0] * n,
        wind_east_fps=[EAST_WIND_FPS] * n,
        wind_down_fps=[0.0] * n,
    )
    return Case(thrust_multiplier=0.95, cd_multiplier=1.4, cl_multiplier=1.4, atmosphere=table)


@pytest.fixture(scope="module")
def nominal():
    return pc.fly_pc(Case())


@pytest.fixture(scope="module")
def dispersed():
    return pc.fly_pc(_dispersed())


def test_nominal_pc_in_target_box(nominal):
    s = nominal.summary
    assert nominal.method == "pc"
    assert s.reached_meco and s.in_target_box
    log = nominal.details["guidance"]
    assert log[0]["time_s"] == 0.0
    assert {
        "pitch_command_deg",
        "predicted_time_to_go_s",
        "iterations",
        "solve_time_s",
        "recoveries",
    } <= set(log[0])
    # guidance schedule: 5 s intervals before 200 s, 3 s after
    dts = np.diff([e["time_s"] for e in log])
    assert np.allclose(dts[: int(200 / 5)], 5.0) and np.allclose(dts[-5:], 3.0)
    # the history is one continuous outer-loop trajectory
    assert np.all(np.diff(nominal.history.time_s) > 0.0)


def test_three_sigma_case_in_box_or_clear_failure():
    try:
        r = pc.fly_pc(THREE_SIGMA)
    except pc.GuidanceFailed as exc:
        assert exc.reason
        return
    assert r.summary.in_target_box


def test_dispersed_case_reaches_target(dispersed):
    assert dispersed.summary.in_target_box


def test_descending_branch_case_flies_into_box():
    """bench_guidance case 35 (seed 1: slow, shallow, 25% low lift): from the first interval
    Newton met the targets on the descending branch (MECO flight path angle -0.4 deg) and every
    retry restarted from the same guess, so pc gave up at t = 10 s. The descending-branch
    recovery (higher c3 guess) now puts it on the ascending branch, into the eq. 4.9 box."""
    case = Case.model_validate_json((DATA / "pc_case35_descending_branch.json").read_text())
    r = pc.fly_pc(case)
    assert r.summary.in_target_box
    first = r.details["guidance"][0]
    assert first["method"] == "newton"
    assert any("descending branch" in rec for rec in first["recoveries"])


def test_start_below_the_inner_altitude_floor_flies_into_box():
    """Stress preset case 0 (seed 1: every Table 5.1 variable at -4 sigma, dispersed
    atmosphere) starts at 95,000 ft, below the inner loop's 100,000 ft altitude floor: every
    prediction "hit the floor" at its first node, the recoveries raised the pitch into NaN
    predictions and pc gave up at t = 10 s. The floor is now the start's altitude if lower."""
    case = Case.model_validate_json((DATA / "pc_stress_corner0_low_start.json").read_text())
    assert case.altitude_gd_ft < aim_of(Case()).altitude_floor_ft
    r = pc.fly_pc(case)
    assert r.summary.in_target_box
    assert not any("altitude floor" in rec for rec in r.details["guidance"][0]["recoveries"])


@pytest.mark.slow  # flies pc's constant-aero inner loop: minutes of compiling on a cold cache
def test_shallow_centaur_start_is_solved_by_homotopy():
    """centaur-gto campaign case 10 (seed 0, 100 cases, Table 5.1 about its mission): a 9.0 deg
    start (12 nominal) on an 880 s burn. The nominal solution's pitch program sank through the
    surface in the first prediction, read as a hyperbolic orbit, the recoveries lowered the
    pitch and pc gave up at t = 10 s. The first solve is now carried from the nominal start by
    homotopy."""
    case = Case.model_validate_json(
        (DATA / "pc_centaur_gto_seed0_case10_of100_shallow_start.json").read_text()
    )
    r = pc.fly_pc(case, aero=case.aero_tables())
    assert r.summary.in_target_box
    first = r.details["guidance"][0]
    assert first["method"].startswith("homotopy")
    assert any("homotopy from the reference state: solved" in rec for rec in first["recoveries"])


LATE_S = 16.0  # failing every solve whose warm start has less time-to-go: the 3rd is under 10 s


def test_failures_due_to_close_fly_the_held_solution_to_meco(monkeypatch):
    """MAX_FAILED_INTERVALS failed intervals in a row end a flight unless the held solution is
    due to close (time-to-go under MIN_TIME_TO_GO_S): closing solves nothing more (centaur-gto
    case 76's pc-optimal failed that way at t = 875 s, 7.5 s to go)."""
    solve = outer_loop.solve_interval

    def failing_late(x, theta, dtg, z_warm, *args):
        sol = solve(x, theta, dtg, z_warm, *args)
        if dtg + z_warm[1] + z_warm[3] < LATE_S:
            return replace(sol, ok=False, reason="failed by the test")
        return sol

    monkeypatch.setattr(outer_loop, "solve_interval", failing_late)
    r = pc.fly_pc(Case())
    held = [e for e in r.details["guidance"] if any("failed by" in x for x in e["recoveries"])]
    assert len(held) == sequence.MAX_FAILED_INTERVALS
    assert held[-1]["predicted_time_to_go_s"] < sequence.MIN_TIME_TO_GO_S
    assert r.summary.end_reason == "meco"


def test_recovery_third_event_logged():
    """A c2 guess longer than the trajectory: the third-event check shortens it."""
    nom = pc.nominal_solution()
    x0 = Case().initial_state()
    guess = np.array([nom.z[0], 400.0, nom.z[2], 5.0])
    sol = pc.solve_interval(x0, float(nom.z[0]), 5.0, guess)
    assert any(r.startswith("third event not reached") for r in sol.recoveries)
    assert sol.ok
    aim = aim_of(Case())
    assert np.allclose(sol.g[:3], aim.values, atol=sequence.NEWTON_TOLERANCE * max(aim.scale))


def _rk4_nominal(x, theta0, dtg, z, p):
    """Independent integration of the event sequence with the flight model's step."""
    model = flight.pitch_model()
    mult, atm = flight.split_parameters(p)
    nodes = [np.asarray(x, dtype=float)]
    for pitch, dur, n in (
        (theta0, dtg, sequence.N_SEG1),
        (z[0], z[1], sequence.N_SEG2),
        (z[2], z[3], sequence.N_SEG3),
    ):
        for _ in range(n):
            xn, _ = model.step(nodes[-1], pitch, 1e9, mult, atm, dur / n)
            nodes.append(np.asarray(xn).ravel())
    return np.vstack(nodes)


def test_inner_loop_uses_nominal_models_only(dispersed):
    """From the dispersed flight's logged states, the inner loop's prediction is the
    nominal-model one (not the true-condition one), and its controls hit the targets on it."""
    true_p = _dispersed().parameters()
    nominal_p = Case().parameters()
    for entry in dispersed.details["guidance"][:: len(dispersed.details["guidance"]) // 4]:
        x = np.array(entry["state"])
        c1, c2, c3, t3 = entry["controls"]
        z = np.array([math.radians(c1), c2, math.radians(c3), t3])
        theta0 = math.radians(entry["pitch_command_deg"])
        dtg = entry["guidance_interval_s"]
        pred = pc.predict_states(x, theta0, dtg, z)
        ref = _rk4_nominal(x, theta0, dtg, z, nominal_p)
        true = _rk4_nominal(x, theta0, dtg, z, true_p)
        assert np.allclose(pred, ref, rtol=1e-9, atol=1e-6)
        assert not np.allclose(pred[-1], true[-1], rtol=1e-6)
        g = np.asarray(targets.TARGETS(pred[-1])).ravel()
        aim = aim_of(Case())
        assert np.all(np.abs(g[:3] - np.array(aim.values)) <= np.array(aim.scale))
