"""Dispersed atmosphere and winds: our documented stand-in for GRAM99 (thesis 1.2.3, 3.2.2).

The thesis flies every Monte Carlo case in its own GRAM99 profile (temperature, pressure,
density, speed of sound and north/east/down winds vs geodetic altitude, J2000, 28.5 N 287 E).
GRAM is not available to us, so this module draws a statistically similar profile around the
US76 nominal (a definition's case: around its planet's own atmosphere, `Case.atmosphere_profile`,
its winds added to the dispersed ones; a planet without one is not dispersed). It is an
APPROXIMATION: the dispersion magnitudes are round numbers read off the published
GRAM/range-reference-atmosphere statistics, not GRAM output, and there are no mean
(climatological) departures from US76 and no seasonal or diurnal structure.

Model, on `ALTITUDE_GRID_FT` (0-800,000 ft every 2,000 ft), per case:

* u, w, n, e, z: independent unit-variance Gaussian random fields in altitude with exponential
  correlation exp(-|dh|/L) (first-order Gauss-Markov / Ornstein-Uhlenbeck), sampled exactly on
  the grid as the AR(1) recursion u_i = phi u_{i-1} + sqrt(1 - phi^2) e_i, phi = exp(-dh/L),
  u_0 ~ N(0, 1). L = `correlation_length_ft` (thermodynamics) or `wind_correlation_length_ft`.
* log-density: ln(rho / rho_US76) = sigma_rho(h) u(h).
* log-temperature: ln(T / T_US76) = sigma_T(h) v(h), v = c u + sqrt(1 - c^2) w, so v has the
  same correlation in altitude and corr(u, v) = c = `density_temperature_correlation` (-0.5).
* pressure from the gas law with the US76 gas constant of each level,
  p = rho T (p_US76 / (rho_US76 T_US76)), so p / (rho T) equals the US76 value at every altitude;
  speed of sound a = a_US76 sqrt(T / T_US76).
* winds: north = sigma_N(h) n(h), east = sigma_E(h) e(h), down = sigma_D(h) z(h), zero mean
  (the nominal is windless US76).

The sigma profiles are tables vs altitude (below), linearly interpolated on the grid and held
beyond their ends. Defaults (1 sigma):

==========  ======  ========  ========  =========  =========  ========
altitude    (km)    rho [%]   T [%]     N [ft/s]   E [ft/s]   D [ft/s]
==========  ======  ========  ========  =========  =========  ========
0 ft        0       1.5       2.0       20         30         1.0
15,000      4.6     1.2       1.5       45         70         1.0
36,000      11.0    1.0       1.5       85         130        1.5
50,000      15.2    1.5       1.5       65         100        1.5
70,000      21.3    2.0       1.5       35         50         1.5
100,000     30.5    3.0       1.5       40         60         1.5
130,000     39.6    3.5       1.5       60         90         2.0
165,000     50.3    4.0       1.5       90         130        2.0
200,000     61.0    5.0       1.8       120        180        2.5
230,000     70.1    6.0       2.0       140        200        3.0
260,000     79.2    8.0       2.0       120        180        3.0
300,000     91.4    10.0      4.0       100        150        3.0
330,000     100.6   12.0      5.0       100        150        3.0
400,000     121.9   16.0      7.0       100        150        3.0
500,000     152.4   20.0      8.0       100        150        3.0
800,000     243.8   20.0      8.0       100        150        3.0
==========  ======  ========  ========  =========  =========  ========

Where the numbers come from (shapes and orders of magnitude, not values for J2000 at 28.5 N):
the density and temperature standard deviations of the range reference atmospheres and
GRAM (Justus & Leslie, "The NASA MSFC Earth Global Reference Atmospheric Model" user guides,
NASA/TM-1999-209630 for GRAM-99 and NASA/TM-2008-215581 for GRAM-07; NASA-HDBK-1001 /
NASA-TM-4511 "Terrestrial Environment (Climatic) Criteria Guidelines", atmospheric-density and
wind chapters): density variability of 1-2% near the ground with a minimum near 8-11 km (the
"isopycnic" level), about 3-5% in the stratosphere and lower mesosphere (30-60 km), about
10-15% near 100 km and about 20% in the thermosphere; temperature variability of about
1-2% below 80 km rising to 5-10% above; zonal (east) wind standard deviations of about 10 m/s
near the surface, 30-40 m/s at the subtropical jet (9-12 km), a minimum near 20 km and 50-60 m/s
in the mesosphere (60-80 km), meridional (north) winds roughly 2/3 of that, vertical winds of
order 1 ft/s. The correlation length (25,000 ft = 7.6 km, about one density scale height) is
within the 5-10 km vertical scales of GRAM's large-scale perturbations. A first-order
Gauss-Markov field is continuous but rough: the rms change between two grid levels is
sqrt(2 (1 - exp(-dh/L))) = 0.39 sigma for dh = 2,000 ft.
"""

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_core.models.atmosphere.profile import ALTITUDE_GRID_FT, AtmosphereProfile, us76_profile
from sim_core.uncertainty.atmosphere_profiles import ProfileFolder
from sim_core.uncertainty.marginals import ArrayTuple

# --- default sigma tables (module docstring; GRAM-99/07 user guides, NASA-HDBK-1001) ----------
SIGMA_TABLE_ALTITUDE_FT = (
    0.0,
    15_000.0,
    36_000.0,
    50_000.0,
    70_000.0,
    100_000.0,
    130_000.0,
    165_000.0,
    200_000.0,
    230_000.0,
    260_000.0,
    300_000.0,
    330_000.0,
    400_000.0,
    500_000.0,
    800_000.0,
)
DENSITY_SIGMA_PCT = (
    1.5,
    1.2,
    1.0,
    1.5,
    2.0,
    3.0,
    3.5,
    4.0,
    5.0,
    6.0,
    8.0,
    10.0,
    12.0,
    16.0,
    20.0,
    20.0,
)
TEMPERATURE_SIGMA_PCT = (
    2.0,
    1.5,
    1.5,
    1.5,
    1.5,
    1.5,
    1.5,
    1.5,
    1.8,
    2.0,
    2.0,
    4.0,
    5.0,
    7.0,
    8.0,
    8.0,
)
WIND_NORTH_SIGMA_FPS = (
    20.0,
    45.0,
    85.0,
    65.0,
    35.0,
    40.0,
    60.0,
    90.0,
    120.0,
    140.0,
    120.0,
    100.0,
    100.0,
    100.0,
    100.0,
    100.0,
)
WIND_EAST_SIGMA_FPS = (
    30.0,
    70.0,
    130.0,
    100.0,
    50.0,
    60.0,
    90.0,
    130.0,
    180.0,
    200.0,
    180.0,
    150.0,
    150.0,
    150.0,
    150.0,
    150.0,
)
WIND_DOWN_SIGMA_FPS = (
    1.0,
    1.0,
    1.5,
    1.5,
    1.5,
    1.5,
    2.0,
    2.0,
    2.5,
    3.0,
    3.0,
    3.0,
    3.0,
    3.0,
    3.0,
    3.0,
)
CORRELATION_LENGTH_FT = 25_000.0  # ~ one density scale height, 7.6 km (module docstring)
DENSITY_TEMPERATURE_CORRELATION = -0.5  # density and temperature perturbations anti-correlated

N_FIELDS = 5  # unit fields drawn per case, in this order: u, w, north, east, down

SigmaTable = Annotated[tuple[float, ...], ArrayTuple]  # a JSON array (strict submits too)


class AtmosphereDispersion(BaseModel):
    """Parameters of the dispersed atmosphere (module docstring; thesis 3.2.2 GRAM99 stand-in).

    Sigma tables are 1-sigma values at `sigma_table_altitude_ft` [ft], linear in between and
    held beyond the ends; the `*_sigma_scale` factors multiply them (0 switches a part off).
    With a `source` (the user's own profiles, `sim_core.uncertainty.atmosphere_profiles`) the
    cases fly those instead and the Gauss-Markov parameters are not used.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    enabled: bool = Field(True, description="False: every case flies the nominal US76, no winds")
    source: ProfileFolder | None = Field(
        None, description="the user's own profiles, one per case; None: the Gauss-Markov stand-in"
    )
    correlation_length_ft: float = Field(CORRELATION_LENGTH_FT, gt=0.0)
    wind_correlation_length_ft: float = Field(CORRELATION_LENGTH_FT, gt=0.0)
    density_temperature_correlation: float = Field(DENSITY_TEMPERATURE_CORRELATION, ge=-1, le=1)
    sigma_table_altitude_ft: SigmaTable = Field(SIGMA_TABLE_ALTITUDE_FT, min_length=2)
    density_sigma_pct: SigmaTable = DENSITY_SIGMA_PCT
    temperature_sigma_pct: SigmaTable = TEMPERATURE_SIGMA_PCT
    wind_north_sigma_fps: SigmaTable = WIND_NORTH_SIGMA_FPS
    wind_east_sigma_fps: SigmaTable = WIND_EAST_SIGMA_FPS
    wind_down_sigma_fps: SigmaTable = WIND_DOWN_SIGMA_FPS
    density_sigma_scale: float = Field(1.0, ge=0.0)
    temperature_sigma_scale: float = Field(1.0, ge=0.0)
    wind_sigma_scale: float = Field(1.0, ge=0.0)

    @model_validator(mode="after")
    def _tables(self) -> "AtmosphereDispersion":
        h = self.sigma_table_altitude_ft
        if any(b <= a for a, b in zip(h, h[1:], strict=False)):
            raise ValueError("sigma_table_altitude_ft must be strictly increasing")
        for name in _SIGMA_TABLES:
            v = getattr(self, name)
            if len(v) != len(h):
                raise ValueError(f"{name} must have {len(h)} values like sigma_table_altitude_ft")
            if any(x < 0.0 for x in v):
                raise ValueError(f"{name} must be >= 0")
        return self

    def sigma_on_grid(self, name: str) -> np.ndarray:
        """One sigma table (a field name ending _pct or _fps) on `ALTITUDE_GRID_FT`, scaled;
        percentages are returned as fractions."""
        if name not in _SIGMA_TABLES:
            raise ValueError(f"unknown sigma table {name!r}; one of {_SIGMA_TABLES}")
        v = np.interp(ALTITUDE_GRID_FT, self.sigma_table_altitude_ft, getattr(self, name))
        scale = {
            "density_sigma_pct": self.density_sigma_scale / 100.0,
            "temperature_sigma_pct": self.temperature_sigma_scale / 100.0,
        }.get(name, self.wind_sigma_scale)
        return np.asarray(v * scale, dtype=float)


_SIGMA_TABLES = (
    "density_sigma_pct",
    "temperature_sigma_pct",
    "wind_north_sigma_fps",
    "wind_east_sigma_fps",
    "wind_down_sigma_fps",
)


def gauss_markov_fields(white: np.ndarray, correlation_length_ft: float) -> np.ndarray:
    """Unit-variance fields with correlation exp(-|dh|/L) on `ALTITUDE_GRID_FT` from unit white
    noise `white` (rows = fields, columns = grid levels): exact AR(1) sampling."""
    dh_ft = float(ALTITUDE_GRID_FT[1] - ALTITUDE_GRID_FT[0])
    phi = float(np.exp(-dh_ft / correlation_length_ft))
    x = np.array(white, dtype=float, copy=True)
    x[..., 1:] *= np.sqrt(1.0 - phi * phi)
    from scipy.signal import lfilter  # here: scipy.signal costs ~0.9 s to import

    return np.asarray(lfilter([1.0], [1.0, -phi], x, axis=-1), dtype=float)


def dispersed_profile(
    rng: np.random.Generator,
    params: AtmosphereDispersion,
    nominal: AtmosphereProfile | None = None,
) -> AtmosphereProfile:
    """One random atmosphere and wind profile (module docstring) from `rng`, about the
    `nominal` profile (a definition's planet's, `Case.atmosphere_profile`; default US76, the
    thesis').

    Always draws the same amount of noise (N_FIELDS x grid standard normals) so that changing
    `params` rescales a case's profile without reshuffling it. With `params.enabled` False it
    returns the nominal profile (US76: no winds).
    """
    white = rng.standard_normal((N_FIELDS, ALTITUDE_GRID_FT.size))
    ref = us76_profile() if nominal is None else nominal
    if not params.enabled:
        return ref
    u, w = gauss_markov_fields(white[:2], params.correlation_length_ft)
    north, east, down = gauss_markov_fields(white[2:], params.wind_correlation_length_ft)
    c = params.density_temperature_correlation
    v = c * u + np.sqrt(1.0 - c * c) * w
    rho_ratio = np.exp(params.sigma_on_grid("density_sigma_pct") * u)
    t_ratio = np.exp(params.sigma_on_grid("temperature_sigma_pct") * v)

    def wind(name: str, field: np.ndarray, mean: np.ndarray) -> np.ndarray:
        """The dispersed wind, about the nominal profile's own (US76 has none)."""
        gust = params.sigma_on_grid(f"wind_{name}_sigma_fps") * field
        return gust if nominal is None else mean + gust

    return AtmosphereProfile(
        temperature_k=ref.temperature_k * t_ratio,
        pressure_psf=ref.pressure_psf * (rho_ratio * t_ratio),
        density_slug_ft3=ref.density_slug_ft3 * rho_ratio,
        speed_of_sound_fps=ref.speed_of_sound_fps * np.sqrt(t_ratio),
        wind_north_fps=wind("north", north, ref.wind_north_fps),
        wind_east_fps=wind("east", east, ref.wind_east_fps),
        wind_down_fps=wind("down", down, ref.wind_down_fps),
    )
