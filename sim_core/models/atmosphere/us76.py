"""U.S. Standard Atmosphere, 1976 (US76): plain-numpy reference model, -5 km to 1000 km.

Why one module of ~430 lines: a table-heavy reference model (the standard's tables and
equations as one unit, checked against its Table I).

Source: NOAA/NASA/USAF, "U.S. Standard Atmosphere, 1976", NOAA-S/T 76-1562 (also NASA-TM-X-74335),
Part 1, sections 1.2 and 1.3 (defining constants and equations, computed quantities).
References below are to that document: Table 2 (constants), Table 3 (sea-level composition,
M0), Table 4 (the seven geopotential layers), Table 5 (the four temperature segments above
86 km), Table 6 (molecular diffusion), Table 7 (vertical flux), Table 8 (M/M0 between 80 and
86 km) and Table I (the tabulated profile the tests compare against).  Equation numbers follow
the standard's Part 1; they were checked against secondary implementations, not against a scan
of the standard itself.

Model
-----
* Below 86 km (geometric): molecular-scale temperature T_M linear in geopotential altitude
  H = r0 Z / (r0 + Z) in the seven layers of Table 4 (eq. 23); pressure from the hydrostatic
  equation integrated layer by layer (eqs. 33a/33b) with the layer-base pressures derived from
  P0 at import, not hard-coded; density rho = P M0 / (R* T_M) (eq. 42); kinetic temperature
  T = T_M (M/M0) (eq. 22) with M/M0 = 1 below 80 km and interpolated linearly in Table 8
  (0.5 km steps) from 80 to 86 km -- Table 8 itself, no 79-86 km correction; speed of sound
  C_s = sqrt(gamma R* T_M / M0) (eq. 50).
* From 86 km to 1000 km: kinetic temperature from the four segments of Table 5 (isothermal
  86-91 km, elliptical 91-110 km, linear 110-120 km, exponential above 120 km with T_inf = 1000 K
  and lambda = 0.01875 /km, eqs. 24-32).  Number densities of N2, O, O2, Ar, He from the
  standard's diffusion equations (N2 with M = M0 below 100 km and M = M(N2) above, the other four
  with molecular diffusion D_i, eddy diffusion K and the flux terms of Table 7) and of H from the
  flux equation integrated down from n(H) = 8e10 m^-3 at 500 km (H is zero below 150 km).  The
  integrals are evaluated once, on a fixed grid (10 m below 150 km, 50 m above, nodes at every
  break of the profile) by the trapezoidal rule, and log(n_i) is interpolated linearly on it.
  Following S. S. Pietrobon's reproduction of the standard's tables (ussa1976.pas, 1999), the
  number density n and mean molecular weight M that enter D_i and the eddy term are those of N2
  alone for O and O2, of N2 + O + O2 for Ar and He, and of N2 + O + O2 + Ar + He for H, and the
  H flux term is applied between 150 and 500 km only.  The resulting number densities agree
  with the standard's Table VIII to about 0.05 % where checked (16 altitudes, 86-1000 km).
  P = n k T (sum over the six species), rho = sum(n_i M_i) / N_A, M = sum(n_i M_i) / sum(n_i).
* Speed of sound above 86 km, which the standard does not tabulate: by choice, eq. 50 with the
  molecular-scale temperature T_M = T M0 / M, i.e. C_s = sqrt(gamma R* T / M) with gamma = 1.40 and
  the varying M.  It is continuous at 86 km but is only a formal continuation: the continuum
  notion of sound speed (and gamma = 1.4 for a gas that becomes monatomic O/He/H) fails up there.
* Below 0 km the troposphere layer is extrapolated down to -5 km, the standard's lower limit;
  lower altitudes raise ValueError, as do NaN and altitudes above 1000 km.

Units: input geometric altitude in ft (1 ft = 0.3048 m exactly); the computation is in the
standard's SI units (m, K, Pa, kg/m^3, kg/kmol) and converted at the end to K, lbf/ft^2,
slug/ft^3 and ft/s using 1 lbf = 4.4482216152605 N and 1 slug = 14.593902937206 kg.
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

# --- unit conversions (exact definitions) ------------------------------------------------------
M_PER_FT = 0.3048  # international foot
N_PER_LBF = 4.4482216152605  # pound-force
KG_PER_SLUG = 14.593902937206  # slug = lbf s^2 / ft
PSF_PER_PA = M_PER_FT**2 / N_PER_LBF  # (lbf/ft^2) per Pa
SLUG_FT3_PER_KG_M3 = M_PER_FT**3 / KG_PER_SLUG  # (slug/ft^3) per (kg/m^3)
M_PER_KM = 1000.0

# --- defining constants, US76 Table 2 (and Table 3 for M0) -------------------------------------
R_STAR = 8.31432e3  # universal gas constant [J/(kmol K)] = 8.31432 J/(mol K)
G0 = 9.80665  # sea-level gravity [m/s^2]; also g0' [m^2/(s^2 m')] in the geopotential
R0_M = 6.356766e6  # effective Earth radius for g(Z) and H(Z) [m]
M0 = 28.9644  # sea-level mean molecular weight [kg/kmol] (Table 3 composition)
P0_PA = 101325.0  # sea-level pressure [Pa]
T0_K = 288.15  # sea-level temperature [K]
K_BOLTZMANN = 1.380622e-23  # Boltzmann constant [J/K]
N_AVOGADRO = 6.022169e26  # Avogadro constant [1/kmol]
GAMMA = 1.40  # ratio of specific heats of air (eq. 50)

# --- validity range --------------------------------------------------------------------------
Z_MIN_M = -5000.0  # lowest altitude of the standard's tables (Table I) [m]
Z_MAX_M = 1.0e6  # upper limit of the standard, Z12 = 1000 km [m]
Z_TOLERANCE_M = 1.0e-6  # slack on the limits for ft -> m round-off [m]

# --- the seven layers below 86 km, US76 Table 4 ----------------------------------------------
LAYER_BASE_H_KM = (0.0, 11.0, 20.0, 32.0, 47.0, 51.0, 71.0, 84.8520)  # H_b [km'], last = top
LAYER_LAPSE_K_PER_KM = (-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0)  # L_M,b [K/km']
Z7_KM = 86.0  # geometric altitude joining the two parts of the model [km]

# --- molecular-weight ratio M/M0 between 80 and 86 km, US76 Table 8 ----------------------------
M_RATIO_Z_KM = (80.0, 80.5, 81.0, 81.5, 82.0, 82.5, 83.0, 83.5, 84.0, 84.5, 85.0, 85.5, 86.0)
M_RATIO = (
    1.000000,
    0.999996,
    0.999989,
    0.999971,
    0.999941,
    0.999909,
    0.999870,
    0.999829,
    0.999786,
    0.999741,
    0.999694,
    0.999641,
    0.999579,
)

# --- temperature above 86 km, US76 Table 5 and eqs. 24-32 -------------------------------------
T7_K = 186.8673  # kinetic temperature at Z7 = 86 km [K]
Z8_KM = 91.0  # top of the isothermal segment [km]
TC_K = 263.1905  # centre temperature of the elliptical segment [K] (eq. 27)
A_ELLIPSE_K = -76.3232  # A of eq. 27 [K]
A_ELLIPSE_KM = -19.9429  # a of eq. 27 [km]
Z9_KM = 110.0  # top of the elliptical segment [km]
T9_K = 240.0  # temperature at Z9 [K]
LK9_K_PER_KM = 12.0  # gradient of the linear segment [K/km] (eq. 29)
Z10_KM = 120.0  # top of the linear segment [km]
T10_K = 360.0  # temperature at Z10 [K]
T_INF_K = 1000.0  # exospheric temperature [K] (eq. 31)
LAMBDA_PER_KM = LK9_K_PER_KM / (T_INF_K - T10_K)  # = 0.01875 /km (eq. 32)
Z11_KM = 500.0  # reference altitude of the hydrogen solution [km]
Z12_KM = 1000.0  # top of the model [km]

# --- species above 86 km: N2, O, O2, Ar, He, H ----------------------------------------------
SPECIES = ("N2", "O", "O2", "Ar", "He", "H")
MOLECULAR_WEIGHT = {  # M_i [kg/kmol], Table 3 (O and H: Part 1 text)
    "N2": 28.0134,
    "O": 15.9994,
    "O2": 31.9988,
    "Ar": 39.948,
    "He": 4.0026,
    "H": 1.00797,
}
N_AT_Z7_PER_M3 = {  # n_i(Z7), number densities at 86 km [1/m^3], US76 Part 1
    "N2": 1.129794e20,
    "O": 8.6e16,
    "O2": 3.030898e19,
    "Ar": 1.351400e18,
    "He": 7.5817e14,
}
N_H_AT_Z11_PER_M3 = 8.0e10  # hydrogen number density at Z11 = 500 km [1/m^3]
PHI_H_PER_M2_S = 7.2e11  # vertical flux of hydrogen [1/(m^2 s)]
ALPHA_THERMAL = {"O": 0.0, "O2": 0.0, "Ar": 0.0, "He": -0.40, "H": -0.25}  # alpha_i
# molecular diffusion D_i = a_i / n (T / 273.15 K)^b_i, Table 6
DIFFUSION_A_PER_M_S = {"O": 6.986e20, "O2": 4.863e20, "Ar": 4.487e20, "He": 1.7e21, "H": 3.305e21}
DIFFUSION_B = {"O": 0.750, "O2": 0.750, "Ar": 0.870, "He": 0.691, "H": 0.500}
DIFFUSION_T_REF_K = 273.15
# background gases whose n (and, above 100 km, mean M) enter D_i and the eddy term
DIFFUSION_BACKGROUND = {
    "O": ("N2",),
    "O2": ("N2",),
    "Ar": ("N2", "O", "O2"),
    "He": ("N2", "O", "O2"),
    "H": ("N2", "O", "O2", "Ar", "He"),
}
Z_MIXED_TOP_KM = 100.0  # below: M = M0 in the N2 and eddy terms; above: species mean [km]
# eddy diffusion K(Z): K7 up to 95 km, K7 exp(1 - 400/(400 - (Z - 95)^2)) to 115 km, then 0
K7_M2_PER_S = 1.2e2
Z_EDDY_BASE_KM = 95.0
EDDY_SHAPE_KM2 = 400.0
Z_EDDY_TOP_KM = 115.0
# vertical-flux term v_i/(D_i + K) = Q (Z-U)^2 exp(-W (Z-U)^3) [+ q (u-Z)^2 exp(-w (u-Z)^3)],
# Table 7, Z in km, result in 1/km; the q term (O only) applies below u = 97 km
FLUX_Q_PER_KM3 = {"O": -5.809644e-4, "O2": 1.366212e-4, "Ar": 9.434079e-5, "He": -2.457369e-4}
FLUX_U_KM = {"O": 56.90311, "O2": 86.0, "Ar": 86.0, "He": 86.0}
FLUX_W_PER_KM3 = {"O": 2.706240e-5, "O2": 8.333333e-5, "Ar": 8.333333e-5, "He": 6.666667e-4}
FLUX_Q2_O_PER_KM3 = -3.416248e-3
FLUX_U2_O_KM = 97.0
FLUX_W2_O_PER_KM3 = 5.008765e-4
Z_H_BASE_KM = 150.0  # hydrogen is zero below this altitude [km]

# --- integration grid of the upper atmosphere (ours, not the standard's) ----------------------
GRID_BREAKS_KM = (86.0, 91.0, 95.0, 97.0, 100.0, 110.0, 115.0, 120.0, 150.0, 500.0, 1000.0)
GRID_STEP_LOW_KM = 0.010  # step below GRID_STEP_SWITCH_KM
GRID_STEP_HIGH_KM = 0.050  # step above it
GRID_STEP_SWITCH_KM = 150.0


@dataclass(frozen=True)
class US76State:
    """US76 atmosphere at the requested altitudes; arrays of the input's shape."""

    temperature_k: FloatArray  # kinetic temperature [K]
    pressure_psf: FloatArray  # pressure [lbf/ft^2]
    density_slug_ft3: FloatArray  # mass density [slug/ft^3]
    speed_of_sound_fps: FloatArray  # speed of sound [ft/s]


def _gravity(z_m: FloatArray) -> FloatArray:
    """Acceleration of gravity g(Z) = g0 (r0 / (r0 + Z))^2 [m/s^2], Z geometric [m] (eq. 17)."""
    return G0 * (R0_M / (R0_M + z_m)) ** 2


def _layer_base_values() -> tuple[FloatArray, FloatArray, FloatArray]:
    """Base geopotential [m'], T_M [K] and pressure [Pa] of the seven layers (eqs. 23, 33a/b)."""
    h_b = np.array(LAYER_BASE_H_KM) * M_PER_KM
    lapse = np.array(LAYER_LAPSE_K_PER_KM) / M_PER_KM
    t_b = np.empty_like(h_b)
    p_b = np.empty_like(h_b)
    t_b[0], p_b[0] = T0_K, P0_PA
    for b in range(len(lapse)):
        dh = h_b[b + 1] - h_b[b]
        t_b[b + 1] = t_b[b] + lapse[b] * dh
        if lapse[b] == 0.0:
            p_b[b + 1] = p_b[b] * np.exp(-G0 * M0 * dh / (R_STAR * t_b[b]))
        else:
            p_b[b + 1] = p_b[b] * (t_b[b] / t_b[b + 1]) ** (G0 * M0 / (R_STAR * lapse[b]))
    return h_b, t_b, p_b


_H_BASE_M, _TM_BASE_K, _P_BASE_PA = _layer_base_values()


def _lower_atmosphere(z_m: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """T [K], P [Pa], rho [kg/m^3], C_s [m/s] for geometric Z [m] below 86 km.

    Geopotential H = r0 Z / (r0 + Z) (eq. 18), T_M (eq. 23), P (eqs. 33a/33b),
    rho = P M0 / (R* T_M) (eq. 42), T = T_M M/M0 with M/M0 from Table 8 (eq. 22),
    C_s = sqrt(gamma R* T_M / M0) (eq. 50).  Layer 0 is extrapolated below H = 0.
    """
    h = R0_M * z_m / (R0_M + z_m)
    lapse_all = np.array(LAYER_LAPSE_K_PER_KM) / M_PER_KM
    b = np.clip(np.searchsorted(_H_BASE_M, h, side="right") - 1, 0, len(lapse_all) - 1)
    h_b, t_b, p_b, lapse = _H_BASE_M[b], _TM_BASE_K[b], _P_BASE_PA[b], lapse_all[b]
    t_m = t_b + lapse * (h - h_b)
    isothermal = lapse == 0.0
    safe_lapse = np.where(isothermal, 1.0, lapse)
    p = np.where(
        isothermal,
        p_b * np.exp(-G0 * M0 * (h - h_b) / (R_STAR * t_b)),
        p_b * (t_b / t_m) ** (G0 * M0 / (R_STAR * safe_lapse)),
    )
    m_ratio = np.interp(z_m, np.array(M_RATIO_Z_KM) * M_PER_KM, np.array(M_RATIO))
    temperature = t_m * m_ratio
    density = p * M0 / (R_STAR * t_m)
    speed_of_sound = np.sqrt(GAMMA * R_STAR * t_m / M0)
    return temperature, p, density, speed_of_sound


def _upper_temperature(z_km: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Kinetic temperature T [K] and dT/dZ [K/km], 86 <= Z <= 1000 km (Table 5, eqs. 24-32)."""
    r0_km = R0_M / M_PER_KM
    x = np.clip((z_km - Z8_KM) / A_ELLIPSE_KM, -1.0, 0.0)  # elliptical segment, eq. 27
    root = np.sqrt(1.0 - x**2)
    t_ellipse = TC_K + A_ELLIPSE_K * root
    dt_ellipse = -A_ELLIPSE_K * x / (A_ELLIPSE_KM * np.where(root > 0.0, root, 1.0))
    xi = (z_km - Z10_KM) * (r0_km + Z10_KM) / (r0_km + z_km)  # exponential segment, eq. 31
    decay = (T_INF_K - T10_K) * np.exp(-LAMBDA_PER_KM * xi)
    dt_exp = LAMBDA_PER_KM * decay * ((r0_km + Z10_KM) / (r0_km + z_km)) ** 2
    conditions = [z_km < Z8_KM, z_km < Z9_KM, z_km < Z10_KM]
    temperature = np.select(
        conditions,
        [np.full_like(z_km, T7_K), t_ellipse, T9_K + LK9_K_PER_KM * (z_km - Z9_KM)],
        default=T_INF_K - decay,
    )
    gradient = np.select(
        conditions,
        [np.zeros_like(z_km), dt_ellipse, np.full_like(z_km, LK9_K_PER_KM)],
        default=dt_exp,
    )
    return temperature, gradient


def _eddy_diffusion(z_km: FloatArray) -> FloatArray:
    """Eddy-diffusion coefficient K(Z) [m^2/s] (eqs. 7a-7c)."""
    shape = EDDY_SHAPE_KM2 - (z_km - Z_EDDY_BASE_KM) ** 2  # -> 0 at Z_EDDY_TOP_KM
    inside = (z_km >= Z_EDDY_BASE_KM) & (z_km < Z_EDDY_TOP_KM) & (shape > 0.0)
    exponent = 1.0 - EDDY_SHAPE_KM2 / np.where(inside, shape, EDDY_SHAPE_KM2)
    k = np.where(z_km < Z_EDDY_BASE_KM, K7_M2_PER_S, K7_M2_PER_S * np.exp(exponent))
    return np.where((z_km >= Z_EDDY_BASE_KM) & ~inside, 0.0, k)


def _flux_term_per_m(species: str, z_km: FloatArray) -> FloatArray:
    """Vertical-transport term v_i / (D_i + K) [1/m] (Table 7)."""
    d = z_km - FLUX_U_KM[species]
    term = FLUX_Q_PER_KM3[species] * d**2 * np.exp(-FLUX_W_PER_KM3[species] * d**3)
    if species == "O":
        d2 = np.maximum(FLUX_U2_O_KM - z_km, 0.0)
        term = term + FLUX_Q2_O_PER_KM3 * d2**2 * np.exp(-FLUX_W2_O_PER_KM3 * d2**3)
    return term / M_PER_KM


def _cumulative_trapezoid(y: FloatArray, x: FloatArray) -> FloatArray:
    """Running integral of y over x from x[0], trapezoidal rule (zero-length steps add 0)."""
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))
    return out


def _upper_grid() -> tuple[FloatArray, FloatArray]:
    """Integration nodes [km] and the midpoint of the segment each node belongs to [km].

    Each segment between GRID_BREAKS_KM carries its own end nodes, so a break appears twice;
    the zero-length step between the twins lets an integrand jump there (e.g. M at 100 km).
    """
    nodes: list[FloatArray] = []
    mids: list[FloatArray] = []
    for lo, hi in zip(GRID_BREAKS_KM[:-1], GRID_BREAKS_KM[1:], strict=True):
        step = GRID_STEP_LOW_KM if hi <= GRID_STEP_SWITCH_KM else GRID_STEP_HIGH_KM
        z = np.linspace(lo, hi, int(round((hi - lo) / step)) + 1)
        nodes.append(z)
        mids.append(np.full_like(z, 0.5 * (lo + hi)))
    return np.concatenate(nodes), np.concatenate(mids)


@lru_cache(maxsize=1)
def _upper_number_density_table() -> dict[str, tuple[FloatArray, FloatArray]]:
    """Per species: grid Z [km] (strictly increasing) and ln n_i [ln(1/m^3)] on it.

    The grid spans 86-1000 km for N2, O, O2, Ar, He and 150-1000 km for H.

    Diffusion equations of Part 1 (f_i: eq. 36; D_i: eq. 8; K: eqs. 7a-7c; H: eqs. 39-40):
    for i = N2, O, O2, Ar, He
        n_i(Z) = n_i(Z7) (T7 / T) exp(-int_Z7^Z [f_i + v_i / (D_i + K)] dZ),
        f_i = g / (R* T) D_i / (D_i + K) (M_i + M K / D_i + alpha_i R* (dT/dZ) / g),
    (for N2: f = M g / (R* T), M = M0 below 100 km, M(N2) above); for H, 150-1000 km,
        n_H(Z) = (T11 / T)^(1+alpha) exp(-tau(Z)) [n_H(Z11) + int_Z^Z11 phi / D_H
                 (T / T11)^(1+alpha) exp(tau) dZ],   tau(Z) = int_Z11^Z M_H g / (R* T) dZ.
    """
    z_km, mid_km = _upper_grid()
    z_m = z_km * M_PER_KM
    t, dt_dz_km = _upper_temperature(z_km)
    dt_dz = dt_dz_km / M_PER_KM
    g = _gravity(z_m)
    k_eddy = _eddy_diffusion(z_km)
    mixed = mid_km < Z_MIXED_TOP_KM
    n: dict[str, FloatArray] = {}

    m_n2 = np.where(mixed, M0, MOLECULAR_WEIGHT["N2"])
    integral = _cumulative_trapezoid(m_n2 * g / (R_STAR * t), z_m)
    n["N2"] = N_AT_Z7_PER_M3["N2"] * (T7_K / t) * np.exp(-integral)

    for species in ("O", "O2", "Ar", "He"):
        background = DIFFUSION_BACKGROUND[species]
        n_bg = np.sum([n[s] for s in background], axis=0)
        m_bg = np.sum([n[s] * MOLECULAR_WEIGHT[s] for s in background], axis=0) / n_bg
        m_mean = np.where(mixed, M0, m_bg)
        diff = DIFFUSION_A_PER_M_S[species] / n_bg * (t / DIFFUSION_T_REF_K) ** DIFFUSION_B[species]
        share = diff / (diff + k_eddy)  # D / (D + K); 1 where K = 0
        f = (g / (R_STAR * t)) * (
            share * (MOLECULAR_WEIGHT[species] + ALPHA_THERMAL[species] * R_STAR * dt_dz / g)
            + (1.0 - share) * m_mean
        )
        integral = _cumulative_trapezoid(f + _flux_term_per_m(species, z_km), z_m)
        n[species] = N_AT_Z7_PER_M3[species] * (T7_K / t) * np.exp(-integral)

    # hydrogen, on the part of the grid at and above 150 km
    hi = mid_km > Z_H_BASE_KM
    z_h_m, t_h = z_m[hi], t[hi]
    t11 = float(_upper_temperature(np.array([Z11_KM]))[0][0])
    tau = _cumulative_trapezoid(MOLECULAR_WEIGHT["H"] * g[hi] / (R_STAR * t_h), z_h_m)
    tau = tau - np.interp(Z11_KM * M_PER_KM, z_h_m, tau)
    background = DIFFUSION_BACKGROUND["H"]
    n_bg = np.sum([n[s][hi] for s in background], axis=0)
    diff_h = DIFFUSION_A_PER_M_S["H"] / n_bg * (t_h / DIFFUSION_T_REF_K) ** DIFFUSION_B["H"]
    power = 1.0 + ALPHA_THERMAL["H"]
    flux = np.where(
        mid_km[hi] < Z11_KM, PHI_H_PER_M2_S / diff_h * (t_h / t11) ** power * np.exp(tau), 0.0
    )
    flux_integral = _cumulative_trapezoid(flux, z_h_m)
    n_h_hi = (
        (t11 / t_h) ** power
        * np.exp(-tau)
        * (N_H_AT_Z11_PER_M3 + flux_integral[-1] - flux_integral)
    )

    def strictly_increasing(z: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray]:
        keep = np.concatenate(([True], np.diff(z) > 0.0))  # drop the twin nodes
        return z[keep], np.log(values[keep])

    table = {s: strictly_increasing(z_km, n[s]) for s in SPECIES[:-1]}
    table["H"] = strictly_increasing(z_km[hi], n_h_hi)
    return table


def _upper_atmosphere(z_m: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """T [K], P [Pa], rho [kg/m^3], C_s [m/s] for geometric Z [m] from 86 to 1000 km.

    P = (sum n_i) k T (eq. 33c), rho = sum(n_i M_i) / N_A (eq. 42), M = sum(n_i M_i) / sum(n_i)
    (eq. 20); C_s = sqrt(gamma R* T_M / M0) with T_M = T M0 / M (eqs. 21, 50), see module doc.
    """
    z_km = z_m / M_PER_KM
    table = _upper_number_density_table()
    temperature, _ = _upper_temperature(z_km)
    n_total = np.zeros_like(z_km)
    mass = np.zeros_like(z_km)
    for s in SPECIES:
        grid_km, log_n = table[s]
        n_s = np.exp(np.interp(z_km, grid_km, log_n))
        if s == "H":
            n_s = np.where(z_km >= Z_H_BASE_KM, n_s, 0.0)
        n_total += n_s
        mass += n_s * MOLECULAR_WEIGHT[s]
    pressure = n_total * K_BOLTZMANN * temperature
    density = mass / N_AVOGADRO
    mean_weight = mass / n_total
    speed_of_sound = np.sqrt(GAMMA * R_STAR * temperature / mean_weight)
    return temperature, pressure, density, speed_of_sound


def us76(altitude_ft: npt.ArrayLike) -> US76State:
    """US76 temperature [K], pressure [lbf/ft^2], density [slug/ft^3], sound speed [ft/s].

    altitude_ft: geometric altitude [ft], scalar or array; valid from -5 km to 1000 km
    (-16404.2 ft to 3280839.9 ft).  Raises ValueError naming `altitude_ft` for NaN or for
    altitudes outside that range.  Vectorized; outputs have the input's shape.
    """
    alt_ft = np.asarray(altitude_ft, dtype=np.float64)
    if np.isnan(alt_ft).any():
        raise ValueError("altitude_ft contains NaN")
    z_m = alt_ft * M_PER_FT
    if (z_m > Z_MAX_M + Z_TOLERANCE_M).any():
        raise ValueError(
            f"altitude_ft above the US76 limit of 1000 km ({Z_MAX_M / M_PER_FT:.1f} ft): "
            f"max {alt_ft.max():.6g} ft"
        )
    if (z_m < Z_MIN_M - Z_TOLERANCE_M).any():
        raise ValueError(
            f"altitude_ft below the US76 limit of -5 km ({Z_MIN_M / M_PER_FT:.1f} ft): "
            f"min {alt_ft.min():.6g} ft"
        )
    z_m = np.clip(z_m, Z_MIN_M, Z_MAX_M).ravel()
    temperature = np.empty_like(z_m)
    pressure = np.empty_like(z_m)
    density = np.empty_like(z_m)
    speed = np.empty_like(z_m)
    low = z_m < Z7_KM * M_PER_KM
    for mask, model in ((low, _lower_atmosphere), (~low, _upper_atmosphere)):
        if mask.any():
            temperature[mask], pressure[mask], density[mask], speed[mask] = model(z_m[mask])
    shape = alt_ft.shape
    return US76State(
        temperature_k=temperature.reshape(shape),
        pressure_psf=(pressure * PSF_PER_PA).reshape(shape),
        density_slug_ft3=(density * SLUG_FT3_PER_KG_M3).reshape(shape),
        speed_of_sound_fps=(speed / M_PER_FT).reshape(shape),
    )
