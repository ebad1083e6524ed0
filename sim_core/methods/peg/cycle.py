"""One PEG guidance cycle: the target conditions and the iteration on the velocity to be gained.

Powered Explicit Guidance in the form of the Shuttle's ascent PEG / UPFG (Jaggers 1977,
"An explicit solution to the exoatmospheric powered flight guidance and trajectory
optimization problem for rocket propelled vehicles", AIAA 77-1051; McHenry, Brand, Long,
Cockrell, Thibodeau 1979, "Space Shuttle Ascent Guidance, Navigation, and Control", J.
Astronaut. Sci. 27(1)), written from the equations. Steering is linear tangent to first
order, i_F(t) = unit(lambda + lambda_dot (t - t_lambda)), with lambda along the velocity to
be gained vgo and lambda_dot (normal to lambda) from the position to be gained rgo.

Each cycle iterates, from the previous cycle's vgo less the thrust velocity sensed since:

1. burn time to go T from |vgo| and the thrust integrals L, J, S, Q (`peg.thrust`, the 3 g
   phase included); lambda = vgo / |vgo|, t_lambda = J / L;
2. gravity over the burn by a 3-point predictor: g at the current position, at the predicted
   mid-burn position and at the predicted cutoff rp (quadratic in time): v_grav =
   T (g0 + 4 g_m + g_p) / 6, r_grav = T^2 (g0 / 6 + g_m / 3) (the shared zonal gravity of
   the case's planet, `gravity.planet_acceleration`);
3. rgo = rd - (r + v T + r_grav), its downrange component replaced so that lambda . rgo = S
   (the downrange position is free, as in UPFG's ascent mode); lambda_dot = (rgo - S lambda)
   / (Q - S t_lambda), set to zero once T < POSITION_FREEZE_S (the position is no longer
   controlled: 1 / (Q - S t_lambda) grows as T^-3), limited to LAMBDA_DOT_MAX_RAD_S;
4. predicted cutoff rp = r + v T + r_grav + S lambda + (Q - S t_lambda) lambda_dot;
5. target update (`Target`): rd = the radius of the insertion altitude above the ellipsoid
   at rp, along rp's direction in the current orbit plane; vd = the target orbit's velocity
   at the radius |rp| (vis-viva and the angular momentum of the target orbit, e.g. the
   thesis' 50 x 100 nmi, ascending branch), so the apsides are right wherever the cutoff
   radius lands;
6. vgo = vd - v - v_grav, relaxed: vgo <- (1 - w) vgo + w (vd - v - v_grav) with w the
   stage's `vgo_relaxation` (`peg.nominal`; 1: plain substitution, bit for bit the same as
   without it); converged when the change |vd - vp| < TOLERANCE.

The orbit plane is the current one (r x v): eq. 4.9 does not constrain the plane, and the
flight model steers by pitch only (no yaw), so the plane is whatever the ascent makes it.

The compiled functions take the stage, the target and the planet's numbers
(`planet_numbers.PlanetNumbers.vector()`: mu, the ellipsoid, J2..J8, with the products
precomputed as the literals were) as runtime inputs, so one library serves every definition;
for the thesis' planet they do the arithmetic the literals did, bit for bit.
"""

import math
from dataclasses import dataclass, field, replace
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.methods.peg import thrust as peg_thrust
from sim_core.methods.peg.thrust import PegVehicle
from sim_core.models import constants as C
from sim_core.models import frames, gravity, planet_numbers
from sim_core.models.dynamics import geodetic_on
from sim_core.models.planet_numbers import PlanetNumbers

POSITION_FREEZE_S = 8.0  # below this time to go lambda_dot = 0 (velocity steering only)
LAMBDA_DOT_MAX_RAD_S = 0.02  # |lambda_dot| limit [rad/s] (about 1.1 deg/s)
TOLERANCE_FPS = 0.002  # convergence: |vd - vp| below this plus TOLERANCE_REL |vgo|
TOLERANCE_REL = 1e-6
ITERATIONS_PER_CALL = 3  # PEG iterations unrolled in one call of the compiled function
MAX_ITERATIONS = 9  # per cycle
MAX_ITERATIONS_FIRST = 45  # the first cycle, from a rough guess (UPFG's pre-convergence)
N_PLANET = planet_numbers.N_NUMBERS  # the planet's numbers at the end of each input vector


@dataclass(frozen=True)
class Target:
    """The MECO target: the target orbit's mean apsides radii [ft] (the planet's mean radius
    plus the apsides altitudes, thesis eq. 3.1) and the geodetic insertion altitude [ft];
    inside the mission's eq. 4.9 ranges (`peg.nominal`)."""

    perigee_radius_ft: float
    apogee_radius_ft: float
    altitude_gd_ft: float

    def as_vector(self) -> list[float]:
        """(perigee radius [ft], apogee radius [ft], insertion altitude [ft])."""
        return [self.perigee_radius_ft, self.apogee_radius_ft, self.altitude_gd_ft]


def target_velocity(tgt: Any, radius_ft: Any, mu_ft3_s2: Any) -> tuple[Any, Any]:
    """(speed [ft/s], flight path angle [rad] above the normal to r) on the target orbit
    (tgt: Target.as_vector()) at radius_ft, ascending branch, about a planet of parameter
    mu [ft^3/s^2]; the radius clipped into [perigee, apogee]: vis-viva and the orbit's
    angular momentum sqrt(2 mu rp ra / (rp + ra))."""
    rp, ra = tgt[0], tgt[1]
    r = ca.fmin(ca.fmax(radius_ft, rp), ra)
    v = ca.sqrt(mu_ft3_s2 * (2.0 / r - 2.0 / (rp + ra)))
    h = ca.sqrt(2.0 * mu_ft3_s2 * rp * ra / (rp + ra))
    return v, ca.acos(ca.fmin(h / (r * v), 1.0))


def _geodetic_sx(r: Any, planet: PlanetNumbers) -> tuple[Any, Any]:
    """(geodetic altitude [ft], unit geodetic up) at r [ft] on the planet's ellipsoid."""
    sl, cl, h = geodetic_on(r, planet)
    rxy = ca.sqrt(r[0] * r[0] + r[1] * r[1])
    _, _, down = frames.ned_basis_sc(sl, cl, r[1] / rxy, r[0] / rxy)
    return h, -down


def _unit(a: Any) -> Any:
    return a / ca.norm_2(a)


def _iteration(
    x: Any,
    vgo: Any,
    rd: Any,
    rp: Any,
    r_mid: Any,
    veh: Any,
    tgt: Any,
    relax: Any,
    planet: PlanetNumbers,
) -> dict[str, Any]:
    """One PEG iteration (module docstring, steps 1-6), symbolic."""
    r, v = x[0:3], x[3:6]
    ph = peg_thrust.phases(veh[0], veh[1], veh[2], x[6] / C.G0_FPS2)
    hn = _unit(ca.cross(r, v))
    g0 = gravity.planet_acceleration(r, planet)
    vgo_n = ca.norm_2(vgo)
    T = peg_thrust.burn_time_s(ph, vgo_n)
    ti = peg_thrust.thrust_integrals(ph, T)
    lam = vgo / vgo_n
    t_lam = ti.J / ti.L
    g_m, g_p = gravity.planet_acceleration(r_mid, planet), gravity.planet_acceleration(rp, planet)
    v_grav = T * (g0 + 4.0 * g_m + g_p) / 6.0
    r_grav = T * T * (g0 / 6.0 + g_m / 3.0)
    rgo = rd - (r + v * T + r_grav)
    ih = _unit(ca.cross(hn, rd))  # downrange at rd: its rgo component is free
    rgo_xy = rgo - ca.dot(ih, rgo) * ih
    rgo = rgo_xy + ((ti.S - ca.dot(lam, rgo_xy)) / ca.dot(lam, ih)) * ih
    lam_dot = (rgo - ti.S * lam) / (ti.Q - ti.S * t_lam)
    n_ld = ca.norm_2(lam_dot)
    controlled = T > POSITION_FREEZE_S
    lam_dot = lam_dot * controlled * ca.fmin(1.0, LAMBDA_DOT_MAX_RAD_S / n_ld)
    rp = r + v * T + r_grav + ti.S * lam + (ti.Q - ti.S * t_lam) * lam_dot
    vp = v + v_grav + ti.L * lam
    th = 0.5 * T  # the mid-burn position, for the next gravity estimate
    lh, jh, p_h = peg_thrust.moments(ph, th)
    sh, qh = lh * th - jh, jh * th - p_h
    r_mid = r + v * th + th * th * (g0 / 3.0 + g_m / 6.0) + sh * lam + (qh - sh * t_lam) * lam_dot
    ir = _unit(rp - ca.dot(rp, hn) * hn)  # target update: rd along rp, vd at |rp|
    h_p, _ = _geodetic_sx(rp, planet)
    rp_n = ca.norm_2(rp)
    rd = (rp_n + tgt[2] - h_p) * ir
    vmag, gam = target_velocity(tgt, rp_n, planet.mu_ft3_s2)
    vd = vmag * (ca.sin(gam) * ir + ca.cos(gam) * _unit(ca.cross(hn, ir)))
    # (1 - w) vgo + w vgo_new: with w = 1 exactly 0 + vgo_new, the unrelaxed iterate's bits
    return {
        "vgo": (1.0 - relax) * vgo + relax * (vd - v - v_grav),
        "rd": rd,
        "rp": rp,
        "r_mid": r_mid,
        "vd": vd,
        "lam": lam,
        "lam_dot": lam_dot,
        "t_lambda": t_lam,
        "tgo": T,
        "error": ca.norm_2(vd - vp),
        "controlled": controlled,
    }


_OUTPUTS = (
    ("vgo", 3),
    ("rd", 3),
    ("rp", 3),
    ("r_mid", 3),
    ("vd", 3),
    ("lam", 3),
    ("lam_dot", 3),
    ("t_lambda", 1),
    ("tgo", 1),
    ("error", 1),
    ("controlled", 1),
)
_SLICES = {}
_i = 0
for _name, _n in _OUTPUTS:
    _SLICES[_name] = slice(_i, _i + _n)
    _i += _n


@cache
def iterate_function() -> ca.Function:
    """ITERATIONS_PER_CALL PEG iterations, compiled: one input vector (x (8), vgo, rd, rp,
    r_mid (3 each), vehicle (3), target (3), the vgo relaxation w (1), the planet's numbers
    (N_PLANET)) -> one output
    vector (_OUTPUTS of the last iteration, in order): one vector each way keeps the Python
    call overhead small."""
    return codegen.compiled_function("peg_iterate", _iterate_fn)


def _iterate_fn() -> ca.Function:
    p = ca.SX.sym("p", 8 + 12 + 7 + N_PLANET)
    x, veh, tgt, relax = p[0:8], p[20:23], p[23:26], p[26]
    planet = PlanetNumbers.symbolic(p[27:])
    out = {"vgo": p[8:11], "rd": p[11:14], "rp": p[14:17], "r_mid": p[17:20]}
    for _ in range(ITERATIONS_PER_CALL):
        z = (out["vgo"], out["rd"], out["rp"], out["r_mid"])
        out = _iteration(x, *z, veh, tgt, relax, planet)
    return ca.Function("peg_iterate", [p], [ca.vertcat(*[out[k] for k, _ in _OUTPUTS])])


@cache
def navigation_function() -> ca.Function:
    """(x, x_prev, dt_up [s], the planet's numbers) -> (thrust velocity sensed since x_prev
    [ft/s] (trapezoidal gravity), unit geodetic up at r + v dt_up, geodetic altitude [ft]),
    as one vector."""
    return codegen.compiled_function("peg_navigation", _navigation_fn)


def _navigation_fn() -> ca.Function:
    p = ca.SX.sym("p", 17 + N_PLANET)
    x, xp, dt = p[0:8], p[8:16], p[16]
    planet = PlanetNumbers.symbolic(p[17:])
    g = 0.5 * (
        gravity.planet_acceleration(x[0:3], planet) + gravity.planet_acceleration(xp[0:3], planet)
    )
    dv = x[3:6] - xp[3:6] - (x[7] - xp[7]) * g
    h, up = _geodetic_sx(x[0:3] + x[3:6] * dt, planet)
    return ca.Function("peg_navigation", [p], [ca.vertcat(dv, up, h)])


def navigation(
    x: np.ndarray, x_prev: np.ndarray, dt_up_s: float, planet: PlanetNumbers
) -> tuple[np.ndarray, np.ndarray, float]:
    """(thrust velocity gained since x_prev [ft/s], unit geodetic up dt_up_s after x,
    geodetic altitude [ft] of x) on the planet."""
    p = np.concatenate([x, x_prev, [dt_up_s], planet.vector()])
    o = navigation_function()(p).full().ravel()
    return o[0:3], o[3:6], float(o[6])


@dataclass(frozen=True)
class Cycle:
    """A PEG cycle's result at time_s [s]: the steering (lambda, lambda_dot [1/s], t_lambda
    [s], absolute time), vgo [ft/s], burn time to go [s], the desired and predicted cutoff
    (rd, rp [ft], vd [ft/s]), iterations and the last |vd - vp| [ft/s]."""

    time_s: float
    converged: bool
    lam: np.ndarray
    lam_dot: np.ndarray
    t_lambda_s: float
    vgo: np.ndarray
    tgo_s: float
    rd: np.ndarray
    rp: np.ndarray
    vd: np.ndarray
    r_mid: np.ndarray
    iterations: int
    error_fps: float
    position_controlled: bool = True
    note: str = field(default="")

    def direction(self, t_s: float) -> np.ndarray:
        """Commanded unit thrust direction (inertial) at time t_s [s]."""
        d = self.lam + self.lam_dot * (t_s - self.t_lambda_s)
        return d / float(np.linalg.norm(d))

    @property
    def meco_velocity_fps(self) -> float:
        """The cutoff velocity PEG wants [ft/s]: |vd|."""
        return float(np.linalg.norm(self.vd))


def first_guess(x: np.ndarray, target: Target, planet: PlanetNumbers, burn_s: float) -> Cycle:
    """A rough start for the first cycle: cutoff burn_s [s] later (`peg.nominal`'s first
    guess), 1.5 times the current speed's range angle downrange, at the target altitude, on
    the target orbit about the planet."""
    r, v, t = x[0:3], x[3:6], float(x[7])
    hn = np.cross(r, v)
    hn /= np.linalg.norm(hn)
    ir = r / np.linalg.norm(r)
    ih = np.cross(hn, ir)
    ang = 1.5 * float(np.linalg.norm(v)) * burn_s / float(np.linalg.norm(r))
    ird = math.cos(ang) * ir + math.sin(ang) * ih
    _, _, h_now = navigation(x, x, 0.0, planet)
    rd_mag = float(np.linalg.norm(r)) + target.altitude_gd_ft - h_now
    vmag, gam = (float(a) for a in target_velocity(target.as_vector(), rd_mag, planet.mu_ft3_s2))
    vd = vmag * (math.sin(gam) * ird + math.cos(gam) * np.cross(hn, ird))
    vgo = vd - v
    z = np.zeros(3)
    return Cycle(
        t,
        False,
        vgo / np.linalg.norm(vgo),
        z,
        t,
        vgo,
        burn_s,
        rd_mag * ird,
        rd_mag * ird,
        vd,
        0.5 * (r + rd_mag * ird),
        0,
        math.inf,
    )


def cycle(
    x: np.ndarray,
    prev: Cycle,
    vehicle: PegVehicle,
    target: Target,
    planet: PlanetNumbers,
    dv_sensed: np.ndarray,
    max_iterations: int = MAX_ITERATIONS,
    relaxation: float = 1.0,
) -> Cycle:
    """Iterate one PEG cycle from state x (8: r, v, W, t) and the previous cycle (module
    docstring) until converged or max_iterations, on the planet, the vgo update relaxed by
    `relaxation` (step 6); dv_sensed: the thrust (non-gravitational) velocity [ft/s] gained
    since the previous cycle."""
    t = float(x[7])
    fn = iterate_function()
    fixed = np.concatenate([vehicle.as_vector(), target.as_vector(), [relaxation], planet.vector()])
    z = np.concatenate([prev.vgo - dv_sensed, prev.rd, prev.rp, prev.r_mid])
    its = 0
    while True:
        o = fn(np.concatenate([x, z, fixed])).full().ravel()
        its += ITERATIONS_PER_CALL
        z = o[:12]
        err = float(o[_SLICES["error"]][0])
        ok = err < TOLERANCE_FPS + TOLERANCE_REL * float(np.linalg.norm(z[:3]))
        if ok or its >= max_iterations or not math.isfinite(err):
            break

    def get(k: str) -> np.ndarray:
        return o[_SLICES[k]]

    return Cycle(
        t,
        ok,
        get("lam"),
        get("lam_dot"),
        t + float(get("t_lambda")[0]),
        get("vgo"),
        float(get("tgo")[0]),
        get("rd"),
        get("rp"),
        get("vd"),
        get("r_mid"),
        its,
        err,
        bool(get("controlled")[0]),
    )


def hold(prev: Cycle, x: np.ndarray, note: str) -> Cycle:
    """The previous good command kept at state x's time (a cycle that did not converge):
    same steering law, burn time shortened by the elapsed time."""
    t = float(x[7])
    return replace(
        prev, time_s=t, converged=False, tgo_s=max(prev.tgo_s - (t - prev.time_s), 0.0), note=note
    )
