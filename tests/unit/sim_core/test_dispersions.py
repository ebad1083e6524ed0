"""The uncertainty model: reproducible streams, table 5.1 statistics, the dispersed atmosphere.

References: thesis table 5.1 (means and sigmas), thesis 5.1 (27-case survey), the stream
contract of the sim_core/uncertainty/dispersions.py docstring and the model of the
sim_core/uncertainty/dispersed_atmosphere.py docstring (log-normal density and temperature
fields with exponential correlation, gas-law pressure, sound speed from temperature, Gaussian
winds).
"""

import itertools
import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.special import ndtr

from sim_core.models.atmosphere.profile import ALTITUDE_GRID_FT, us76_profile
from sim_core.models.dynamics import N_SCALARS
from sim_core.sim.case import Case
from sim_core.uncertainty.dispersed_atmosphere import AtmosphereDispersion, dispersed_profile
from sim_core.uncertainty.dispersions import (
    DESCRIPTORS,
    VARIABLES,
    Dispersions,
    Distribution,
    SampledCase,
    atmosphere_table,
    sample_case,
    survey_cases,
)
from sim_core.uncertainty.parameters import REACHABLE

TABLE_5_1 = {  # thesis table 5.1: (mean, sigma)
    "altitude_gd_ft": (135_000.0, 10_000.0),
    "velocity_r_fps": (6_000.0, 125.0),
    "flight_path_r_deg": (7.5, 1.25),
    "thrust_multiplier": (1.0, 0.015),
    "cd_multiplier": (1.0, 0.10),
    "cl_multiplier": (1.0, 0.10),
    "cm_multiplier": (1.0, 0.10),
}
NO_ATMOSPHERE = Dispersions(atmosphere=AtmosphereDispersion(enabled=False))
PATH = {v: REACHABLE.canonical(v) for v in VARIABLES}  # the draw names of the seven variables
PROFILE_FIELDS = (
    "temperature_k",
    "pressure_psf",
    "density_slug_ft3",
    "speed_of_sound_fps",
    "wind_north_fps",
    "wind_east_fps",
    "wind_down_fps",
)


def _same(a: SampledCase, b: SampledCase) -> bool:
    """Bitwise equality of two sampled cases (draws, Case fields, atmosphere tables)."""
    return a.index == b.index and a.draws == b.draws and a.case.model_dump() == b.case.model_dump()


def _atmosphere_arrays(d: Dispersions, n: int, seed: int = 11) -> dict[str, np.ndarray]:
    cases = [sample_case(d, seed, k, n).case.atmosphere_profile() for k in range(n)]
    return {f: np.array([getattr(p, f) for p in cases]) for f in PROFILE_FIELDS}


# --- determinism ---------------------------------------------------------------------------


@pytest.mark.parametrize("sampling", ["random", "lhs"])
def test_case_depends_only_on_seed_and_index(sampling: str) -> None:
    d = Dispersions(sampling=sampling)
    n = 20
    forward = [sample_case(d, 7, k, n) for k in range(n)]
    backward = [sample_case(d, 7, k, n) for k in reversed(range(n))][::-1]
    shuffled_order = np.random.default_rng(0).permutation(n)
    shuffled = {int(k): sample_case(d, 7, int(k), n) for k in shuffled_order}
    for k in range(n):
        assert _same(forward[k], backward[k])
        assert _same(forward[k], shuffled[k])
        assert _same(forward[k], sample_case(d, 7, k, n))  # again: no hidden state
    # k = 5 alone, before anything else of seed 8, equals k = 5 after 0..4
    alone = sample_case(d, 8, 5, n)
    for k in range(5):
        sample_case(d, 8, k, n)
    assert _same(alone, sample_case(d, 8, 5, n))
    # different cases and different seeds differ, in every variable and in the atmosphere
    for a, b in itertools.combinations(forward[:6], 2):
        assert all(a.draws[PATH[v]] != b.draws[PATH[v]] for v in VARIABLES)
        assert a.case.atmosphere != b.case.atmosphere
    assert all(
        sample_case(d, 9, 3, n).draws[PATH[v]] != forward[3].draws[PATH[v]] for v in VARIABLES
    )


def test_atmosphere_is_the_same_in_both_sampling_modes() -> None:
    a = sample_case(Dispersions(sampling="random"), 3, 4, 10)
    b = sample_case(Dispersions(sampling="lhs"), 3, 4, 10)
    assert a.case.atmosphere == b.case.atmosphere
    assert a.draws[PATH["altitude_gd_ft"]] != b.draws[PATH["altitude_gd_ft"]]


def test_random_draws_do_not_depend_on_n_cases_or_other_variables() -> None:
    a = sample_case(NO_ATMOSPHERE, 5, 2, 10)
    b = sample_case(NO_ATMOSPHERE, 5, 2, 1000)
    assert a.draws == b.draws
    # fixing one variable leaves the others' draws untouched
    c = sample_case(
        Dispersions(
            atmosphere=NO_ATMOSPHERE.atmosphere,
            cd_multiplier=Distribution(kind="fixed", mean=1.2, sigma=0.0),
        ),
        5,
        2,
        10,
    )
    assert c.draws[PATH["cd_multiplier"]] == 1.2
    assert all(c.draws[PATH[v]] == a.draws[PATH[v]] for v in VARIABLES if v != "cd_multiplier")


def test_sampled_case_draws_feed_the_case() -> None:
    s = sample_case(Dispersions(), 1, 0, 1)
    assert set(s.draws) == set(PATH.values()) | set(DESCRIPTORS)
    for v in VARIABLES:
        assert getattr(s.case, v) == s.draws[PATH[v]]
    nominal = Case()
    assert s.case.latitude_gd_deg == nominal.latitude_gd_deg
    assert s.case.azimuth_r_deg == nominal.azimuth_r_deg
    assert s.case.weight_lb == nominal.weight_lb
    p = s.case.atmosphere_profile()
    ref = us76_profile()
    i = int(np.searchsorted(ALTITUDE_GRID_FT, 100_000.0))
    rho_pct = 100.0 * (p.density_slug_ft3[i] / ref.density_slug_ft3[i] - 1.0)
    assert s.draws["density_deviation_at_100kft_pct"] == pytest.approx(rho_pct, rel=1e-9)
    speed = np.hypot(p.wind_north_fps, p.wind_east_fps)
    assert s.draws["wind_speed_max_fps"] == pytest.approx(float(speed.max()), rel=1e-9)
    assert all(math.isfinite(s.draws[k]) for k in DESCRIPTORS)


@pytest.mark.parametrize(
    ("seed", "index", "n_cases"), [(-1, 0, 5), (0, 5, 5), (0, -1, 5), (0, 0, 0), (1.5, 0, 5)]
)
def test_bad_stream_arguments(seed: object, index: int, n_cases: int) -> None:
    with pytest.raises(ValueError):
        sample_case(Dispersions(), seed, index, n_cases)  # type: ignore[arg-type]


# --- statistics ----------------------------------------------------------------------------


def test_random_sampling_matches_table_5_1() -> None:
    n = 2000
    cases = [sample_case(NO_ATMOSPHERE, 2024, k, n) for k in range(n)]
    for v, (mu, sigma) in TABLE_5_1.items():
        x = np.array([c.draws[PATH[v]] for c in cases])
        assert abs(x.mean() - mu) < 4.0 * sigma / math.sqrt(n), v
        assert x.std(ddof=1) == pytest.approx(sigma, rel=0.10), v
    # the variables are independent
    x = np.array([[c.draws[PATH[v]] for v in VARIABLES] for c in cases])
    corr = np.corrcoef(x.T)
    assert np.max(np.abs(corr - np.eye(len(VARIABLES)))) < 4.0 / math.sqrt(n)


def test_lhs_puts_one_case_in_every_stratum() -> None:
    n = 200
    d = Dispersions(
        sampling="lhs",
        atmosphere=NO_ATMOSPHERE.atmosphere,
        cm_multiplier=Distribution(kind="uniform", mean=1, sigma=0.2),
    )
    cases = [sample_case(d, 99, k, n) for k in range(n)]
    for v in VARIABLES:
        dist = d.variable(v)
        assert dist is not None
        mean, sd = dist.center_spread()
        cdf = (
            (lambda x: ndtr((x - mean) / sd))  # noqa: B023
            if dist.distribution == "normal"
            else (lambda x: (x - mean) / (2.0 * dist.corner_step) + 0.5)  # noqa: B023
        )
        strata = sorted(int(math.floor(cdf(c.draws[PATH[v]]) * n)) for c in cases)
        assert strata == list(range(n)), v
    # and the Latin hypercube depends on the seed
    assert sample_case(d, 100, 0, n).draws != cases[0].draws


def test_clip_fixed_uniform() -> None:
    n = 500
    d = Dispersions(
        atmosphere=NO_ATMOSPHERE.atmosphere,
        altitude_gd_ft=Distribution(mean=135_000.0, sigma=10_000.0, clip_sigma=1.0),
        velocity_r_fps=Distribution(kind="fixed", mean=6100.0, sigma=50.0),
        flight_path_r_deg=Distribution(kind="uniform", mean=7.5, sigma=2.0),
    )
    cases = [sample_case(d, 4, k, n) for k in range(n)]
    h = np.array([c.draws[PATH["altitude_gd_ft"]] for c in cases])
    assert h.min() == 125_000.0 and h.max() == 145_000.0  # ~32% of draws beyond 1 sigma
    assert 0.2 < np.mean(np.abs(h - 135_000.0) == 10_000.0) < 0.45
    assert all(c.draws[PATH["velocity_r_fps"]] == 6100.0 for c in cases)
    g = np.array([c.draws[PATH["flight_path_r_deg"]] for c in cases])
    assert g.min() >= 5.5 and g.max() <= 9.5
    assert g.std() == pytest.approx(2.0 / math.sqrt(3.0), rel=0.1)  # uniform: half-width/sqrt 3
    assert Distribution(mean=1.0, sigma=0.1).to_dispersion("cd_multiplier").draw(0.0) > 0.0


# --- the dispersed atmosphere --------------------------------------------------------------


@pytest.fixture(scope="module")
def atmospheres() -> dict[str, np.ndarray]:
    return _atmosphere_arrays(Dispersions(), 300)


def test_density_and_temperature_sigma_profiles(atmospheres: dict[str, np.ndarray]) -> None:
    ref = us76_profile()
    params = AtmosphereDispersion()
    log_rho = np.log(atmospheres["density_slug_ft3"] / ref.density_slug_ft3)
    log_t = np.log(atmospheres["temperature_k"] / ref.temperature_k)
    sigma_rho = params.sigma_on_grid("density_sigma_pct")
    sigma_t = params.sigma_on_grid("temperature_sigma_pct")
    for h_ft in (0.0, 36_000.0, 100_000.0, 200_000.0, 330_000.0, 500_000.0):
        i = int(np.searchsorted(ALTITUDE_GRID_FT, h_ft))
        assert log_rho[:, i].std(ddof=1) == pytest.approx(sigma_rho[i], rel=0.2), h_ft
        assert log_t[:, i].std(ddof=1) == pytest.approx(sigma_t[i], rel=0.2), h_ft
        assert abs(log_rho[:, i].mean()) < 4.0 * sigma_rho[i] / math.sqrt(300), h_ft
        c = np.corrcoef(log_rho[:, i], log_t[:, i])[0, 1]
        assert c == pytest.approx(-0.5, abs=0.2), h_ft
    # the documented magnitudes (GRAM-like): 1-2% low, 3-5% at 30-60 km, 10-15% at 100 km
    at = {km: sigma_rho[int(np.searchsorted(ALTITUDE_GRID_FT, km * 3280.84))] for km in (0, 45)}
    assert 0.01 <= at[0] <= 0.02 and 0.03 <= at[45] <= 0.05
    assert 0.10 <= sigma_rho[int(np.searchsorted(ALTITUDE_GRID_FT, 330_000.0))] <= 0.15


def test_exponential_correlation_in_altitude(atmospheres: dict[str, np.ndarray]) -> None:
    ref = us76_profile()
    sigma_rho = AtmosphereDispersion().sigma_on_grid("density_sigma_pct")
    u = np.log(atmospheres["density_slug_ft3"] / ref.density_slug_ft3) / sigma_rho
    lag = 12  # 24,000 ft
    expected = math.exp(-lag * 2_000.0 / AtmosphereDispersion().correlation_length_ft)
    corr = np.mean([np.corrcoef(u[:, i], u[:, i + lag])[0, 1] for i in range(0, 300, 10)])
    assert corr == pytest.approx(expected, abs=0.08)
    # continuity: rms change per 2,000 ft cell as for a first-order Gauss-Markov field
    step = np.sqrt(2.0 * (1.0 - math.exp(-2_000.0 / 25_000.0)))
    assert np.std(np.diff(u, axis=1)) == pytest.approx(step, rel=0.1)


def test_gas_law_and_speed_of_sound(atmospheres: dict[str, np.ndarray]) -> None:
    ref = us76_profile()
    r_ref = ref.pressure_psf / (ref.density_slug_ft3 * ref.temperature_k)
    r = atmospheres["pressure_psf"] / (
        atmospheres["density_slug_ft3"] * atmospheres["temperature_k"]
    )
    np.testing.assert_allclose(r, np.broadcast_to(r_ref, r.shape), rtol=1e-12)
    a = ref.speed_of_sound_fps * np.sqrt(atmospheres["temperature_k"] / ref.temperature_k)
    np.testing.assert_allclose(atmospheres["speed_of_sound_fps"], a, rtol=1e-12)
    for f in ("temperature_k", "pressure_psf", "density_slug_ft3", "speed_of_sound_fps"):
        assert np.all(atmospheres[f] > 0.0) and np.all(np.isfinite(atmospheres[f]))


def test_wind_sigma_profiles(atmospheres: dict[str, np.ndarray]) -> None:
    params = AtmosphereDispersion()
    for field in ("wind_north", "wind_east", "wind_down"):
        w = atmospheres[f"{field}_fps"]
        sigma = params.sigma_on_grid(f"{field}_sigma_fps")
        for h_ft in (0.0, 36_000.0, 70_000.0, 230_000.0, 400_000.0):
            i = int(np.searchsorted(ALTITUDE_GRID_FT, h_ft))
            assert w[:, i].std(ddof=1) == pytest.approx(sigma[i], rel=0.2), (field, h_ft)
    east = params.sigma_on_grid("wind_east_sigma_fps")
    jet = east[(ALTITUDE_GRID_FT >= 30_000.0) & (ALTITUDE_GRID_FT <= 40_000.0)].max()
    meso = east[(ALTITUDE_GRID_FT >= 197_000.0) & (ALTITUDE_GRID_FT <= 262_000.0)].max()
    assert east[0] == 30.0 and 100.0 <= jet <= 150.0 and 150.0 <= meso <= 250.0


def test_profile_round_trips_through_case() -> None:
    rng = np.random.default_rng(np.random.SeedSequence(1, spawn_key=(0, 1)))
    profile = dispersed_profile(rng, AtmosphereDispersion())
    case = Case(atmosphere=atmosphere_table(profile))
    back = case.atmosphere_profile()
    for f in PROFILE_FIELDS:
        np.testing.assert_allclose(getattr(back, f), getattr(profile, f), rtol=1e-13, atol=0.0)
    for f in ("temperature_k", "speed_of_sound_fps", "wind_north_fps", "wind_east_fps"):
        assert np.array_equal(getattr(back, f), getattr(profile, f)), f  # linear channels exact
    np.testing.assert_allclose(
        case.parameters()[N_SCALARS:], profile.parameters(), rtol=1e-13, atol=1e-12
    )
    # the JSON form (ascent fly --case FILE.json) carries it too
    again = Case.model_validate_json(case.model_dump_json())
    assert again.atmosphere == case.atmosphere


def test_disabled_atmosphere_and_zero_scales() -> None:
    s = sample_case(NO_ATMOSPHERE, 1, 0, 1)
    assert s.case.atmosphere is None
    assert all(s.draws[k] == 0.0 for k in DESCRIPTORS)
    quiet = AtmosphereDispersion(
        density_sigma_scale=0, temperature_sigma_scale=0, wind_sigma_scale=0
    )
    p = dispersed_profile(np.random.default_rng(0), quiet)
    ref = us76_profile()
    np.testing.assert_allclose(p.density_slug_ft3, ref.density_slug_ft3, rtol=1e-14)
    np.testing.assert_allclose(p.pressure_psf, ref.pressure_psf, rtol=1e-14)
    assert not np.any(p.wind_east_fps)
    off = dispersed_profile(np.random.default_rng(0), AtmosphereDispersion(enabled=False))
    assert off is ref


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"altitude_gd_ft": {"mean": 135_000.0, "sigma": -1.0}}, "sigma"),
        ({"velocity_r_fps": {"mean": math.nan, "sigma": 125.0}}, "mean"),
        ({"cd_multiplier": {"kind": "lognormal", "mean": 1.0, "sigma": 0.1}}, "kind"),
        ({"cl_multiplier": {"mean": 1.0, "sigma": 0.1, "clip_sigma": 0.0}}, "clip_sigma"),
        ({"cm_multiplier": {"mean": 1.0, "sigma": 0.1, "skew": 2.0}}, "skew"),
        ({"thrust_multiplier": {"mean": 1.0}}, "sigma"),
        ({"sampling": "sobol"}, "sampling"),
        ({"seed": 3}, "seed"),
        ({"atmosphere": {"correlation_length_ft": 0.0}}, "correlation_length_ft"),
        ({"atmosphere": {"density_sigma_pct": [1.0, 2.0]}}, "density_sigma_pct"),
        ({"atmosphere": {"wind_east_sigma_fps": [-1.0] * 16}}, "wind_east_sigma_fps"),
        (
            {"atmosphere": {"density_temperature_correlation": -2}},
            "density_temperature_correlation",
        ),
        ({"atmosphere": {"gram": True}}, "gram"),
    ],
)
def test_bad_input_names_the_field(data: dict[str, object], field: str) -> None:
    with pytest.raises(ValidationError) as err:
        Dispersions.model_validate(data)
    assert field in str(err.value)


# --- the 27-case survey (thesis 5.1) -------------------------------------------------------


SURVEY = ("altitude_gd_ft", "velocity_r_fps", "flight_path_r_deg")


def test_survey_cases() -> None:
    cases = survey_cases()
    assert len(cases) == 27 and [c.index for c in cases] == list(range(27))
    grid = {(c.case.altitude_gd_ft, c.case.velocity_r_fps, c.case.flight_path_r_deg) for c in cases}
    expected = set(
        itertools.product(
            (125_000.0, 135_000.0, 145_000.0), (5875.0, 6000.0, 6125.0), (6.25, 7.5, 8.75)
        )
    )
    assert grid == expected
    assert (cases[0].case.altitude_gd_ft, cases[0].case.flight_path_r_deg) == (125_000.0, 6.25)
    assert cases[1].case.flight_path_r_deg == 7.5  # flight path angle varies fastest
    assert cases[13].case == Case()  # the nominal in the middle
    for c in cases:
        assert c.case.atmosphere is None
        assert (c.case.thrust_multiplier, c.case.cd_multiplier) == (1.0, 1.0)
        assert (c.case.cl_multiplier, c.case.cm_multiplier) == (1.0, 1.0)
        assert all(c.draws[PATH[v]] == getattr(c.case, v) for v in SURVEY)


# --- corner sampling (the stress preset's tails) --------------------------------------------


def test_corners_are_every_sign_combination_at_corner_sigma() -> None:
    d = Dispersions(sampling="corners", corner_sigma=4.0, atmosphere=NO_ATMOSPHERE.atmosphere)
    corners = [sample_case(d, 1, k, 128) for k in range(128)]
    signs = set()
    for c in corners:
        sign = []
        for v in VARIABLES:
            mean, sigma = TABLE_5_1[v]
            z = (c.draws[PATH[v]] - mean) / sigma
            assert math.isclose(abs(z), 4.0, rel_tol=1e-9), (v, z)
            sign.append(z > 0)
            assert getattr(c.case, v) == c.draws[PATH[v]]
        signs.add(tuple(sign))
    assert len(signs) == 128  # all 2^7 corners, once each
    # bit i of the index is variable i's side; corners do not depend on the seed
    assert corners[1].draws[PATH["altitude_gd_ft"]] == 175_000.0
    assert corners[2].draws[PATH["velocity_r_fps"]] == 6_500.0
    assert corners[0].draws[PATH["cm_multiplier"]] == pytest.approx(0.6)
    assert sample_case(d, 99, 37, 200).draws == corners[37].draws


def test_corner_sampling_random_draws_inside_the_box_depend_on_seed_and_index() -> None:
    d = Dispersions(sampling="corners", corner_sigma=4.0)
    a = sample_case(d, 3, 130, 200)
    assert a.draws == sample_case(d, 3, 130, 1000).draws  # not on n_cases
    assert a.draws != sample_case(d, 4, 130, 200).draws
    assert a.draws != sample_case(d, 3, 131, 200).draws
    zs = []
    for k in range(128, 200):
        c = sample_case(d, 3, k, 200)
        zs += [(c.draws[PATH[v]] - TABLE_5_1[v][0]) / TABLE_5_1[v][1] for v in VARIABLES]
    assert max(np.abs(zs)) <= 4.0 and max(np.abs(zs)) > 3.5  # inside, reaching the faces
    # the dispersed atmosphere comes from the same (k, 1) stream as in random sampling
    assert a.case.atmosphere == sample_case(Dispersions(), 3, 130, 200).case.atmosphere
    fixed = Dispersions(
        sampling="corners",
        corner_sigma=4.0,
        cd_multiplier=Distribution(kind="fixed", mean=1.1, sigma=0),
    )
    assert sample_case(fixed, 3, 5, 200).draws[PATH["cd_multiplier"]] == 1.1


def test_a_definitions_dispersed_atmosphere_is_about_its_planets_own():
    from sim_core.definition import load
    from sim_core.uncertainty.dispersions import Dispersions, sample_case

    vacuum = Case.nominal(load("simple-vacuum").definition)
    case = sample_case(Dispersions(), 1, 0, 10, nominal=vacuum).case
    profile = case.atmosphere_profile()  # a vacuum: not dispersed, no air made up
    assert case.atmosphere is None
    assert np.all(profile.density_slug_ft3 == 0.0) and np.all(profile.pressure_psf == 0.0)
    gto = Case.nominal(load("centaur-gto").definition)
    dispersed = sample_case(Dispersions(), 1, 0, 10, nominal=gto).case.atmosphere_profile()
    ratio = dispersed.density_slug_ft3 / us76_profile().density_slug_ft3
    assert np.all(np.abs(np.log(ratio)) < 2.0) and np.any(ratio != 1.0)  # US76, dispersed
