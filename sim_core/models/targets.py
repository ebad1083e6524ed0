"""The MECO target conditions of thesis eq. 4.9, as one CasADi function of the state.

TARGETS(x) = (mean perigee altitude [nmi], mean apogee altitude [nmi], geodetic altitude [ft],
inertial flight path angle [deg]) on the thesis' planet (its constants as literals);
PLANET_TARGETS(x, planet) the same on a planet's numbers (`planet_numbers.PlanetNumbers`, a
graph input as in the dynamics). A `Box` is a mission's ranges of the four with the planet
they are measured on. Used by the optimizer's constraints and the guidance inner loops.

Near a circular orbit the apsides are not smooth functions of the state (they are a (1 -+ e)
with e = sqrt(e^2): the derivative grows without bound as e -> 0), which stalls a Newton
method aiming at a circular orbit. ROUND_TARGETS(x, planet) gives instead the mean altitude
(a - REm [nmi]) and (a e / ROUND_SCALE_FT)^2 = (a^2 - a |r x v|^2 / mu) / ROUND_SCALE_FT^2,
both smooth, then the same altitude and flight path angle; `Box.round_bounds` maps a box
onto their ranges (the square inscribed in the apsides' rectangle).
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from sim_core.models import constants as C
from sim_core.models import frames, planet_numbers
from sim_core.models.dynamics import N_STATE, geodetic_on
from sim_core.models.orbit import apsides_expr
from sim_core.models.planet_numbers import PlanetNumbers

NAMES = ("perigee_altitude_nmi", "apogee_altitude_nmi", "altitude_gd_ft", "flight_path_i_deg")
LOWER = (
    C.TARGET_PERIGEE_NMI[0],
    C.TARGET_APOGEE_NMI[0],
    C.TARGET_ALTITUDE_GD_FT[0],
    C.TARGET_FLIGHT_PATH_I_DEG[0],
)
UPPER = (
    C.TARGET_PERIGEE_NMI[1],
    C.TARGET_APOGEE_NMI[1],
    C.TARGET_ALTITUDE_GD_FT[1],
    C.TARGET_FLIGHT_PATH_I_DEG[1],
)


def _flight_path_deg(r: ca.SX, v: ca.SX, sl: ca.SX, cl: ca.SX) -> ca.SX:
    rxy = ca.sqrt(r[0] * r[0] + r[1] * r[1])
    n, e, d = frames.ned_basis_sc(sl, cl, r[1] / rxy, r[0] / rxy)
    _, _, fpa = frames.local_horizontal(v, n, e, d)
    return fpa / C.DEG


def _targets() -> ca.Function:
    x = ca.SX.sym("x", N_STATE)
    r, v = x[0:3], x[3:6]
    per, apo, _, _ = apsides_expr(r, v)
    sl, cl, h = frames.geodetic_sc(r)
    return ca.Function(
        "targets",
        [x],
        [ca.vertcat(per / C.FT_PER_NMI, apo / C.FT_PER_NMI, h, _flight_path_deg(r, v, sl, cl))],
    )


ROUND_SCALE_FT = 100.0  # the unit of a e in ROUND_TARGETS [ft]


def _planet_targets(round_form: bool) -> ca.Function:
    """PLANET_TARGETS, or with `round_form` ROUND_TARGETS (module docstring)."""
    x = ca.SX.sym("x", N_STATE)
    pv = ca.SX.sym("planet", planet_numbers.N_NUMBERS)
    planet = PlanetNumbers.symbolic(pv)
    r, v = x[0:3], x[3:6]
    mu = planet.mu_ft3_s2
    radius_mean = 0.5 * (planet.radius_equatorial_ft + planet.radius_polar_ft)  # eq. 3.1
    per, apo, _, energy = apsides_expr(r, v, mu, radius_mean)
    if round_form:
        a = -mu / (2.0 * energy)
        hv = ca.cross(r, v)
        orbit = (
            (a - radius_mean) / C.FT_PER_NMI,
            (a * a - a * ca.dot(hv, hv) / mu) / ROUND_SCALE_FT**2,
        )
    else:
        orbit = (per / C.FT_PER_NMI, apo / C.FT_PER_NMI)
    sl, cl, h = geodetic_on(r, planet)
    name = "round_targets" if round_form else "planet_targets"
    return ca.Function(name, [x, pv], [ca.vertcat(*orbit, h, _flight_path_deg(r, v, sl, cl))])


TARGETS = _targets()
PLANET_TARGETS = _planet_targets(round_form=False)
ROUND_TARGETS = _planet_targets(round_form=True)


@dataclass(frozen=True)
class Box:
    """A mission's eq. 4.9 ranges (TARGETS order and units) and the planet they are measured
    on: its `PlanetNumbers.vector()`, or None for the thesis' (TARGETS' literals)."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    planet: tuple[float, ...] | None = None

    @property
    def round(self) -> bool:
        """Whether a circular orbit lies in the box (its apsides' ranges overlap): then the
        NLP aims with ROUND_TARGETS."""
        return self.lower[1] <= self.upper[0]

    def values(self, x: np.ndarray) -> np.ndarray:
        """The four targets of a state (8) [nmi, nmi, ft, deg]."""
        out = TARGETS(x) if self.planet is None else PLANET_TARGETS(x, self.planet)
        return np.asarray(out).ravel()

    def round_values(self, x: np.ndarray) -> np.ndarray:
        """ROUND_TARGETS of a state (8) on the box's planet."""
        planet = self.planet or tuple(planet_numbers.THESIS.vector())
        return np.asarray(ROUND_TARGETS(x, planet)).ravel()

    def round_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """ROUND_TARGETS' (lower, upper) ranges inside the box: the mean altitude m and half
        the apsides' difference d within w / 2 of the rectangle's centre, w the smaller of
        its half-widths, so that the apsides m -+ d stay in their ranges; d as
        (d [ft] / ROUND_SCALE_FT)^2. The flight path angle is left free: on such an orbit it
        is at most asin(e), within the box's (and constraining it as well would make the
        constraints degenerate where e -> 0, their multipliers unbounded); the altitude's
        lower end moves down by w, off the inscribed square's corner m - d (where its
        gradient would be a combination of m's and d's: degenerate again)."""
        (p0, q0), (p1, q1) = self.lower[:2], self.upper[:2]
        w = 0.5 * min(p1 - p0, q1 - q0)
        m, d = 0.25 * (p0 + p1 + q0 + q1), 0.25 * (q0 + q1 - p0 - p1)
        d_lo, d_hi = (max(0.0, d - 0.5 * w), d + 0.5 * w)
        unit = C.FT_PER_NMI / ROUND_SCALE_FT
        return (
            np.r_[m - 0.5 * w, (d_lo * unit) ** 2, self.lower[2] - w * C.FT_PER_NMI, -90.0],
            np.r_[m + 0.5 * w, (d_hi * unit) ** 2, self.upper[2], 90.0],
        )

    def residuals(self, g: np.ndarray) -> dict[str, float]:
        """How far each target value lies outside its range (0 inside), in its own unit."""
        lo, hi = np.array(self.lower), np.array(self.upper)
        miss = np.maximum(lo - g, 0.0) + np.maximum(g - hi, 0.0)
        return {name: float(m) for name, m in zip(NAMES, miss, strict=True)}


THESIS_BOX = Box(LOWER, UPPER)
