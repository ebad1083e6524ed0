"""The general form of the dispersions (sim_core.uncertainty.dispersions, .marginals,
.parameters): every distribution by name matches scipy.stats, apply modes, paths refused or
expanded, the Gaussian copula keeps the marginals exact, corners over any number of
variables, the atmosphere's parameters dispersed."""

import math

import numpy as np
import pytest
import scipy.stats
from pydantic import ValidationError

from sim_core.sim.case import Case
from sim_core.uncertainty.dispersions import (
    MAX_CORNER_VARIABLES,
    Dispersions,
    check_corner_variables,
    draw_values,
    expand,
    sample_case,
)
from sim_core.uncertainty.marginals import Dispersion
from sim_core.uncertainty.parameters import Parameter, Registry

N = 1500
NO_ATM = {"enabled": False}
AZ = "mission.initial_state.azimuth_r_deg"


def _d(**kw: object) -> Dispersions:
    return Dispersions.model_validate({"atmosphere": NO_ATM} | kw)


def _var(path: str, distribution: str, **parameters: object) -> dict[str, object]:
    return {"path": path, "distribution": distribution, "parameters": parameters}


def _column(d: Dispersions, name: str, n: int = N, seed: int = 3) -> np.ndarray:
    return np.array([d.values(seed, k, n)[name] for k in range(n)])


MARGINALS = [
    (_var(AZ, "normal", mean=92.7, sigma=0.5), scipy.stats.norm(92.7, 0.5)),
    (
        _var(AZ, "truncnorm", mean=92.7, sigma=0.5, low=92.2, high=93.7),
        scipy.stats.truncnorm(-1.0, 2.0, loc=92.7, scale=0.5),
    ),
    (_var(AZ, "uniform", low=92.0, high=93.0), scipy.stats.uniform(92.0, 1.0)),
    (_var(AZ, "uniform", mean=92.5, half_width=0.5), scipy.stats.uniform(92.0, 1.0)),
    (
        _var(AZ, "triang", low=92.0, mode=92.2, high=93.0),
        scipy.stats.triang(0.2, loc=92.0, scale=1.0),
    ),
    (_var(AZ, "lognorm", s=0.01, scale=92.7), scipy.stats.lognorm(0.01, scale=92.7)),
    (_var(AZ, "beta", a=2.0, b=5.0, loc=92.0, scale=2.0), scipy.stats.beta(2, 5, 92.0, 2.0)),
]


@pytest.mark.parametrize(("var", "ref"), MARGINALS, ids=lambda v: str(v)[:40])
@pytest.mark.parametrize("sampling", ["random", "lhs"])
def test_each_distribution_is_scipys(var: dict, ref: object, sampling: str) -> None:
    x = _column(_d(variables=[var], sampling=sampling), AZ)
    assert scipy.stats.kstest(x, ref.cdf).pvalue > 1e-3  # type: ignore[attr-defined]
    if sampling == "lhs":  # one draw per stratum of the CDF
        strata = np.sort(np.floor(ref.cdf(x) * N).astype(int))  # type: ignore[attr-defined]
        assert np.array_equal(strata, np.arange(N))


def test_choice_with_weights_and_fixed() -> None:
    d = _d(
        variables=[
            _var(AZ, "choice", values=[90.0, 92.7, 95.0], weights=[1.0, 2.0, 1.0]),
            _var("mission.initial_state.latitude_gd_deg", "fixed", value=30.0),
        ]
    )
    x = _column(d, AZ)
    counts = [np.sum(x == v) for v in (90.0, 92.7, 95.0)]
    assert sum(counts) == N
    assert scipy.stats.chisquare(counts, [N / 4, N / 2, N / 4]).pvalue > 1e-3
    case = sample_case(d, 3, 0, 1).case
    assert case.latitude_gd_deg == 30.0 and case.azimuth_r_deg in (90.0, 92.7, 95.0)


def test_apply_value_add_multiply_on_the_nominal() -> None:
    nominal = Case()
    d = _d(
        variables=[
            _var(AZ, "fixed", value=1.5) | {"apply": "add"},
            _var("vehicle.mass_initial_lb", "fixed", value=0.98) | {"apply": "multiply"},
            _var("longitude_deg", "fixed", value=280.0),  # a Case field name is an alias
        ]
    )
    s = sample_case(d, 1, 0, 1)
    assert s.case.azimuth_r_deg == nominal.azimuth_r_deg + 1.5
    assert s.case.weight_lb == nominal.weight_lb * 0.98
    assert s.case.longitude_deg == 280.0
    assert s.draws[AZ] == s.case.azimuth_r_deg
    assert s.draws["vehicle.mass_initial_lb"] == s.case.weight_lb
    assert "mission.initial_state.longitude_deg" in s.draws  # stored under its path
    assert s.case.altitude_gd_ft == nominal.altitude_gd_ft  # not dispersed: nominal


def test_atmosphere_parameters_are_dispersed_per_case() -> None:
    d = Dispersions.model_validate(
        {
            "variables": [
                _var(
                    "atmosphere.density_sigma_scale",
                    "choice",
                    values=[0.0, 2.0],
                    weights=[1.0, 1.0],
                )
            ]
        }
    )
    quiet = [
        s
        for s in (sample_case(d, 2, k, 20) for k in range(20))
        if s.draws["atmosphere.density_sigma_scale"] == 0.0
    ]
    loud = [
        s
        for s in (sample_case(d, 2, k, 20) for k in range(20))
        if s.draws["atmosphere.density_sigma_scale"] == 2.0
    ]
    assert quiet and loud
    assert all(s.draws["density_deviation_at_200kft_pct"] == 0.0 for s in quiet)
    assert max(abs(s.draws["density_deviation_at_200kft_pct"]) for s in loud) > 1.0
    with pytest.raises(ValidationError, match="atmosphere.enabled is false"):
        _d(variables=[_var("atmosphere.wind_sigma_scale", "fixed", value=2.0)])


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (
            {"variables": [_var("vehicle.engines[*].exit_area_ft2", "normal", mean=1, sigma=1)]},
            "variables[0]: unknown path 'vehicle.engines[*].exit_area_ft2'",
        ),
        (
            {"variables": [_var("mission.initial_state.azimuth_deg", "normal", mean=1, sigma=1)]},
            "unknown path",
        ),
        ({"variables": [_var(AZ, "gamma", a=1.0)]}, "distribution"),
        ({"variables": [_var(AZ, "normal", mean=92.7)]}, "normal takes parameters"),
        ({"variables": [_var(AZ, "normal", mean=92.7, sigma=-1.0)]}, "sigma must be >= 0"),
        ({"variables": [_var(AZ, "triang", low=1.0, mode=3.0, high=2.0)]}, "mode must be"),
        ({"variables": [_var(AZ, "lognorm", s=-1.0, scale=1.0)]}, "scipy.stats gives no"),
        ({"variables": [_var(AZ, "beta", a=0.0, b=1.0)]}, "scipy.stats gives no"),
        ({"variables": [_var(AZ, "choice", values=[1.0], weights=[0.0])]}, "weights"),
        (
            {
                "variables": [
                    _var(AZ, "fixed", value=1.0),
                    _var("azimuth_r_deg", "fixed", value=2.0),
                ]
            },
            "variables[1]: 'mission.initial_state.azimuth_r_deg' is dispersed twice",
        ),
        ({"variables": [_var(AZ, "fixed", value=1.0) | {"common": True}]}, "common applies"),
        ({"variables": [_var(AZ, "normal", mean=1.0, sigma=1.0) | {"apply": "power"}]}, "apply"),
    ],
)
def test_bad_variables_are_refused_naming_the_entry(body: dict, needle: str) -> None:
    with pytest.raises(ValidationError) as err:
        _d(**body)
    assert needle in str(err.value), str(err.value)


TWO = [
    _var("vehicle.thrust_multiplier", "normal", mean=1.0, sigma=0.015),
    _var("vehicle.mass_initial_lb", "normal", mean=1.0, sigma=0.01) | {"apply": "multiply"},
]
NAMES = ["vehicle.thrust_multiplier", "vehicle.mass_initial_lb"]


@pytest.mark.parametrize(
    ("matrix", "needle"),
    [
        ([[1.0, 0.5], [0.4, 1.0]], "not symmetric"),
        ([[1.0, 1.2], [1.2, 1.0]], "|rho| > 1"),
        ([[0.9, 0.5], [0.5, 1.0]], "correlation.matrix[0][0] must be 1"),
        ([[1.0, 0.5], [0.5]], "2 x 2"),
    ],
)
def test_bad_correlation_matrices_are_refused(matrix: list, needle: str) -> None:
    with pytest.raises(ValidationError) as err:
        _d(variables=TWO, correlation={"variables": NAMES, "matrix": matrix})
    assert needle in str(err.value)


def test_a_matrix_not_positive_semi_definite_is_refused() -> None:
    three = [*TWO, _var(AZ, "normal", mean=92.7, sigma=0.5)]
    m = [[1.0, 0.9, -0.9], [0.9, 1.0, 0.9], [-0.9, 0.9, 1.0]]  # each |rho| <= 1, jointly none
    with pytest.raises(ValidationError, match="not positive semi-definite"):
        _d(variables=three, correlation={"variables": [*NAMES, AZ], "matrix": m})
    with pytest.raises(ValidationError, match=r"correlation.variables\[1\]: .* not a dispersed"):
        _d(variables=TWO, correlation={"variables": [NAMES[0], AZ], "matrix": [[1, 0], [0, 1]]})


@pytest.mark.parametrize("sampling", ["random", "lhs"])
def test_the_copula_correlates_and_keeps_the_marginals(sampling: str) -> None:
    lognormal = _var(AZ, "lognorm", s=0.01, scale=92.7)
    rho = 0.6
    m = [[1.0, rho, 0.0], [rho, 1.0, -0.5], [0.0, -0.5, 1.0]]
    d = _d(
        variables=[*TWO, lognormal],
        sampling=sampling,
        correlation={"variables": ["thrust_multiplier", "weight_lb", AZ], "matrix": m},
    )
    t, w, az = (_column(d, n) for n in [*NAMES, AZ])
    w_nominal = Case().weight_lb
    assert scipy.stats.kstest(t, scipy.stats.norm(1.0, 0.015).cdf).pvalue > 1e-3
    assert scipy.stats.kstest(w / w_nominal, scipy.stats.norm(1.0, 0.01).cdf).pvalue > 1e-3
    assert scipy.stats.kstest(az, scipy.stats.lognorm(0.01, scale=92.7).cdf).pvalue > 1e-3
    # two normal marginals: their linear correlation is rho (Fisher z, 99.9% interval)
    half = 3.29 / math.sqrt(N - 3)
    assert abs(math.atanh(np.corrcoef(t, w)[0, 1]) - math.atanh(rho)) < half
    z = scipy.stats.norm.ppf(scipy.stats.lognorm(0.01, scale=92.7).cdf(az))
    assert abs(math.atanh(np.corrcoef(w, z)[0, 1]) - math.atanh(-0.5)) < half
    assert abs(math.atanh(np.corrcoef(t, z)[0, 1])) < half
    # a case still depends on (seed, k) only
    again = Dispersions.model_validate(d.model_dump())  # as stored and loaded
    assert again == d and again.values(3, 17, N) == d.values(3, 17, N)


def test_a_semi_definite_matrix_gives_identical_normal_scores() -> None:
    d = _d(variables=TWO, correlation={"variables": NAMES, "matrix": [[1, 1], [1, 1]]})
    t, w = (_column(d, n, 200) for n in NAMES)
    assert np.allclose((t - 1.0) / 0.015, (w / Case().weight_lb - 1.0) / 0.01, atol=1e-6)


def test_corners_over_any_number_of_variables() -> None:
    four = [
        _var(AZ, "uniform", low=90.0, high=95.0),
        _var("latitude_gd_deg", "fixed", value=28.5),  # no bit: 2^3 corners
        _var("weight_lb", "normal", mean=300_000.0, sigma=1_000.0),
        _var("cd_multiplier", "triang", low=0.8, mode=1.0, high=1.3),
    ]
    d = _d(variables=four, sampling="corners", corner_sigma=3.0)
    corners = [d.values(5, k, 16) for k in range(8)]
    assert len({tuple(c.values()) for c in corners}) == 8
    tail = scipy.stats.norm.cdf(-3.0)  # the quantiles of +-3 sigma, any distribution
    assert sorted({c[AZ] for c in corners}) == pytest.approx([90.0 + 5 * tail, 95 - 5 * tail])
    cd = scipy.stats.triang(0.4, loc=0.8, scale=0.5)
    assert sorted({c["aero.cd_multiplier"] for c in corners}) == pytest.approx(
        [cd.ppf(tail), cd.ppf(1 - tail)]
    )
    w = sorted({c["vehicle.mass_initial_lb"] for c in corners})
    assert w == pytest.approx([297_000.0, 303_000.0], rel=1e-12)  # ppf(Phi(+-3))
    assert all(c["mission.initial_state.latitude_gd_deg"] == 28.5 for c in corners)
    assert corners[1][AZ] > 94.9 and corners[0][AZ] < 90.1  # bit 0: the first variable
    inside = d.values(5, 9, 16)  # beyond the corners: inside the box
    assert corners[0][AZ] < inside[AZ] < corners[1][AZ] and inside not in corners


def test_too_many_corner_variables_are_refused() -> None:
    variables = [
        _var(p, "normal", mean=0.0, sigma=0.01) | {"apply": "add"}
        for p in (
            "latitude_gd_deg",
            "longitude_deg",
            "altitude_gd_ft",
            "velocity_r_fps",
            "azimuth_r_deg",
            "flight_path_r_deg",
            "weight_lb",
            "thrust_multiplier",
            "cd_multiplier",
            "cl_multiplier",
            "cm_multiplier",
            "atmosphere.density_sigma_scale",
            "atmosphere.temperature_sigma_scale",
            "atmosphere.wind_sigma_scale",
            "atmosphere.correlation_length_ft",
            "atmosphere.wind_correlation_length_ft",
            "atmosphere.density_temperature_correlation",
        )
    ]
    d = Dispersions.model_validate({"variables": variables, "sampling": "corners"})
    assert len(d.values(1, 0, 1)) == 17  # every scalar path: 2^17 corners, accepted
    check_corner_variables(MAX_CORNER_VARIABLES)
    isp = _var("vehicle.engines[*].isp_s", "normal", mean=0.0, sigma=1.0) | {"apply": "add"}
    with pytest.raises(ValidationError, match="21 dispersed variables make 2\\^21 corners"):
        Dispersions.model_validate({"variables": [*variables, isp], "sampling": "corners"})
    isp_common = isp | {"common": True}  # one draw for the four engines: 18 corners
    d = Dispersions.model_validate({"variables": [*variables, isp_common], "sampling": "corners"})
    assert len(d.values(1, 0, 1)) == 18


# --- [*] over a list: the registry mechanism (own nominals per element) ---------------------

ENGINES = Registry(
    [
        Parameter(
            "vehicle.engines[*].isp_s",
            "case",
            "cd_multiplier",
            count=4,
            nominal=(346.8, 346.8, 346.8, 340.0),
        ),
        Parameter("vehicle.thrust_multiplier", "case", "thrust_multiplier", nominal=1.0),
    ]
)


def _engine_draws(var: dict, sampling: str = "random", n: int = 400) -> list[dict[str, float]]:
    draws = expand([Dispersion.model_validate(var)], ENGINES)
    cols = list(range(len(draws)))
    return [
        draw_values(draws, 9, k, n, sampling=sampling, corner_sigma=2.0, corner_columns=cols)
        for k in range(n)
    ]


def test_star_gives_one_draw_per_element() -> None:
    var = _var("vehicle.engines[*].isp_s", "normal", mean=1.0, sigma=0.01) | {"apply": "multiply"}
    rows = _engine_draws(var)
    assert list(rows[0]) == [f"vehicle.engines[{i}].isp_s" for i in range(4)]
    x = np.array([list(r.values()) for r in rows])
    nominal = np.array([346.8, 346.8, 346.8, 340.0])
    assert np.allclose((x / nominal).mean(axis=0), 1.0, atol=0.003)
    assert np.max(np.abs(np.corrcoef(x.T) - np.eye(4))) < 0.2  # independent draws
    corners = _engine_draws(var, "corners", 16)
    assert len({tuple(c.values()) for c in corners}) == 16  # 2^4 corners


def test_common_gives_one_draw_for_every_element() -> None:
    var = _var("vehicle.engines[*].isp_s", "normal", mean=0.0, sigma=2.0) | {
        "apply": "add",
        "common": True,
    }
    rows = _engine_draws(var)
    assert list(rows[0]) == ["vehicle.engines[*].isp_s"]
    draws = expand([Dispersion.model_validate(var)], ENGINES)
    assert draws[0].element is None
    one = _engine_draws(_var("vehicle.engines[2].isp_s", "fixed", value=1.0) | {"apply": "add"})
    assert one[0] == {"vehicle.engines[2].isp_s": 347.8}  # [i]: one element, its nominal
    with pytest.raises(ValueError, match="index 4 out of range"):
        expand(
            [Dispersion.model_validate(_var("vehicle.engines[4].isp_s", "fixed", value=1))], ENGINES
        )
    with pytest.raises(ValueError, match="dispersed twice"):
        expand(
            [
                Dispersion.model_validate(var),
                Dispersion.model_validate(_var("vehicle.engines[1].isp_s", "fixed", value=1)),
            ],
            ENGINES,
        )
    with pytest.raises(ValueError, match="is not a list"):
        expand(
            [Dispersion.model_validate(_var("vehicle.thrust_multiplier[0]", "fixed", value=1))],
            ENGINES,
        )


def test_engine_isp_is_dispersed_over_the_flown_vehicles_engines() -> None:
    """`vehicle.engines[*].isp_s` has as many elements as the flown vehicle has engines, each
    about its own Isp (centaur-gto: one RL10C-1 at 449.7 s, not the thesis' four at 346.8 s);
    an engine it lacks is refused at campaign validation, naming the dispersions."""
    from sim_core.definition import load
    from sim_core.uncertainty.dispersions import Dispersions, sample_case
    from worker.campaign import CampaignDefinition

    gto = Case.nominal(load("centaur-gto").definition)
    var = _var("vehicle.engines[*].isp_s", "normal", mean=1.0, sigma=0.005) | {"apply": "multiply"}
    d = Dispersions.model_validate({"variables": [var]})
    thesis = sample_case(d, 3, 0, 10)
    assert [k for k in thesis.draws if "isp" in k] == [
        f"vehicle.engines[{i}].isp_s" for i in range(4)
    ]
    rows = [sample_case(d, 3, k, 200, nominal=gto) for k in range(200)]
    assert [k for k in rows[0].draws if "isp" in k] == ["vehicle.engines[0].isp_s"]
    isp = np.array([r.case.engine_isp_s for r in rows])
    assert isp.shape == (200, 1)
    assert abs(isp.mean() / 449.7 - 1.0) < 0.002 and 0.003 < isp.std() / 449.7 < 0.007
    flow = [r.case.vehicle_numbers().flow_ratio for r in rows[:2]]
    assert flow[0] != flow[1]  # each case flies its own Isp
    one = Dispersions.model_validate(
        {"variables": [_var("vehicle.engines[3].isp_s", "fixed", value=1.0) | {"apply": "add"}]}
    )
    with pytest.raises(ValueError, match="index 3 out of range \\(it has 1 elements\\)"):
        one.bound(gto)
    with pytest.raises(ValidationError) as err:
        CampaignDefinition.model_validate(
            {"vehicle": "centaur-gto", "methods": ["pc"], "dispersions": one.model_dump()}
        )
    assert err.value.errors()[0]["loc"] == ("dispersions",)
    assert "index 3 out of range" in str(err.value)
