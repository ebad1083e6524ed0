"""US76 reference model against the tabulated values of the U.S. Standard Atmosphere, 1976.

Every reference value below is a value printed in the standard (NOAA-S/T 76-1562, Part 4), at a
GEOMETRIC altitude, in SI units as printed; the test converts it to the function's units.
Where the values were read:
* 0-71 km: Table I (T, p, rho) and Table III (speed of sound), geometric-altitude pages, as
  transcribed from the NTRS scan (NASA-TM-X-74335, NTRS 19770009539) in celikgo/galata
  tests/validation/reference/ussa1976.csv (pressure printed in mb there); the 11 km and 20 km
  rows agree with the geometric rows of airinnova/ambiance tests/table_data.py.
* 80 km: Table I row as reproduced in the Japanese "Rika Nenpyo" upper-air table (T, p) and in a
  second 80-100 km row list (T, p, rho); PDAS's recomputed table prints p = 1.0525 Pa instead.
* 86-1000 km: Table I as reproduced by S. S. Pietrobon's UASA2000 anchor levels (p, rho at 86,
  100, 130, 150, 200, 500, 1000 km), by the Ptableupper list of COESA.jl and its ports (p at
  90, 110, 120 km; it and Rika Nenpyo give 2.5382e-3 Pa at 120 km) and by the
  rayference/ussa1976 tests (T at 90-500 km); rho at 90, 110, 120 km and T at 150, 1000 km from
  further reproductions of the same table, each consistent with the others.
The tolerance is 0.1 % relative for every quantity (the tables print 5 significant figures
below 86 km and 4-5 above).
"""

import numpy as np
import pytest

from sim_core.models.atmosphere.us76 import us76

# --- unit conversions used to express the SI references in the function's units (exact) -------
M_PER_FT = 0.3048
N_PER_LBF = 4.4482216152605
KG_PER_SLUG = 14.593902937206
REL_TOL = 1.0e-3


def km_to_ft(z_km: float) -> float:
    return z_km * 1000.0 / M_PER_FT


def pa_to_psf(p_pa: float) -> float:
    return p_pa * M_PER_FT**2 / N_PER_LBF


def kg_m3_to_slug_ft3(rho: float) -> float:
    return rho * M_PER_FT**3 / KG_PER_SLUG


# (geometric altitude km, T K, p Pa, rho kg/m^3), each row with its source
TABLE_I = [
    # US76 Table I, Z = 0 m: T = 288.150 K, p = 1.01325e3 mb, rho = 1.2250 kg/m^3
    (0.0, 288.150, 1.01325e5, 1.2250),
    # US76 Table I, Z = 5000 m: T = 255.676 K, p = 5.4048e2 mb, rho = 7.3643e-1 kg/m^3
    (5.0, 255.676, 5.4048e4, 7.3643e-1),
    # US76 Table I, Z = 11000 m (H = 10981 m'): T = 216.774 K, p = 2.2699e2 mb, rho = 3.6480e-1
    (11.0, 216.774, 2.2699e4, 3.6480e-1),
    # US76 Table I, Z = 20000 m (H = 19937 m'): T = 216.650 K, p = 5.5293e1 mb, rho = 8.8910e-2
    (20.0, 216.650, 5.5293e3, 8.8910e-2),
    # US76 Table I, Z = 32000 m: T = 228.490 K, p = 8.8906 mb, rho = 1.3555e-2 kg/m^3
    (32.0, 228.490, 8.8906e2, 1.3555e-2),
    # US76 Table I, Z = 47000 m: T = 269.684 K, p = 1.1585 mb, rho = 1.4965e-3 kg/m^3
    (47.0, 269.684, 1.1585e2, 1.4965e-3),
    # US76 Table I, Z = 51000 m: T = 270.650 K, p = 7.0458e-1 mb, rho = 9.0690e-4 kg/m^3
    (51.0, 270.650, 7.0458e1, 9.0690e-4),
    # US76 Table I, Z = 71000 m (H = 70216 m'): T = 216.846 K, p = 4.4795e-2 mb, rho = 7.1966e-5
    (71.0, 216.846, 4.4795, 7.1966e-5),
    # US76 Table I, Z = 80000 m (H = 79006 m'): T = 198.639 K, p = 1.0524 Pa, rho = 1.8458e-5
    (80.0, 198.639, 1.0524, 1.8458e-5),
    # US76 Table I, Z = 86 km: T = 186.87 K, p = 3.7338e-1 Pa, rho = 6.958e-6 kg/m^3
    (86.0, 186.87, 3.7338e-1, 6.958e-6),
    # US76 Table I, Z = 90 km: T = 186.87 K, p = 1.8359e-1 Pa, rho = 3.416e-6 kg/m^3
    (90.0, 186.87, 1.8359e-1, 3.416e-6),
    # US76 Table I, Z = 100 km: T = 195.08 K, p = 3.2011e-2 Pa, rho = 5.604e-7 kg/m^3
    (100.0, 195.08, 3.2011e-2, 5.604e-7),
    # US76 Table I, Z = 110 km: T = 240.00 K, p = 7.1042e-3 Pa, rho = 9.708e-8 kg/m^3
    (110.0, 240.00, 7.1042e-3, 9.708e-8),
    # US76 Table I, Z = 120 km: T = 360.00 K, p = 2.5382e-3 Pa, rho = 2.222e-8 kg/m^3
    (120.0, 360.00, 2.5382e-3, 2.222e-8),
    # US76 Table I, Z = 130 km: T = 469.27 K, p = 1.2505e-3 Pa, rho = 8.152e-9 kg/m^3
    (130.0, 469.27, 1.2505e-3, 8.152e-9),
    # US76 Table I, Z = 150 km: T = 634.39 K, p = 4.5422e-4 Pa, rho = 2.076e-9 kg/m^3
    (150.0, 634.39, 4.5422e-4, 2.076e-9),
    # US76 Table I, Z = 200 km: T = 854.56 K, p = 8.4736e-5 Pa, rho = 2.541e-10 kg/m^3
    (200.0, 854.56, 8.4736e-5, 2.541e-10),
    # US76 Table I, Z = 500 km: T = 999.24 K, p = 3.0236e-7 Pa, rho = 5.215e-13 kg/m^3
    (500.0, 999.24, 3.0236e-7, 5.215e-13),
    # US76 Table I, Z = 1000 km: T = 1000.00 K, p = 7.5138e-9 Pa, rho = 3.561e-15 kg/m^3
    (1000.0, 1000.00, 7.5138e-9, 3.561e-15),
]

# (geometric altitude km, speed of sound m/s): US76 Table III, geometric-altitude pages
TABLE_III_SPEED_OF_SOUND = [
    (0.0, 340.29),  # Z = 0 m
    (5.0, 320.55),  # Z = 5000 m
    (11.0, 295.15),  # Z = 11000 m
    (20.0, 295.07),  # Z = 20000 m
    (32.0, 303.02),  # Z = 32000 m
    (47.0, 329.21),  # Z = 47000 m
    (51.0, 329.80),  # Z = 51000 m
    (71.0, 295.20),  # Z = 71000 m
]


@pytest.mark.parametrize(("z_km", "t_k", "p_pa", "rho_kg_m3"), TABLE_I)
def test_matches_table_i(z_km: float, t_k: float, p_pa: float, rho_kg_m3: float) -> None:
    state = us76(km_to_ft(z_km))
    assert float(state.temperature_k) == pytest.approx(t_k, rel=REL_TOL)
    assert float(state.pressure_psf) == pytest.approx(pa_to_psf(p_pa), rel=REL_TOL)
    assert float(state.density_slug_ft3) == pytest.approx(kg_m3_to_slug_ft3(rho_kg_m3), rel=REL_TOL)


@pytest.mark.parametrize(("z_km", "a_m_s"), TABLE_III_SPEED_OF_SOUND)
def test_speed_of_sound_matches_table_iii(z_km: float, a_m_s: float) -> None:
    state = us76(km_to_ft(z_km))
    assert float(state.speed_of_sound_fps) == pytest.approx(a_m_s / M_PER_FT, rel=REL_TOL)


def test_vectorized_call_matches_scalar_calls_and_keeps_shape() -> None:
    z_ft = np.array([km_to_ft(row[0]) for row in TABLE_I[:18]]).reshape(2, 9)
    state = us76(z_ft)
    assert state.temperature_k.shape == z_ft.shape
    for field in ("temperature_k", "pressure_psf", "density_slug_ft3", "speed_of_sound_fps"):
        vector = getattr(state, field)
        scalars = np.array([[float(getattr(us76(z), field)) for z in row] for row in z_ft])
        np.testing.assert_allclose(vector, scalars, rtol=1e-12)


def test_continuous_across_86_km() -> None:
    # lower (layer) formulas just below 86 km against the diffusion solution at 86 km
    state = us76(np.array([km_to_ft(86.0) - 1e-3, km_to_ft(86.0)]))
    for field in ("temperature_k", "pressure_psf", "density_slug_ft3", "speed_of_sound_fps"):
        values = getattr(state, field)
        assert values[0] == pytest.approx(values[1], rel=1e-4), field


def test_thousand_altitudes_finite_and_falling() -> None:
    state = us76(np.linspace(0.0, km_to_ft(1000.0), 1000))
    assert np.all(np.isfinite(state.pressure_psf)) and np.all(np.diff(state.pressure_psf) < 0.0)


@pytest.mark.parametrize(
    "bad",
    [
        float("nan"),
        [0.0, float("nan")],
        km_to_ft(1000.0) + 10.0,
        [0.0, km_to_ft(1001.0)],
        float("inf"),
        km_to_ft(-5.0) - 10.0,
    ],
)
def test_bad_altitude_raises_value_error_naming_the_argument(bad: float | list[float]) -> None:
    with pytest.raises(ValueError, match="altitude_ft"):
        us76(bad)
