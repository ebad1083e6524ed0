"""The uncertainty model, kept apart from the physical model (RocketPy's stochastic/physical split).

`Dispersions` lists the dispersed parameters (`variables`: each a `Dispersion` of a path,
sim_core.uncertainty.marginals and sim_core.uncertainty.parameters), their `correlation` and how
the atmosphere is dispersed (`sim_core.uncertainty.dispersed_atmosphere`); `sample_case` turns it
into one frozen `Case` plus the drawn values. The default is thesis Table 5.1 (`TABLE_5_1`).

Reproducibility contract: case k's draws depend only on (seed, k) -- and on n_cases for Latin
hypercube sampling -- never on which cases were sampled before or on how many workers there are,
so every guidance method flies the same case k (thesis 5.1: paired comparison).

Draw names: a variable's canonical path (`[*]` paths: one name per element, `...[0]...`, or the
`[*]` path itself when `common`). `SampledCase.draws` holds each draw name's applied value, plus
the atmosphere DESCRIPTORS.

Streams (numpy SeedSequence):
* SeedSequence(seed, spawn_key=(k, 0)): the variables of case k (random sampling: one uniform
  per draw name, in the order of `variables` (a fixed one takes its uniform too), through the
  inverse CDF);
* SeedSequence(seed, spawn_key=(k, 1)): case k's atmosphere (same in every sampling mode): the
  Gauss-Markov fields, or with the user's own profiles the by-seed choice of file
  (`sim_core.uncertainty.atmosphere_profiles`);
* SeedSequence(seed) (the root, distinct from every child): the Latin hypercube of all n_cases
  cases (scipy.stats.qmc.LatinHypercube, scrambled, one column per draw name), row k used for
  case k. Its layout may change with the scipy version; the per-case streams only depend on
  numpy's SeedSequence and PCG64, which numpy keeps stable.

Correlation (`correlation`: draw names and their correlation matrix, symmetric, unit diagonal,
|rho| <= 1, positive semi-definite): a Gaussian copula. The correlated draws' uniforms u go to
normal scores z = Phi^-1(u), then z' = L z with L L^T = the matrix (Cholesky; a semi-definite
matrix through its eigen decomposition), then u' = Phi(z') into each marginal's inverse CDF, so
every marginal stays exact and the rank correlation follows the matrix (the linear correlation
of two normal marginals is rho itself). Under LHS the copula is applied to the hypercube's row:
the correlated columns are then no longer stratified. Corner sampling ignores it (the corners
are the box's).

Corner sampling (`sampling="corners"`, the tails): with d the number of non-fixed draw names
(every draw name in the seven-variable form, which kept a bit for a fixed variable), cases
0 .. 2^d - 1 are the corners of the box (bit i of k set: draw i at its upper side; each
variable's box, sim_core.uncertainty.marginals), so they do not depend on the seed; cases from
2^d on are drawn uniformly inside that box from stream (k, 0) (one uniform per draw name). A
campaign of fewer than 2^d cases flies the first corners only (the last variables then stay at
their lower side). More than MAX_CORNER_VARIABLES dispersed variables are refused (2^d cases
would not be flown): use random or LHS sampling.

The seven-variable form of earlier definitions (`altitude_gd_ft`, ..., `cm_multiplier`, each a
`Distribution` of kind normal, uniform or fixed with `mean`, `sigma` (uniform: the half-width)
and `clip_sigma`) is still accepted and converted on load; it samples bit for bit as before.
"""

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)
from scipy.special import ndtr, ndtri

from sim_core.models import constants as C
from sim_core.models.atmosphere.profile import ALTITUDE_GRID_FT, AtmosphereProfile, us76_profile
from sim_core.sim.case import AtmosphereTable, Case
from sim_core.uncertainty.correlation import Correlation
from sim_core.uncertainty.dispersed_atmosphere import AtmosphereDispersion, dispersed_profile
from sim_core.uncertainty.marginals import U_EPS, U_TOP, Dispersion
from sim_core.uncertainty.parameters import REACHABLE, Parameter, Registry, registry_for

__all__ = [
    "DESCRIPTORS",
    "TABLE_5_1",
    "VARIABLES",
    "AtmosphereDispersion",
    "Correlation",
    "Dispersion",
    "Dispersions",
    "Distribution",
    "SampledCase",
    "atmosphere_descriptors",
    "atmosphere_table",
    "sample_case",
    "survey_cases",
    "table_5_1",
]

MAX_CORNER_VARIABLES = 20  # corner sampling: at most 2^20 corners
STREAM_VARIABLES = 0  # spawn_key (k, 0): the variables of case k
STREAM_ATMOSPHERE = 1  # spawn_key (k, 1): atmosphere of case k

VARIABLES = (
    "altitude_gd_ft",
    "velocity_r_fps",
    "flight_path_r_deg",
    "thrust_multiplier",
    "cd_multiplier",
    "cl_multiplier",
    "cm_multiplier",
)
"""The seven-variable form's fields (thesis table 5.1), Case field names, in stream order: the
typed draw columns of the store."""
INITIAL_STATE_FIELDS = VARIABLES[:3]  # the ones whose Table 5.1 mean is the initial state


class Distribution(BaseModel):
    """A variable of the seven-variable form, in the unit of the Case field it feeds.

    normal: mean, standard deviation `sigma`; uniform: mean +- half-width `sigma`; fixed:
    always `mean`. With `clip_sigma`, draws are clipped to mean +- clip_sigma * sigma.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: Literal["normal", "uniform", "fixed"] = "normal"
    mean: float
    sigma: float = Field(ge=0.0)
    clip_sigma: float | None = Field(None, gt=0.0)

    def to_dispersion(self, field: str) -> Dispersion:
        """The same variable in the general form (bit for bit the same draws and corners)."""
        path = REACHABLE.canonical(field)
        clip = None
        if self.clip_sigma is not None:
            half = self.clip_sigma * self.sigma
            clip = (self.mean - half, self.mean + half)
        if self.kind == "fixed":
            return Dispersion(
                path=path, distribution="fixed", parameters={"value": self.mean}, clip=clip
            )
        params: dict[str, float | list[float]] = (
            {"mean": self.mean, "sigma": self.sigma}
            if self.kind == "normal"
            else {"mean": self.mean, "half_width": self.sigma}
        )
        return Dispersion(
            path=path, distribution=self.kind, parameters=params, clip=clip, corner_step=self.sigma
        )


TABLE_5_1_LEGACY = {
    "altitude_gd_ft": Distribution(mean=C.ALTITUDE_GD_INITIAL_FT, sigma=10_000.0),
    "velocity_r_fps": Distribution(mean=C.VELOCITY_R_INITIAL_FPS, sigma=125.0),
    "flight_path_r_deg": Distribution(mean=C.FLIGHT_PATH_R_INITIAL_DEG, sigma=1.25),
    "thrust_multiplier": Distribution(mean=1.0, sigma=0.015),
    "cd_multiplier": Distribution(mean=1.0, sigma=0.10),
    "cl_multiplier": Distribution(mean=1.0, sigma=0.10),
    "cm_multiplier": Distribution(mean=1.0, sigma=0.10),
}
TABLE_5_1: tuple[Dispersion, ...] = tuple(v.to_dispersion(k) for k, v in TABLE_5_1_LEGACY.items())
"""Thesis table 5.1 in the general form: normal, means the thesis 3.4.1 initial state and 100%
multipliers; sigmas altitude 10,000 ft, velocity 125 ft/s, flight path 1.25 deg, vacuum thrust
1.5%, CD/CL/CM 10% each; corners at mean +- corner_sigma * sigma."""


def table_5_1(nominal: Case) -> tuple[Dispersion, ...]:
    """Table 5.1's dispersions about a nominal case: its sigmas, the initial state's means
    from `nominal` (a definition's mission; the thesis' nominal gives `TABLE_5_1`)."""
    return tuple(
        v.model_copy(update={"mean": float(getattr(nominal, k))}).to_dispersion(k)
        if k in INITIAL_STATE_FIELDS
        else v.to_dispersion(k)
        for k, v in TABLE_5_1_LEGACY.items()
    )


@dataclass(frozen=True)
class Draw:
    """One draw name of a `Dispersions`: its variable, parameter and element index."""

    name: str
    dispersion: Dispersion
    parameter: Parameter
    element: int | None


def expand(
    variables: tuple[Dispersion, ...] | list[Dispersion], registry: Registry = REACHABLE
) -> list[Draw]:
    """The draw names of `variables` (module docstring) through `registry`, in order;
    ValueError naming the variable for an unknown path or a name drawn twice."""
    out: list[Draw] = []
    seen: set[tuple[str, int | None]] = set()
    for i, v in enumerate(variables):
        try:
            names = registry.expand(v.path, v.common)
        except ValueError as exc:
            raise ValueError(f"variables[{i}]: {exc}") from None
        for name, element in names:
            p, _ = registry.resolve(name)
            every = range(p.count) if p.count is not None and element is None else [element]
            targets = {(p.path, e) for e in every}
            if targets & seen:
                raise ValueError(f"variables[{i}]: {name!r} is dispersed twice")
            seen |= targets
            out.append(Draw(name, v, p, element))
    return out


def check_corner_variables(d: int) -> None:
    """Refuse corner sampling over more than MAX_CORNER_VARIABLES variables."""
    if d > MAX_CORNER_VARIABLES:
        raise ValueError(
            f"corner sampling: {d} dispersed variables make 2^{d} corners (at most "
            f"{MAX_CORNER_VARIABLES} variables); use sampling = 'lhs' or 'random'"
        )


def _legacy(data: Mapping[str, Any]) -> dict[str, Any]:
    """The general form of a seven-variable definition (module docstring)."""
    out = {k: v for k, v in data.items() if k not in VARIABLES}
    fields = dict(TABLE_5_1_LEGACY)
    for k in VARIABLES:
        if k in data:
            v = data[k]
            fields[k] = v if isinstance(v, Distribution) else Distribution.model_validate(v)
    out["variables"] = [fields[k].to_dispersion(k) for k in VARIABLES]
    out["corners_over_fixed"] = True
    return out


SEVEN = "the seven-variable form (Table 5.1's fields), converted to `variables` on load"


class Dispersions(BaseModel):
    """The Monte Carlo uncertainty model (module docstring): Table 5.1 by default.

    Validation resolves the paths, so derive one with
    `Dispersions.model_validate(d.model_dump() | {...})`, not `model_copy(update=...)`, which
    skips it."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    sampling: Literal["random", "lhs", "corners"] = "random"
    corner_sigma: float = Field(4.0, gt=0.0, le=8.0, description="corners: box half-width [sigma]")
    variables: list[Dispersion] = Field(
        default_factory=lambda: list(TABLE_5_1), max_length=200, description="dispersed paths"
    )
    correlation: Correlation | None = None
    corners_over_fixed: bool = Field(
        False,
        description="corners: a fixed variable keeps its bit (the seven-variable form's layout)",
    )
    atmosphere: AtmosphereDispersion = Field(default_factory=AtmosphereDispersion)
    altitude_gd_ft: Distribution | None = Field(None, exclude=True, description=SEVEN)
    velocity_r_fps: Distribution | None = Field(None, exclude=True, description=SEVEN)
    flight_path_r_deg: Distribution | None = Field(None, exclude=True, description=SEVEN)
    thrust_multiplier: Distribution | None = Field(None, exclude=True, description=SEVEN)
    cd_multiplier: Distribution | None = Field(None, exclude=True, description=SEVEN)
    cl_multiplier: Distribution | None = Field(None, exclude=True, description=SEVEN)
    cm_multiplier: Distribution | None = Field(None, exclude=True, description=SEVEN)
    _registry: Registry = PrivateAttr(REACHABLE)  # the paths' registry (bound: the vehicle's)
    _draws: list[Draw] = PrivateAttr(default_factory=list)
    # (columns, factor) of the correlated draws, as tuples: models compare their private parts
    _copula: tuple[tuple[int, ...], tuple[tuple[float, ...], ...]] | None = PrivateAttr(None)

    @model_validator(mode="before")
    @classmethod
    def _seven_variable_form(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and any(k in data for k in VARIABLES):
            if "variables" in data:
                raise ValueError(
                    f"give either variables or the seven-variable form ({', '.join(VARIABLES)})"
                )
            try:
                return _legacy(data)
            except ValidationError:
                return data  # the seven fields report the error, at their own location
        return data

    @field_validator("variables")
    @classmethod
    def _paths(cls, v: list[Dispersion]) -> list[Dispersion]:
        expand(v)  # refuses an unknown path or a parameter dispersed twice, naming the entry
        return v

    @model_validator(mode="after")
    def _resolve(self) -> "Dispersions":
        given = [k for k in VARIABLES if getattr(self, k) is not None]
        if given:  # valid fields that the general form refused (none known)
            raise ValueError(f"{given[0]}: the seven-variable form could not be converted")
        self._bind(REACHABLE)
        return self

    def bound(self, nominal: Case | None) -> "Dispersions":
        """These dispersions over the vehicle `nominal` flies (`registry_for`: its engine
        count and Isp; None, the thesis vehicle: self). ValueError naming the variable for a
        path that vehicle lacks (an engine index beyond its count)."""
        registry = registry_for(nominal)
        if registry is self._registry:
            return self
        out = self.model_copy()
        out._bind(registry)
        return out

    def _bind(self, registry: Registry) -> None:
        """Resolve the draws and the copula's columns through `registry`."""
        self._registry = registry
        self._draws = expand(self.variables, registry)
        names = [d.name for d in self._draws]
        atmos = [d.name for d in self._draws if d.parameter.target == "atmosphere"]
        if atmos and not self.atmosphere.enabled:
            raise ValueError(f"{atmos[0]} is dispersed but atmosphere.enabled is false")
        if atmos and self.atmosphere.source is not None:
            raise ValueError(f"{atmos[0]} is dispersed but the atmosphere comes from profile files")
        if self.sampling == "corners":
            check_corner_variables(len(self._corner_columns()))
        if self.correlation is not None:
            cols = []
            for i, name in enumerate(self.correlation.variables):
                try:
                    key = registry.canonical(name)
                except ValueError as exc:
                    raise ValueError(f"correlation.variables[{i}]: {exc}") from None
                if key not in names:
                    raise ValueError(
                        f"correlation.variables[{i}]: {name!r} is not a dispersed variable "
                        f"(draw names: {', '.join(names)})"
                    )
                if self._draws[names.index(key)].dispersion.is_fixed:
                    raise ValueError(f"correlation.variables[{i}]: {name!r} is fixed")
                cols.append(names.index(key))
            factor = tuple(tuple(float(x) for x in row) for row in self.correlation.factor())
            self._copula = (tuple(cols), factor)

    def draw_names(self) -> list[str]:
        """The names of the draws (module docstring), in stream order."""
        return [d.name for d in self._draws]

    def variable(self, path: str) -> Dispersion | None:
        """The variable dispersing a path (or alias), None if it is nominal."""
        key = self._registry.canonical(path)
        return next((d.dispersion for d in self._draws if d.name == key), None)

    def _corner_columns(self) -> list[int]:
        return [
            i
            for i, d in enumerate(self._draws)
            if self.corners_over_fixed or not d.dispersion.is_fixed
        ]

    def draw_parameters(self) -> list[Draw]:
        """The draws in stream order, with their variable and parameter."""
        return list(self._draws)

    def values(
        self, seed: int, index: int, n_cases: int, nominal: Case | None = None
    ) -> dict[str, float]:
        """Case `index`'s applied value of each draw name (module docstring), applied on the
        `nominal` case (default: the thesis'), over the vehicle it flies (`bound`)."""
        if (b := self.bound(nominal)) is not self:
            return b.values(seed, index, n_cases, nominal)
        return draw_values(
            self._draws,
            seed,
            index,
            n_cases,
            sampling=self.sampling,
            corner_sigma=self.corner_sigma,
            corner_columns=self._corner_columns(),
            copula=self._copula,
            atmosphere=self.atmosphere,
            nominal=nominal,
        )


@lru_cache(maxsize=8)
def _latin_hypercube(seed: int, n_cases: int, d: int) -> np.ndarray:
    """The (n_cases, d) Latin hypercube of a campaign, from SeedSequence(seed)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    from scipy.stats import qmc  # here: scipy.stats costs ~0.7 s to import

    u = qmc.LatinHypercube(d=d, rng=rng).random(n_cases)
    u.setflags(write=False)
    return u


def _stream(seed: int, index: int, n: int) -> np.ndarray:
    ss = np.random.SeedSequence(seed, spawn_key=(index, STREAM_VARIABLES))
    return np.random.default_rng(ss).random(n)


def draw_values(
    draws: list[Draw],
    seed: int,
    index: int,
    n_cases: int,
    *,
    sampling: str,
    corner_sigma: float,
    corner_columns: list[int],
    copula: tuple[tuple[int, ...], tuple[tuple[float, ...], ...]] | None = None,
    atmosphere: AtmosphereDispersion | None = None,
    nominal: Case | None = None,
) -> dict[str, float]:
    """Case `index`'s applied value of each draw (module docstring: streams, copula, corners);
    `atmosphere` gives the nominal of the atmosphere's parameters, `nominal` the Case fields'
    (default: the thesis')."""
    n = len(draws)
    if not n:
        return {}
    if sampling == "corners":
        if index < 2 ** len(corner_columns):
            side = np.full(n, -1.0)
            for bit, c in enumerate(corner_columns):
                side[c] = 1.0 if index >> bit & 1 else -1.0
        else:
            side = 2.0 * _stream(seed, index, n) - 1.0
        x = [d.dispersion.corner(float(s), corner_sigma) for d, s in zip(draws, side, strict=True)]
    else:
        u = (
            _latin_hypercube(seed, n_cases, n)[index]
            if sampling == "lhs"
            else _stream(seed, index, n)
        )
        if copula is not None:
            cols, factor = np.asarray(copula[0]), np.asarray(copula[1])
            u = u.copy()
            z = ndtri(np.clip(u[cols], U_EPS, U_TOP))
            u[cols] = ndtr(factor @ z)
        x = [d.dispersion.draw(float(ui)) for d, ui in zip(draws, u, strict=True)]
    return {
        d.name: d.dispersion.applied(xi, d.parameter.nominal_value(d.element, atmosphere, nominal))
        for d, xi in zip(draws, x, strict=True)
    }


DESCRIPTOR_ALTITUDES_FT = {"100kft": 100_000.0, "200kft": 200_000.0, "300kft": 300_000.0}
DESCRIPTORS = (
    *(f"density_deviation_at_{k}_pct" for k in DESCRIPTOR_ALTITUDES_FT),
    *(f"temperature_deviation_at_{k}_pct" for k in DESCRIPTOR_ALTITUDES_FT),
    "wind_speed_max_fps",
    "wind_speed_at_100kft_fps",
)
"""Scalar summaries of a case's atmosphere in `SampledCase.draws`: deviations from US76 [%]
at grid levels, and horizontal wind speed sqrt(north^2 + east^2) [ft/s], largest over the whole
grid and at 100,000 ft. All zero for the nominal atmosphere."""


@dataclass(frozen=True)
class SampledCase:
    """Case `index` of a campaign and what was drawn for it: `draws` holds each draw name's
    applied value (module docstring; paths, units in the name) and the atmosphere
    DESCRIPTORS."""

    index: int
    case: Case
    draws: dict[str, float]


def atmosphere_table(profile: AtmosphereProfile) -> AtmosphereTable:
    """The Case form of a profile on `ALTITUDE_GRID_FT` (`AtmosphereTable.on_grid`)."""
    return AtmosphereTable.on_grid(profile)


def atmosphere_descriptors(profile: AtmosphereProfile) -> dict[str, float]:
    """The DESCRIPTORS of a profile (deviations from US76 [%], wind speeds [ft/s])."""
    ref = us76_profile()
    out: dict[str, float] = {}
    for key, h_ft in DESCRIPTOR_ALTITUDES_FT.items():
        i = int(np.searchsorted(ALTITUDE_GRID_FT, h_ft))
        rho = profile.density_slug_ft3[i] / ref.density_slug_ft3[i]
        out[f"density_deviation_at_{key}_pct"] = float(100.0 * (rho - 1.0))
    for key, h_ft in DESCRIPTOR_ALTITUDES_FT.items():
        i = int(np.searchsorted(ALTITUDE_GRID_FT, h_ft))
        t = profile.temperature_k[i] / ref.temperature_k[i]
        out[f"temperature_deviation_at_{key}_pct"] = float(100.0 * (t - 1.0))
    speed = np.hypot(profile.wind_north_fps, profile.wind_east_fps)
    out["wind_speed_max_fps"] = float(np.max(speed))
    out["wind_speed_at_100kft_fps"] = float(
        speed[int(np.searchsorted(ALTITUDE_GRID_FT, 100_000.0))]
    )
    return out


def sample_case(
    d: Dispersions, seed: int, index: int, n_cases: int, nominal: Case | None = None
) -> SampledCase:
    """Case `index` (0 <= index < n_cases) of the campaign (d, seed): see the module docstring
    for the streams. What no variable disperses is nominal: that of `nominal` (a definition's
    nominal case, `Case.nominal`; default: the thesis', `Case()`). A draw outside the Case's
    physical ranges (or the atmosphere model's) raises pydantic's ValidationError naming the
    field (use a truncated distribution or `clip` for wide distributions)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(n_cases, bool) or not isinstance(n_cases, int | np.integer) or n_cases < 1:
        raise ValueError(f"n_cases must be a positive integer, got {n_cases!r}")
    if isinstance(index, bool) or not isinstance(index, int | np.integer):
        raise ValueError(f"index must be an integer, got {index!r}")
    if not 0 <= index < n_cases:
        raise ValueError(f"index must be in [0, n_cases = {n_cases}), got {index}")
    seed, index, n_cases = int(seed), int(index), int(n_cases)
    d = d.bound(nominal)
    draws = d.values(seed, index, n_cases, nominal)
    fields: dict[str, Any] = {}
    atmosphere: dict[str, float] = {}
    for p in d.draw_parameters():
        value, count = draws[p.name], p.parameter.count
        if count is None:
            (fields if p.parameter.target == "case" else atmosphere)[p.parameter.field] = value
            continue
        # a list-valued Case field: its nominal elements, the drawn one(s) replaced
        elements_nominal = [p.parameter.nominal_value(e, d.atmosphere) for e in range(count)]
        elements = fields.setdefault(p.parameter.field, elements_nominal)
        for e in range(count) if p.element is None else (p.element,):
            elements[e] = value
    table = None
    if d.atmosphere.enabled and (nominal is None or nominal.has_atmosphere()):
        model = d.atmosphere
        if atmosphere:
            model = AtmosphereDispersion.model_validate(model.model_dump() | atmosphere)
        ss = np.random.SeedSequence(seed, spawn_key=(index, STREAM_ATMOSPHERE))
        rng = np.random.default_rng(ss)
        source = d.atmosphere.source
        if source is None:  # about the planet's own atmosphere
            ref = None if nominal is None else nominal.atmosphere_profile()
            profile = dispersed_profile(rng, model, ref)
        else:
            altitude_ft = fields.get("altitude_gd_ft", (nominal or Case()).altitude_gd_ft)
            profile = source.case_profile(rng, index, n_cases, altitude_ft)
        table = atmosphere_table(profile)
        draws.update(atmosphere_descriptors(profile))
    else:
        draws.update(dict.fromkeys(DESCRIPTORS, 0.0))
    case = _case(nominal, fields, table)
    return SampledCase(index=index, case=case, draws=draws)


def _case(
    nominal: Case | None, fields: dict[str, float], atmosphere: AtmosphereTable | None
) -> Case:
    """The nominal case (default: the thesis') with `fields` and `atmosphere`, validated."""
    if nominal is None:
        return Case(**fields, atmosphere=atmosphere)
    base = nominal.model_dump(exclude={"atmosphere", "definition"})
    return Case(**(base | fields), atmosphere=atmosphere, definition=nominal.definition)


SURVEY_LEVELS_SIGMA = (-1.0, 0.0, 1.0)
SURVEY_FIELDS = ("altitude_gd_ft", "velocity_r_fps", "flight_path_r_deg")


def survey_cases(d: Dispersions | None = None, nominal: Case | None = None) -> list[SampledCase]:
    """The thesis 5.1 survey: initial geodetic altitude, relative velocity and relative flight
    path angle each at mean - sigma, mean, mean + sigma (means and standard deviations of the
    variables of `d`, default table 5.1; a path `d` does not disperse stays nominal), the rest
    nominal (`nominal`'s, default the thesis'), US76 atmosphere. 27 cases, altitude slowest,
    flight path fastest: index = 9 i_h + 3 i_v + i_gamma with i = 0, 1, 2 for -sigma, mean,
    +sigma (index 13 is the nominal). `draws` holds the three paths."""
    d = Dispersions() if d is None else d
    levels: list[list[float]] = []
    for field in SURVEY_FIELDS:
        v = d.variable(field)
        value = float(getattr(nominal or Case(), field))
        if v is None:
            levels.append([value] * 3)
            continue
        mean, sigma = v.center_spread()
        sigma = sigma if v.corner_step is None else v.corner_step
        levels.append([v.applied(mean + k * sigma, value) for k in SURVEY_LEVELS_SIGMA])
    out: list[SampledCase] = []
    for h in levels[0]:
        for vel in levels[1]:
            for gamma in levels[2]:
                fields = dict(zip(SURVEY_FIELDS, (h, vel, gamma), strict=True))
                case = _case(nominal, fields, None)
                draws = {REACHABLE.canonical(f): float(getattr(case, f)) for f in SURVEY_FIELDS}
                draws.update(dict.fromkeys(DESCRIPTORS, 0.0))
                out.append(SampledCase(index=len(out), case=case, draws=draws))
    return out
