"""Steering laws: angle-of-attack table vs relative velocity, and relative pitch commands.

Thesis 4.1.1: alpha is tabulated at 10 relative-velocity nodes (constants.ALPHA_NODES_VR_FPS)
with linear interpolation between them and linear extrapolation beyond. Guidance (P/C, NN)
commands the relative Euler pitch theta_R instead: the body x-axis elevation above the local
horizontal, so alpha = theta_R - gamma_air in the pitch plane (no bank, no sideslip).
"""

from collections.abc import Sequence
from typing import Any

import casadi as ca

from sim_core.models import constants as C


def alpha_from_table(
    v_r_fps: Any, alpha_nodes_rad: Any, nodes_fps: Sequence[float] = C.ALPHA_NODES_VR_FPS
) -> Any:
    """Piecewise-linear alpha(v_R) [rad] through the node values, linear beyond both ends.

    Written as a sum of hinge functions so the node values may be symbols (optimizer).
    """
    b = nodes_fps
    n = len(b)
    slopes = [
        (alpha_nodes_rad[i + 1] - alpha_nodes_rad[i]) / (b[i + 1] - b[i]) for i in range(n - 1)
    ]
    a = alpha_nodes_rad[0] + slopes[0] * (v_r_fps - b[0])
    for i in range(1, n - 1):
        a = a + (slopes[i] - slopes[i - 1]) * ca.fmax(v_r_fps - b[i], 0.0)
    return a


def alpha_from_pitch(pitch_rad: Any, gamma_air_rad: Any) -> Any:
    """alpha [rad] for a commanded relative pitch theta_R given the air-relative gamma."""
    return pitch_rad - gamma_air_rad


def table_steering(kin: Any, alpha_nodes_rad: Any) -> Any:
    """Steering law: alpha from the node table at the state's relative velocity."""
    return alpha_from_table(kin.v_r_fps, alpha_nodes_rad)


def pitch_steering(kin: Any, pitch_rad: Any) -> Any:
    """Steering law: hold the commanded relative pitch (a 1-vector)."""
    return alpha_from_pitch(pitch_rad[0], kin.gamma_air_rad)


def direct_steering(kin: Any, alpha_rad: Any) -> Any:
    """Steering law: the angle of attack itself is the control (free-control optimum)."""
    return alpha_rad[0]
