"""The uncertainty model, kept apart from the physical model (RocketPy's stochastic/physical split).

`Dispersions` says how each Monte Carlo variable of thesis table 5.1 is distributed (and how the
atmosphere is dispersed, `sim_core.uncertainty.dispersed_atmosphere`); `sample_case` turns it
into one frozen `Case` plus the drawn values. Reproducibility contract: case k's draws depend only
on (seed, k) -- and on n_cases for Latin hypercube sampling -- never on which cases were sampled
before or on how many workers there are, so every guidance method flies the same case k
(thesis 5.1: paired comparison).

Streams (numpy SeedSequence):
* SeedSequence(seed, spawn_key=(k, 0)): the scalar variables of case k (random sampling: one
  uniform per variable, in the order of `VARIABLES`, through the inverse CDF);
* SeedSequence(seed, spawn_key=(k, 1)): case k's atmosphere (same in both sampling modes);
* SeedSequence(seed) (the root, distinct from every child): the Latin hypercube of all n_cases
  cases (scipy.stats.qmc.LatinHypercube, scrambled), row k used for case k. Its layout may
  change with the scipy version; the per-case streams only depend on numpy's SeedSequence and
  PCG64, which numpy keeps stable.

Corner sampling (`sampling="corners"`, the tails): cases 0 .. 2^7 - 1 are the corners of the
box mean +- corner_sigma * sigma of the seven VARIABLES (bit i of k set: variable i at the
upper side, bit 0 the altitude; a fixed variable stays at its mean), so they do not depend on
the seed; cases from 2^7 on are drawn uniformly inside that box from stream (k, 0). The
atmosphere is dispersed as in the other modes, from stream (k, 1).
"""

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.special import ndtr, ndtri
from scipy.stats import qmc

from sim_core.models import constants as C
from sim_core.models.atmosphere.profile import ALTITUDE_GRID_FT, AtmosphereProfile, us76_profile
from sim_core.sim.case import AtmosphereTable, Case
from sim_core.uncertainty.dispersed_atmosphere import AtmosphereDispersion, dispersed_profile

__all__ = [
    "DESCRIPTORS",
    "VARIABLES",
    "AtmosphereDispersion",
    "Distribution",
    "Dispersions",
    "SampledCase",
    "atmosphere_descriptors",
    "atmosphere_table",
    "sample_case",
    "survey_cases",
]

N_CORNERS = 2**7  # corners of the seven VARIABLES (sampling="corners")
U_EPS = 2.0**-54  # keeps a uniform draw inside (0, 1) for the inverse normal CDF (+-8.2 sigma)
STREAM_VARIABLES = 0  # spawn_key (k, 0): scalar variables of case k
STREAM_ATMOSPHERE = 1  # spawn_key (k, 1): atmosphere of case k


class Distribution(BaseModel):
    """One dispersed variable, in the unit of the Case field it feeds.

    normal: mean, standard deviation `sigma`; uniform: mean +- half-width `sigma`; fixed:
    always `mean`. With `clip_sigma`, draws are clipped to mean +- clip_sigma * sigma.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: Literal["normal", "uniform", "fixed"] = "normal"
    mean: float
    sigma: float = Field(ge=0.0)
    clip_sigma: float | None = Field(None, gt=0.0)

    def ppf(self, u: float) -> float:
        """The value at cumulative probability u in (0, 1) (inverse CDF), then clipped."""
        if self.kind == "fixed":
            return float(self.mean)
        u = min(max(float(u), U_EPS), 1.0 - U_EPS)
        if self.kind == "normal":
            x = self.mean + self.sigma * float(ndtri(u))
        else:
            x = self.mean + self.sigma * (2.0 * u - 1.0)
        if self.clip_sigma is not None:
            half = self.clip_sigma * self.sigma
            x = min(max(x, self.mean - half), self.mean + half)
        return float(x)

    def cdf(self, x: float) -> float:
        """Cumulative probability of x (unclipped distribution; fixed: a step at the mean)."""
        if self.kind == "fixed" or self.sigma == 0.0:
            return 1.0 if x >= self.mean else 0.0
        if self.kind == "normal":
            return float(ndtr((x - self.mean) / self.sigma))
        return float(np.clip((x - self.mean + self.sigma) / (2.0 * self.sigma), 0.0, 1.0))


class Dispersions(BaseModel):
    """The Monte Carlo uncertainty model: thesis table 5.1 defaults, normal distributions.

    Means are the thesis 3.4.1 initial state and 100% multipliers; sigmas: altitude 10,000 ft,
    velocity 125 ft/s, flight path 1.25 deg, vacuum thrust 1.5%, CD/CL/CM 10% each.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    sampling: Literal["random", "lhs", "corners"] = "random"
    corner_sigma: float = Field(4.0, gt=0.0, le=8.0, description="corners: box half-width [sigma]")
    altitude_gd_ft: Distribution = Distribution(mean=C.ALTITUDE_GD_INITIAL_FT, sigma=10_000.0)
    velocity_r_fps: Distribution = Distribution(mean=C.VELOCITY_R_INITIAL_FPS, sigma=125.0)
    flight_path_r_deg: Distribution = Distribution(mean=C.FLIGHT_PATH_R_INITIAL_DEG, sigma=1.25)
    thrust_multiplier: Distribution = Distribution(mean=1.0, sigma=0.015)
    cd_multiplier: Distribution = Distribution(mean=1.0, sigma=0.10)
    cl_multiplier: Distribution = Distribution(mean=1.0, sigma=0.10)
    cm_multiplier: Distribution = Distribution(mean=1.0, sigma=0.10)
    atmosphere: AtmosphereDispersion = Field(default_factory=AtmosphereDispersion)


VARIABLES = (
    "altitude_gd_ft",
    "velocity_r_fps",
    "flight_path_r_deg",
    "thrust_multiplier",
    "cd_multiplier",
    "cl_multiplier",
    "cm_multiplier",
)
"""The dispersed Case fields (thesis table 5.1), in stream / Latin-hypercube column order."""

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
    """Case `index` of a campaign and what was drawn for it: `draws` holds the VARIABLES
    (keyed by Case field name, units in the name) and the atmosphere DESCRIPTORS."""

    index: int
    case: Case
    draws: dict[str, float]


def atmosphere_table(profile: AtmosphereProfile) -> AtmosphereTable:
    """The Case form of a profile on `ALTITUDE_GRID_FT` (Case.parameters() reads it back exactly
    on the grid, to round-off in pressure and density)."""
    return AtmosphereTable(
        altitude_gd_ft=ALTITUDE_GRID_FT.tolist(),
        temperature_k=profile.temperature_k.tolist(),
        pressure_psf=profile.pressure_psf.tolist(),
        density_slug_ft3=profile.density_slug_ft3.tolist(),
        speed_of_sound_fps=profile.speed_of_sound_fps.tolist(),
        wind_north_fps=profile.wind_north_fps.tolist(),
        wind_east_fps=profile.wind_east_fps.tolist(),
        wind_down_fps=profile.wind_down_fps.tolist(),
    )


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


@lru_cache(maxsize=8)
def _latin_hypercube(seed: int, n_cases: int) -> np.ndarray:
    """The (n_cases, len(VARIABLES)) Latin hypercube of a campaign, from SeedSequence(seed)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    u = qmc.LatinHypercube(d=len(VARIABLES), rng=rng).random(n_cases)
    u.setflags(write=False)
    return u


def _uniforms(d: Dispersions, seed: int, index: int, n_cases: int) -> np.ndarray:
    if d.sampling == "lhs":
        return _latin_hypercube(seed, n_cases)[index]
    ss = np.random.SeedSequence(seed, spawn_key=(index, STREAM_VARIABLES))
    return np.random.default_rng(ss).random(len(VARIABLES))


def _corner_draws(d: Dispersions, seed: int, index: int) -> dict[str, float]:
    """Case `index` of corner sampling (module docstring): a corner of the corner_sigma box,
    or from index N_CORNERS on a uniform draw inside it."""
    if index < N_CORNERS:
        side = np.array([1.0 if index >> i & 1 else -1.0 for i in range(len(VARIABLES))])
    else:
        ss = np.random.SeedSequence(seed, spawn_key=(index, STREAM_VARIABLES))
        side = 2.0 * np.random.default_rng(ss).random(len(VARIABLES)) - 1.0
    out = {}
    for name, si in zip(VARIABLES, side, strict=True):
        v = getattr(d, name)
        out[name] = (
            float(v.mean) if v.kind == "fixed" else float(v.mean + si * d.corner_sigma * v.sigma)
        )
    return out


def sample_case(d: Dispersions, seed: int, index: int, n_cases: int) -> SampledCase:
    """Case `index` (0 <= index < n_cases) of the campaign (d, seed): see the module docstring
    for the streams. The rest of the Case (latitude, longitude, azimuth, weight) is nominal.
    A draw outside the Case's physical ranges raises pydantic's ValidationError naming the field
    (use `clip_sigma` for wide distributions)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(n_cases, bool) or not isinstance(n_cases, int | np.integer) or n_cases < 1:
        raise ValueError(f"n_cases must be a positive integer, got {n_cases!r}")
    if isinstance(index, bool) or not isinstance(index, int | np.integer):
        raise ValueError(f"index must be an integer, got {index!r}")
    if not 0 <= index < n_cases:
        raise ValueError(f"index must be in [0, n_cases = {n_cases}), got {index}")
    seed, index, n_cases = int(seed), int(index), int(n_cases)
    if d.sampling == "corners":
        draws = _corner_draws(d, seed, index)
    else:
        u = _uniforms(d, seed, index, n_cases)
        draws = {
            name: getattr(d, name).ppf(float(ui)) for name, ui in zip(VARIABLES, u, strict=True)
        }
    table = None
    if d.atmosphere.enabled:
        ss = np.random.SeedSequence(seed, spawn_key=(index, STREAM_ATMOSPHERE))
        profile = dispersed_profile(np.random.default_rng(ss), d.atmosphere)
        table = atmosphere_table(profile)
        draws.update(atmosphere_descriptors(profile))
    else:
        draws.update(dict.fromkeys(DESCRIPTORS, 0.0))
    case = Case(**{name: draws[name] for name in VARIABLES}, atmosphere=table)
    return SampledCase(index=index, case=case, draws=draws)


SURVEY_LEVELS_SIGMA = (-1.0, 0.0, 1.0)


def survey_cases(d: Dispersions | None = None) -> list[SampledCase]:
    """The thesis 5.1 survey: initial geodetic altitude, relative velocity and relative flight
    path angle each at mean - sigma, mean, mean + sigma (means and sigmas of `d`, default
    table 5.1), multipliers 100%, US76 atmosphere. 27 cases, altitude slowest, flight path
    fastest: index = 9 i_h + 3 i_v + i_gamma with i = 0, 1, 2 for -sigma, mean, +sigma
    (index 13 is the nominal)."""
    d = Dispersions() if d is None else d
    out: list[SampledCase] = []
    for kh in SURVEY_LEVELS_SIGMA:
        for kv in SURVEY_LEVELS_SIGMA:
            for kg in SURVEY_LEVELS_SIGMA:
                state = {
                    "altitude_gd_ft": d.altitude_gd_ft.mean + kh * d.altitude_gd_ft.sigma,
                    "velocity_r_fps": d.velocity_r_fps.mean + kv * d.velocity_r_fps.sigma,
                    "flight_path_r_deg": d.flight_path_r_deg.mean + kg * d.flight_path_r_deg.sigma,
                }
                case = Case(**state)
                draws = {name: float(getattr(case, name)) for name in VARIABLES}
                draws.update(dict.fromkeys(DESCRIPTORS, 0.0))
                out.append(SampledCase(index=len(out), case=case, draws=draws))
    return out
