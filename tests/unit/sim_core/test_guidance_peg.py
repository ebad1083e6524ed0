"""PEG (sim_core.methods.peg: thrust, cycle, guidance): thrust integrals against quadrature of
the rocket equation, the target orbit, a cycle that does not converge, the flown variants."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from sim_core.definition import load
from sim_core.methods.peg import cycle as peg_cycle
from sim_core.methods.peg import nominal as peg_nominal
from sim_core.methods.peg import thrust as peg_thrust
from sim_core.methods.peg.guidance import PegGuidance, PegOptions, fly_peg
from sim_core.methods.table_limits import box_of
from sim_core.models import constants as C
from sim_core.models.orbit import apsides
from sim_core.models.vehicle_numbers import NO_ACCEL_LIMIT_FPS2
from sim_core.sim.case import Case
from worker.execution.methods import RunFailed, run_method

REPO = Path(__file__).resolve().parents[3]
THESIS = peg_nominal.of_case(Case())
VEHICLE = THESIS.vehicle


def accel_fps2(mass0_slug: float, t_s: float) -> float:
    """Thrust acceleration of the stage t_s after mass0: F / m(t) with m' = -F / vex while it
    is below the limit, then the limit (m' = -a_lim m / vex) -- integrated independently."""
    f, vex, a_lim = VEHICLE.thrust_lb, VEHICLE.vex_fps, VEHICLE.accel_limit_fps2
    m = mass0_slug - f / vex * t_s
    return f / m if f / m < a_lim else a_lim


@pytest.mark.parametrize(
    ("weight_lb", "burn_s"),
    [
        (304_863.0, 120.0),  # constant thrust only
        (304_863.0, 278.0),  # across the 3 g switch (~173 s)
        (100_000.0, 40.0),  # in the 3 g phase from the start
        (130_000.0, 0.5),  # a short burn just before the switch
    ],
)
def test_thrust_integrals_match_quadrature_of_the_rocket_equation(weight_lb, burn_s):
    m0 = weight_lb / C.G0_FPS2
    t1 = max(
        (m0 - VEHICLE.thrust_lb / VEHICLE.accel_limit_fps2) * VEHICLE.vex_fps / VEHICLE.thrust_lb,
        0.0,
    )
    pts = [t1] if 0.0 < t1 < burn_s else None

    def q(f):
        return quad(f, 0.0, burn_s, points=pts, epsabs=1e-10, epsrel=1e-12, limit=200)[0]

    big_l = q(lambda t: accel_fps2(m0, t))
    big_j = q(lambda t: accel_fps2(m0, t) * t)
    s_ref = q(lambda t: accel_fps2(m0, t) * (burn_s - t))  # int_0^T int_0^t a = int a (T - t)
    q_ref = q(lambda t: accel_fps2(m0, t) * t * (burn_s - t))
    ti = peg_thrust.integrals(VEHICLE, m0, burn_s)
    # 1e-8: the closed forms lose digits to cancellation for burns much shorter than tau
    for got, ref in ((ti.L, big_l), (ti.J, big_j), (ti.S, s_ref), (ti.Q, q_ref)):
        assert got == pytest.approx(ref, rel=1e-8)
    # the burn time that gives L is T (the inverse used for the time to go)
    assert peg_thrust.burn_time(VEHICLE, m0, big_l) == pytest.approx(burn_s, rel=1e-9, abs=1e-9)


def test_first_phase_delta_v_is_tsiolkovsky():
    m0 = C.WEIGHT_INITIAL_LB / C.G0_FPS2
    m_switch = VEHICLE.thrust_lb / VEHICLE.accel_limit_fps2
    t1 = (m0 - m_switch) * VEHICLE.vex_fps / VEHICLE.thrust_lb
    dv1 = peg_thrust.integrals(VEHICLE, m0, t1).L
    assert dv1 == pytest.approx(VEHICLE.vex_fps * math.log(m0 / m_switch), rel=1e-12)


@pytest.mark.parametrize("altitude_nmi", [50.5, 61.7, 80.0, 99.5])
def test_target_velocity_gives_the_target_apsides(altitude_nmi):
    tgt = THESIS.target
    radius = C.RE_MEAN_FT + altitude_nmi * C.FT_PER_NMI
    v, gamma = (float(a) for a in peg_cycle.target_velocity(tgt.as_vector(), radius, C.MU_FT3_S2))
    assert gamma > 0.0  # ascending branch
    r = np.array([radius, 0.0, 0.0])
    vel = v * np.array([math.sin(gamma), math.cos(gamma), 0.0])
    a = apsides(r, vel)
    assert a.perigee_altitude_ft / C.FT_PER_NMI == pytest.approx(50.005, abs=1e-9)
    assert a.apogee_altitude_ft / C.FT_PER_NMI == pytest.approx(100.005, abs=1e-9)


def test_first_cycle_converges_and_predicts_a_cutoff_on_the_target():
    x0 = Case().initial_state()
    g = PegGuidance(x0, PegOptions(), THESIS)
    c = g.good
    assert c is not None and c.converged and g.held == 0
    assert 240.0 < c.tgo_s < 290.0  # the nominal burn is ~276 s
    assert abs(float(np.linalg.norm(c.lam)) - 1.0) < 1e-12
    assert abs(float(c.lam @ c.lam_dot)) < 1e-9  # lambda_dot normal to lambda
    vd = c.vd
    a = apsides(c.rp, vd)
    assert a.perigee_altitude_ft / C.FT_PER_NMI == pytest.approx(50.005, abs=1e-6)
    assert a.apogee_altitude_ft / C.FT_PER_NMI == pytest.approx(100.005, abs=1e-6)


def test_a_cycle_that_does_not_converge_keeps_the_last_good_command():
    x0 = Case().initial_state()
    g = PegGuidance(x0, PegOptions(max_iterations=3), THESIS)
    good = g.good
    assert good is not None
    x1 = x0.copy()
    x1[7] = 1.0
    x1[3:6] += np.array([150.0, -200.0, 300.0])  # a jump no 3 iterations can absorb
    c = g.update(x1)
    assert not g.last.converged and g.last.iterations == 3
    assert not c.converged and g.held == 1
    assert "last good command held" in c.note
    np.testing.assert_array_equal(c.lam, good.lam)
    np.testing.assert_array_equal(c.lam_dot, good.lam_dot)
    assert c.t_lambda_s == good.t_lambda_s and c.tgo_s == pytest.approx(good.tgo_s - 1.0)
    # the next cycles start from the newest finite iterate and converge again
    x2 = x1.copy()
    x2[7] = 2.0
    for _ in range(5):
        c = g.update(x2)
        if c.converged:
            break
    assert c.converged and g.held == 0 and g.good is c


def test_both_variants_fly_the_nominal_into_the_box_near_the_optimum():
    optimum_lb = 50_413.8  # README: the nominal optimum with the stand-in aero
    for opt, max_loss_lb in ((PegOptions(), 300.0), (PegOptions(delayed=True), 100.0)):
        r = fly_peg(Case(), options=opt)
        s = r.summary
        assert r.method == opt.method
        assert s.end_reason == "meco" and s.in_target_box
        assert 0.0 < optimum_lb - s.injected_weight_lb < max_loss_lb
        g = r.details["guidance"]
        assert all(e["converged"] for e in g[1:])
        phases = [e["phase"] for e in g]
        if opt.delayed:  # the table first, PEG once q < the threshold
            k = phases.index("peg")
            assert set(phases[:k]) == {"alpha-table"}
            assert g[k]["dynamic_pressure_psf"] < opt.delay_dynamic_pressure_psf
            assert g[k - 1]["dynamic_pressure_psf"] >= opt.delay_dynamic_pressure_psf
        else:
            assert "alpha-table" not in phases


def test_a_case_that_cannot_reach_orbit_fails_with_a_reason():
    weak = Case(weight_lb=1_500_000.0)  # thrust to weight 0.24: falls back
    with pytest.raises(RunFailed) as exc:
        run_method("peg", weak)
    assert exc.value.reason.startswith("PEG: ")


@pytest.mark.parametrize("method", ["peg", "peg-delayed"])
def test_cli_fly_puts_the_nominal_in_the_box(method):
    env = dict(os.environ)
    p = subprocess.run(
        [sys.executable, "-m", "service.cli", "fly", "--method", method, "--json"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["method"] == method and out["end_reason"] == "meco" and out["in_target_box"]
    lo, hi = C.TARGET_PERIGEE_NMI
    assert lo <= out["perigee_altitude_nmi"] <= hi
    lo, hi = C.TARGET_APOGEE_NMI
    assert lo <= out["apogee_altitude_nmi"] <= hi
    assert out["held_cycles"] == 0


def test_cli_refuses_a_bad_threshold_in_one_line():
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "service.cli",
            "fly",
            "--method",
            "peg-delayed",
            "--peg-delay-dynamic-pressure-psf",
            "-1",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "--peg-delay-dynamic-pressure-psf" in p.stderr


@pytest.mark.parametrize(
    ("name", "optimum_meco_s"), [("centaur-gto", 857.2), ("simple-vacuum", 153.7)]
)
def test_what_peg_knows_of_a_definition_comes_from_it(name, optimum_meco_s):
    d = load(name).definition
    case = Case.nominal(d)
    n = peg_nominal.of_case(case)
    e = d.vehicle.engines
    assert n.vehicle.thrust_lb == e.throttle_initial * e.count * e.thrust_vacuum_lbf
    assert n.vehicle.vex_fps == e.isp_s * C.G0_FPS2
    assert d.vehicle.sensed_accel_limit_g is None  # no limit: a large finite one
    assert n.vehicle.accel_limit_fps2 == NO_ACCEL_LIMIT_FPS2
    assert n.trim_gimbal_rad == 0.0  # no trim geometry: the thrust along the body axis
    assert n.planet == case.planet_numbers()
    box = box_of(case)
    r_mean = d.planet.radius_mean_ft
    for k, radius in enumerate((n.target.perigee_radius_ft, n.target.apogee_radius_ft)):
        mid_nmi = (radius - r_mean) / C.FT_PER_NMI
        assert mid_nmi == pytest.approx(0.5 * (box.lower[k] + box.upper[k]), rel=1e-12)
    assert box.lower[2] <= n.target.altitude_gd_ft <= box.upper[2]
    # the rocket equation's burn without losses: a few percent short of the optimum's
    assert 0.9 * optimum_meco_s < n.first_guess_burn_s < optimum_meco_s
    # the compiled cycle on the definition's planet converges from that guess, onto the
    # target orbit at the predicted cutoff
    g = PegGuidance(case.initial_state(), PegOptions(), n)
    c = g.good
    assert c is not None and c.converged
    assert 0.9 * optimum_meco_s < c.tgo_s < 1.1 * optimum_meco_s
    a = apsides(c.rp, c.vd, (d.planet.mu_ft3_s2, r_mean))
    assert a.perigee_altitude_ft == pytest.approx(n.target.perigee_radius_ft - r_mean, abs=1.0)
    assert a.apogee_altitude_ft == pytest.approx(n.target.apogee_radius_ft - r_mean, abs=1.0)


def test_the_thesis_flies_the_numbers_its_definition_file_states():
    n = THESIS
    assert (n.first_guess_burn_s, n.target.altitude_gd_ft) == (280.0, 375_500.0)
    assert n.vehicle == peg_thrust.PegVehicle(
        C.THROTTLE_INITIAL * C.N_ENGINES * C.THRUST_VACUUM_LB,
        C.ISP_S * C.G0_FPS2,
        C.SENSED_ACCEL_LIMIT_G * C.G0_FPS2,
    )
    assert math.degrees(n.trim_gimbal_rad) == pytest.approx(-0.6567, abs=1e-3)
    # the same case from the shipped definition knows the same numbers
    assert peg_nominal.of_case(Case.nominal(load("thesis-tsto").definition)) == n
