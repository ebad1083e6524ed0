"""The planet's numbers the compiled dynamics take at run time (thesis 3.1-3.2), not as literals.

`PlanetNumbers` holds, in the code's units, what gravity (`gravity`) and the frames (`frames`:
the geodetic ellipsoid, the rotation) read, with the derived floats Python computed from the
constants before they became inputs (the ellipsoid's e^2 and e'^2), so that a planet flown
from its numbers does the same arithmetic as when they were constants. The zonal harmonics are
carried up to J_DEGREE (the thesis' J8), the missing ones as exact zeros (a zero term adds
exactly 0); a planet with more terms is refused (`from_definition`). `vector()` is its part of
the case scalars (`dynamics.N_SCALARS`); `symbolic(v)` reads it back inside a graph.
`THESIS` is the thesis' planet (`constants`).
"""

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from sim_core.models import constants as C

if TYPE_CHECKING:
    from sim_core.definition.planet import Planet

J_DEGREE = 8  # zonal harmonics J2..J8 are inputs (the thesis' table 3.1)


@dataclass(frozen=True)
class PlanetNumbers:
    """Gravity and ellipsoid numbers (floats, or CasADi entries inside a graph)."""

    mu_ft3_s2: Any  # gravitational parameter [ft^3/s^2]
    radius_equatorial_ft: Any  # a [ft]
    radius_polar_ft: Any  # b [ft]
    e2: Any  # first eccentricity squared, 1 - (b/a)^2 [-]
    ep2: Any  # second eccentricity squared, e2 / (1 - e2) [-]
    rotation_rate_rad_s: Any  # [rad/s]
    # products and negations the equations use, folded as Python folded the constants (an
    # input negated or multiplied inside the graph would add nodes, and a node more reorders
    # the derivatives' sums): -mu, e2 a, e'2 b, a^2, -omega
    minus_mu_ft3_s2: Any
    e2_a_ft: Any
    ep2_b_ft: Any
    a2_ft2: Any
    minus_rotation_rate_rad_s: Any
    j_zonal: tuple[Any, ...]  # J2..J_DEGREE [-]
    j_zonal_n1: tuple[Any, ...]  # (n + 1) J_n, n = 2..J_DEGREE [-]

    def vector(self) -> np.ndarray:
        """The numbers as the case scalars' part, in field order (the J terms last); made once
        per instance and read-only (the guidance loops pass it to every compiled call)."""
        v = self.__dict__.get("_vector")
        if v is None:
            head = [getattr(self, f.name) for f in fields(self)][:-2]
            v = np.asarray([*head, *self.j_zonal, *self.j_zonal_n1], dtype=float)
            v.setflags(write=False)
            object.__setattr__(self, "_vector", v)  # a cache, not a field: frozen all the same
        return v

    @classmethod
    def symbolic(cls, v: Any) -> "PlanetNumbers":
        """The fields read from a CasADi vector laid out as `vector()`."""
        names = [f.name for f in fields(cls)][:-2]
        head = {name: v[i] for i, name in enumerate(names)}
        nj = J_DEGREE - 1
        j = tuple(v[len(names) + k] for k in range(nj))
        j_n1 = tuple(v[len(names) + nj + k] for k in range(nj))
        return cls(**head, j_zonal=j, j_zonal_n1=j_n1)


N_NUMBERS = len(fields(PlanetNumbers)) - 2 + 2 * (J_DEGREE - 1)


def numbers(
    mu: float, a_ft: float, b_ft: float, omega_rad_s: float, j_zonal: tuple[float, ...]
) -> PlanetNumbers:
    """A planet's numbers from its constants (J2.. padded with zeros to J_DEGREE)."""
    if len(j_zonal) > J_DEGREE - 1:
        raise ValueError(f"zonal harmonics beyond J{J_DEGREE} are not supported")
    e2 = 1.0 - (b_ft / a_ft) ** 2
    ep2 = e2 / (1.0 - e2)
    j = (*j_zonal, *(0.0,) * (J_DEGREE - 1 - len(j_zonal)))
    return PlanetNumbers(
        mu_ft3_s2=mu,
        radius_equatorial_ft=a_ft,
        radius_polar_ft=b_ft,
        e2=e2,
        ep2=ep2,
        rotation_rate_rad_s=omega_rad_s,
        minus_mu_ft3_s2=-mu,
        e2_a_ft=e2 * a_ft,
        ep2_b_ft=ep2 * b_ft,
        a2_ft2=a_ft * a_ft,
        minus_rotation_rate_rad_s=-omega_rad_s,
        j_zonal=j,
        j_zonal_n1=tuple((k + 3) * jn for k, jn in enumerate(j)),
    )


def from_definition(planet: "Planet") -> PlanetNumbers:
    """The numbers of a resolved `sim_core.definition` planet (ValueError beyond J_DEGREE)."""
    return numbers(
        planet.mu_ft3_s2,
        planet.radius_equatorial_ft,
        planet.polar_radius_ft,
        planet.rotation_rate_rad_s,
        tuple(planet.j_zonal),
    )


THESIS = numbers(C.MU_FT3_S2, C.RE_EQUATORIAL_FT, C.RE_POLAR_FT, C.OMEGA_EARTH_RAD_S, C.J_ZONAL)
