"""Static trim in the pitch plane by engine gimbal (thesis 3.3.4, eq. 3.2: sum M_theta = 0).

Geometry: body reference frame with origin at the nose, X aft, Z up (thesis fig. 3.5/3.7);
CG at 60% X, 6% Z and the aero reference point at 67% X on the axis, as fractions of the
73.2 ft reference length; gimbal points of table 3.2. Moments are taken about the CG in body
axes (x forward, z down); pitching moment positive nose-up: M = z F_x - x F_z.

All engines gimbal by the same angle delta in the pitch plane; engine thrust direction in body
axes is (cos delta, 0, sin delta), so positive delta tilts the thrust toward body +z (down).
Solving  M_aero + T_e (Z cos delta - X sin delta) = 0  in closed form (X, Z: sums of the engine
lever arms) gives delta = asin(-M_aero / (T_e R)) - beta, smooth in every argument.
"""

import math
from typing import Any

import casadi as ca

from sim_core.models import constants as C

L = C.AERO_REF_LENGTH_FT
_CG = (C.CG_X_FRACTION * L, C.CG_Z_FRACTION * L)


def to_body(x_ref_ft: float, z_ref_ft: float) -> tuple[float, float]:
    """Body-reference point (X aft, Z up) -> body axes about the CG (x forward, z down) [ft]."""
    return -(x_ref_ft - _CG[0]), -(z_ref_ft - _CG[1])


AERO_REF_BODY_FT = to_body(C.AERO_REF_X_FRACTION * L, 0.0)
ENGINE_ARMS_FT = tuple(to_body(x, z) for x, _, z in C.GIMBAL_POINTS_FT)
_X_SUM = sum(x for x, _ in ENGINE_ARMS_FT)
_Z_SUM = sum(z for _, z in ENGINE_ARMS_FT)
_R = math.hypot(_X_SUM, _Z_SUM)
_BETA = math.atan2(_Z_SUM, -_X_SUM)


def aero_moment_ft_lb(ca_axial: Any, cn_normal: Any, cm: Any, qs_lb: Any) -> Any:
    """Aero pitching moment about the CG [ft lbf] from axial/normal force and CM.

    Axial force acts along body -x, normal force along body -z (up), at the aero
    reference point; CM is about that point, on the reference length.
    """
    xa, za = AERO_REF_BODY_FT
    fx, fz = -ca_axial * qs_lb, -cn_normal * qs_lb
    return cm * qs_lb * L + za * fx - xa * fz


def gimbal_cos_sin(aero_moment: Any, thrust_total_lb: Any) -> tuple[Any, Any]:
    """(cos, sin) of the gimbal angle that zeroes the pitch moment about the CG.

    delta = asin(c) - beta with c = -M_aero / (T_e R) clipped to +-0.5 (beyond that the
    engines cannot trim the vehicle); expanded without trigonometric calls.
    """
    t_e = ca.fmax(thrust_total_lb / C.N_ENGINES, 1.0)
    c = ca.fmin(ca.fmax(-aero_moment / (t_e * _R), -0.5), 0.5)
    cc = ca.sqrt(1.0 - c * c)
    cb, sb = math.cos(_BETA), math.sin(_BETA)
    return cc * cb + c * sb, c * cb - cc * sb
