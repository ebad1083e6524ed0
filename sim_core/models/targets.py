"""The MECO target conditions of thesis eq. 4.9, as one CasADi function of the state.

TARGETS(x) = (mean perigee altitude [nmi], mean apogee altitude [nmi], geodetic altitude [ft],
inertial flight path angle [deg]); the ranges and tolerances are in `constants` and
`results`. Used by the optimizer's constraints and the guidance inner loops.
"""

import casadi as ca

from sim_core.models import constants as C
from sim_core.models import frames
from sim_core.models.dynamics import N_STATE
from sim_core.models.orbit import apsides_expr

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


def _targets() -> ca.Function:
    x = ca.SX.sym("x", N_STATE)
    r, v = x[0:3], x[3:6]
    per, apo, _, _ = apsides_expr(r, v)
    sl, cl, h = frames.geodetic_sc(r)
    rxy = ca.sqrt(r[0] * r[0] + r[1] * r[1])
    n, e, d = frames.ned_basis_sc(sl, cl, r[1] / rxy, r[0] / rxy)
    _, _, fpa = frames.local_horizontal(v, n, e, d)
    return ca.Function(
        "targets", [x], [ca.vertcat(per / C.FT_PER_NMI, apo / C.FT_PER_NMI, h, fpa / C.DEG)]
    )


TARGETS = _targets()
