"""PEG's thrust integrals of the rocket equation, with the 3 g throttle-down known to them.

The guidance's model of the stage (`PegVehicle`, `peg_vehicle`): vacuum thrust F of all
engines at the initial throttle (the thesis': 90%, thesis 3.3.2), exhaust velocity vex = Isp
g0, and the sensed-acceleration limit a_lim (the thesis': 3 g0; a vehicle without one:
NO_ACCEL_LIMIT_FPS2). From a mass m0 the burn has at most two phases:

1. constant thrust while F / m < a_lim: a(t) = vex / (tau - t), tau = m0 vex / F
   (Tsiolkovsky), for t1 = tau (1 - a0 / a_lim) seconds (until m = F / a_lim);
2. constant acceleration a_lim after that (the throttle follows the mass down), which is how
   the Shuttle's UPFG treats its 3 g phase (McHenry et al. 1979, "Space Shuttle Ascent
   Guidance, Navigation, and Control", J. Astronaut. Sci. 27(1); Jaggers 1977).

Thrust integrals over the burn time to go T (Jaggers 1977, eqs. of the linear-tangent
solution; our own notation, the moments of the thrust acceleration):

    L = int_0^T a dt,  J = int_0^T a t dt,  P = int_0^T a t^2 dt,
    S = int_0^T int_0^t a ds dt = L T - J,   Q = int_0^T int_0^t a s ds dt = J T - P,

so that flying the steering i_F(t) = lambda + lambda_dot (t - t_lambda) (first order in the
turning rate) adds the velocity L lambda + (J - L t_lambda) lambda_dot and the position
S lambda + (Q - S t_lambda) lambda_dot. Units: ft, s, slug; accelerations ft/s^2.
"""

from dataclasses import dataclass
from functools import cache
from typing import Any

import casadi as ca

from sim_core.models import constants as C
from sim_core.models.vehicle_numbers import NO_ACCEL_LIMIT_FPS2


@dataclass(frozen=True)
class PegVehicle:
    """What the guidance knows of the stage: thrust [lbf], exhaust velocity [ft/s] and the
    acceleration limit [ft/s^2] (nominal values; the case's dispersions are not known)."""

    thrust_lb: float
    vex_fps: float
    accel_limit_fps2: float

    def as_vector(self) -> list[float]:
        return [self.thrust_lb, self.vex_fps, self.accel_limit_fps2]


def peg_vehicle(
    throttle_initial: float,
    engine_count: int,
    thrust_vacuum_lbf: float,
    isp_s: float,
    accel_limit_g: float | None,
) -> PegVehicle:
    """The stage PEG knows: `engine_count` engines of vacuum thrust `thrust_vacuum_lbf` [lbf]
    at `throttle_initial`, vex = Isp [s] g0, the limit [g] times g0. Without a limit (None),
    NO_ACCEL_LIMIT_FPS2 (the dynamics' own "no limit", far above any thrust-to-weight): the
    constant-thrust phase then lasts all but ~1e-11 of tau, and the compiled code sees finite
    numbers only (an infinite limit would make a0 / a_lim and the phase split 0 * inf)."""
    limit_fps2 = NO_ACCEL_LIMIT_FPS2 if accel_limit_g is None else accel_limit_g * C.G0_FPS2
    return PegVehicle(
        throttle_initial * engine_count * thrust_vacuum_lbf, isp_s * C.G0_FPS2, limit_fps2
    )


@dataclass(frozen=True)
class Phases:
    """The burn from a mass: constant-thrust phase of t1 [s] (tau [s], its Tsiolkovsky
    time constant at the start) giving dv1 [ft/s]; then constant acceleration a_lim.
    Fields are CasADi expressions or floats (every function here works on both)."""

    t1_s: Any
    tau_s: Any
    dv1_fps: Any
    vex_fps: Any
    accel_limit_fps2: Any


def phases(thrust_lb: Any, vex_fps: Any, accel_limit_fps2: Any, mass_slug: Any) -> Phases:
    """Split the burn from mass_slug into its constant-thrust and 3 g phases."""
    a0 = thrust_lb / mass_slug
    tau = mass_slug * vex_fps / thrust_lb
    t1 = ca.fmax(tau * (1.0 - a0 / accel_limit_fps2), 0.0)
    dv1 = vex_fps * ca.log(tau / (tau - t1))
    return Phases(t1, tau, dv1, vex_fps, accel_limit_fps2)


def burn_time_s(ph: Phases, vgo_fps: Any) -> Any:
    """Burn time [s] that gives the velocity to be gained vgo [ft/s] (inverse of L(T))."""
    in_first = ph.tau_s * (1.0 - ca.exp(-ca.fmin(vgo_fps, ph.dv1_fps) / ph.vex_fps))
    return ca.if_else(
        vgo_fps <= ph.dv1_fps, in_first, ph.t1_s + (vgo_fps - ph.dv1_fps) / ph.accel_limit_fps2
    )


def moments(ph: Phases, t_s: Any) -> tuple[Any, Any, Any]:
    """(L [ft/s], J [ft], P [ft s]) of the thrust acceleration over [0, t]."""
    t1 = ca.fmin(t_s, ph.t1_s)  # a = vex / (tau - t): closed forms of int t^k vex / (tau - t)
    l1 = ph.vex_fps * ca.log(ph.tau_s / (ph.tau_s - t1))
    j1 = ph.tau_s * l1 - ph.vex_fps * t1
    p1 = ph.tau_s * j1 - 0.5 * ph.vex_fps * t1 * t1
    t2 = ca.fmax(t_s - t1, 0.0)  # constant a over [t1, t1 + t2]: moments shifted by t1
    a = ph.accel_limit_fps2
    l2, j2, p2 = a * t2, 0.5 * a * t2 * t2, a * t2 * t2 * t2 / 3.0
    return l1 + l2, j1 + j2 + t1 * l2, p1 + p2 + 2.0 * t1 * j2 + t1 * t1 * l2


@dataclass(frozen=True)
class ThrustIntegrals:
    """L [ft/s], J [ft], S [ft], Q [ft s] over the burn time T [s] (module docstring)."""

    T_s: Any
    L: Any
    J: Any
    S: Any
    Q: Any


def thrust_integrals(ph: Phases, t_s: Any) -> ThrustIntegrals:
    """The thrust integrals over a burn of t_s seconds from the start of `ph`."""
    big_l, big_j, big_p = moments(ph, t_s)
    return ThrustIntegrals(t_s, big_l, big_j, big_l * t_s - big_j, big_j * t_s - big_p)


@cache
def _numeric() -> ca.Function:
    v = ca.SX.sym("vehicle", 3)
    m, vgo, t = ca.SX.sym("m"), ca.SX.sym("vgo"), ca.SX.sym("t")
    ph = phases(v[0], v[1], v[2], m)
    ti = thrust_integrals(ph, t)
    return ca.Function(
        "peg_integrals", [v, m, vgo, t], [burn_time_s(ph, vgo), ti.L, ti.J, ti.S, ti.Q, ph.t1_s]
    )


def integrals(vehicle: PegVehicle, mass_slug: float, t_s: float) -> ThrustIntegrals:
    """Numbers of `thrust_integrals` for the vehicle from mass_slug over t_s seconds."""
    out = _numeric()(vehicle.as_vector(), mass_slug, 0.0, t_s)
    return ThrustIntegrals(t_s, *(float(o) for o in out[1:5]))


def burn_time(vehicle: PegVehicle, mass_slug: float, vgo_fps: float) -> float:
    """Numbers of `burn_time_s`: the burn [s] from mass_slug that gives vgo_fps."""
    return float(_numeric()(vehicle.as_vector(), mass_slug, vgo_fps, 0.0)[0])
