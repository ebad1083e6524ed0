"""Fly a trajectory to MECO: the RK4 time loop kept inside CasADi, compiled to C.

A `FlightModel` holds, for one vehicle configuration (aero database) and one steering law,
the CasADi functions every method shares:

- `step(x, sp, v_meco, p, dt)`: one RK4 step, or no change once the run has ended: a step is
  taken only if afterwards the inertial speed is still below the MECO command, the geodetic
  altitude above the floor and the weight above the floor (a NaN fails every test, so a
  diverging run freezes on its last good state);
- `chunk`: `mapaccum` of `step` over CHUNK_STEPS steps, compiled to C (`codegen`);
- `meco(x, sp, v_meco, p, dt)`: the fractional last step that puts MECO exactly at the
  commanded inertial speed: Newton on tau in |v(RK4(x, tau))| = v_meco, from the secant guess;
- `outputs(x, sp, p)`: the time-history quantities of a state.

`fly(...)` loops chunks (a few calls per trajectory) until the run has ended, locates MECO
and classifies the end (END_REASONS).

Why one module of ~420 lines: `FlightModel` is one class, the compiled functions every method
shares; its parts (step, chunk, MECO, outputs, batch) build on each other's graphs.
"""

from dataclasses import dataclass
from functools import cache, cached_property, lru_cache
from typing import Any

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.models import constants as C
from sim_core.models import frames
from sim_core.models.aero import AeroTables, standin_tables
from sim_core.models.atmosphere import profile
from sim_core.models.dynamics import (
    GUARDS,
    N_SCALARS,
    N_STATE,
    Dynamics,
    Forces,
    Steering,
    altitude_at,
    atmosphere_at,
    planet_of,
)
from sim_core.sim import steering
from sim_core.sim.rk4 import STAGE_TIMES, rk4_staged, rk4_step

CHUNK_STEPS = 128
MECO_NEWTON_ITERATIONS = 3
TIME_LIMIT_S = 1500.0

OUTPUT_NAMES = (
    "time_s",
    "altitude_gd_ft",
    "latitude_gd_deg",
    "longitude_deg",
    "velocity_r_fps",
    "azimuth_r_deg",
    "flight_path_r_deg",
    "velocity_i_fps",
    "azimuth_i_deg",
    "flight_path_i_deg",
    "pitch_r_deg",
    "alpha_deg",
    "dynamic_pressure_psf",
    "mach",
    "throttle",
    "thrust_lb",
    "sensed_accel_g",
    "weight_lb",
    "gimbal_deg",
    "cd",
    "cl",
    "cm",
)

# codes 1..5 come from the compiled step; "diverged": the MECO step did not land on the
# commanded speed (the integration blew up in that step)
END_REASONS = (
    "meco",
    "altitude_floor",
    "weight_floor",
    "time_limit",
    "dynamic_pressure_limit",
    "nan",
    "diverged",
)
MECO_TOLERANCE_FPS = 0.01
PROPELLANT_DEPLETED = "propellant_depleted"
"""The end at the weight floor of a vehicle that enforces its propellant load: the floor is
its dry mass (`Case.guards`), so it has burned its load (`end_reason`)."""


def end_reason(reason: str, propellant_enforced: bool) -> str:
    """An END_REASONS entry as a user reads it: "weight_floor" is PROPELLANT_DEPLETED for a
    vehicle that enforces its propellant load (`Case.propellant_enforced`)."""
    return PROPELLANT_DEPLETED if propellant_enforced and reason == "weight_floor" else reason


def meco_check(x_meco: np.ndarray, v_meco_fps: float) -> str:
    """'meco' if the located MECO state is finite and at the commanded speed."""
    if not np.all(np.isfinite(x_meco)):
        return "nan"
    if abs(np.linalg.norm(x_meco[3:6]) - v_meco_fps) > MECO_TOLERANCE_FPS:
        return "diverged"
    return "meco"


def split_parameters(p: Any) -> tuple[ca.DM, ca.DM]:
    """Case parameter vector (Case.parameters()) -> (case scalars, atmosphere) as DM.

    Converting the ~2,800-value profile costs ~0.1 ms: a caller that flies one case many
    times (guidance inner loops) splits once and passes the pair instead of the vector.
    """
    if isinstance(p, tuple):
        return p
    p = np.asarray(p, dtype=float).ravel()
    return ca.DM(p[:N_SCALARS]), ca.DM(p[N_SCALARS:].tolist())


def _output_vector(fo: Forces) -> Any:
    """The OUTPUT_NAMES quantities of one state, in order."""
    k = fo.kin
    deg = 1.0 / C.DEG

    def wrap(angle_rad: Any) -> Any:
        return ca.fmod(angle_rad * deg + 720.0, 360.0)

    return ca.vertcat(
        k.time_s,
        k.altitude_gd_ft,
        k.latitude_gd_rad * deg,
        wrap(k.longitude_rad),
        k.v_r_fps,
        wrap(k.azimuth_r_rad),
        k.flight_path_r_rad * deg,
        k.v_i_fps,
        wrap(k.azimuth_i_rad),
        k.flight_path_i_rad * deg,
        fo.pitch_r_rad * deg,
        fo.alpha_rad * deg,
        fo.dynamic_pressure_psf,
        fo.mach,
        fo.throttle,
        fo.thrust_lb,
        fo.sensed_accel_g,
        k.weight_lb,
        fo.gimbal_rad * deg,
        fo.cd,
        fo.cl,
        fo.cm,
    )


@dataclass(frozen=True)
class RawFlight:
    """A flown trajectory as arrays: states (n, 8) and the end classification."""

    states: np.ndarray
    end_reason: str


class FlightModel:
    """The shared CasADi functions for one aero database and one steering law.

    Every function takes the case parameters as two inputs, `mult` (the case scalars: the 4
    multipliers and the vehicle's numbers, `dynamics.N_SCALARS`) and
    `atm` (the atmosphere profile's parameter vector), so compiled code passes the profile
    by pointer. Inside, the graph is MX: SX right-hand side + interpolant lookups.
    """

    def __init__(self, aero: AeroTables, law: Steering, n_steer: int, name: str) -> None:
        self.aero = aero
        self.law = law
        self.n_steer = n_steer
        self.name = name
        self.key = aero.digest  # with the name, what determines the compiled code

    @cached_property
    def dynamics(self) -> Dynamics:
        return Dynamics(self.aero)

    def _sx_symbols(self) -> tuple[Any, Any, Any, Any]:
        """SX symbols (x, sp, mult, atm_y) of the right-hand side and the outputs."""
        return (
            ca.SX.sym("x", N_STATE),
            ca.SX.sym("sp", self.n_steer),
            ca.SX.sym("mult", N_SCALARS),
            ca.SX.sym("atm_y", profile.N_CHANNELS),
        )

    @cached_property
    def rhs(self) -> ca.Function:
        """SX right-hand side (x, sp, mult, atm_y) with the atmosphere values as an input."""
        xs, sps, ms, ys = self._sx_symbols()
        return ca.Function(
            "rhs_" + self.name,
            [xs, sps, ms, ys],
            [self.dynamics.xdot(xs, self.law, sps, ms, ys)],
        )

    @cached_property
    def rhs_ad(self) -> ca.Function:
        """`rhs` for the Hessians' graphs (the RK4 step functions): SX up to the
        aero lookup's inputs (q, Mach, alpha), the spline as one MX call, then SX from the
        coefficients to x_dot. The same numbers, but its derivatives evaluate each
        derivative spline once for all directions (`AeroTables.function_mx`; in `rhs` the
        spline's call is differentiated one direction at a time): an NLP's Lagrangian
        Hessian costs ~35% less. (`rhs` itself is ~15% faster to evaluate.)"""
        xs, sps, ms, ys = self._sx_symbols()
        lookup: dict[str, Any] = {"c": ca.SX.sym("c", 3)}

        def aero(q: Any, mach: Any, alpha_deg: Any) -> tuple[Any, Any, Any]:
            lookup["point"] = ca.vertcat(q, mach, alpha_deg)
            c = lookup["c"]
            return c[0], c[1], c[2]

        xdot = self.dynamics.xdot(xs, self.law, sps, ms, ys, aero)
        io = [xs, sps, ms, ys]
        point = ca.Function("aero_point_" + self.name, io, [lookup["point"]])
        given = ca.Function("xdot_" + self.name, [*io, lookup["c"]], [xdot])
        x = ca.MX.sym("x", N_STATE)
        sp = ca.MX.sym("sp", self.n_steer)
        mult = ca.MX.sym("mult", N_SCALARS)
        y = ca.MX.sym("atm_y", profile.N_CHANNELS)
        coefficients = self.aero.function_mx()(point(x, sp, mult, y))
        return ca.Function(
            "rhs_ad_" + self.name, [x, sp, mult, y], [given(x, sp, mult, y, coefficients)]
        )

    @cached_property
    def rk4(self) -> ca.Function:
        """One plain RK4 step (x, sp, h, mult, atm) -> x(t + h), as one function: the graphs
        the NLPs' Lagrangian Hessians come from call it once per step, so a Hessian is the
        step's own second derivatives called in a loop rather than the written-out chain's
        (one C function of ~3 MB that gcc takes minutes on)."""
        x = ca.MX.sym("x", N_STATE)
        sp = ca.MX.sym("sp", self.n_steer)
        h = ca.MX.sym("h")
        mult = ca.MX.sym("mult", N_SCALARS)
        atm = ca.MX.sym("atm", profile.N_PARAMETERS)

        def f(xx: Any) -> Any:
            return self.rhs_ad(xx, sp, mult, atmosphere_at(xx, atm, mult))

        return ca.Function(
            "rk4_" + self.name,
            [x, sp, h, mult, atm],
            [rk4_step(f, x, h)],
            ["x", "sp", "h", "mult", "atm"],
            ["x_next"],
        )

    @cached_property
    def rk4_staged(self) -> ca.Function:
        """`rk4` with the steering parameters of each RK4 stage: (x, sp (n_steer x 4), h,
        mult, atm) -> x(t + h) (pc-optimal's pitch law, sampled at the stages' times)."""
        x = ca.MX.sym("x", N_STATE)
        sp = ca.MX.sym("sp", self.n_steer, len(STAGE_TIMES))
        h = ca.MX.sym("h")
        mult = ca.MX.sym("mult", N_SCALARS)
        atm = ca.MX.sym("atm", profile.N_PARAMETERS)

        def f(xx: Any, stage: int) -> Any:
            return self.rhs_ad(xx, sp[:, stage], mult, atmosphere_at(xx, atm, mult))

        return ca.Function(
            "rk4_staged_" + self.name,
            [x, sp, h, mult, atm],
            [rk4_staged(f, x, h)],
            ["x", "sp", "h", "mult", "atm"],
            ["x_next"],
        )

    @cached_property
    def outputs_sx(self) -> ca.Function:
        xs, sps, ms, ys = self._sx_symbols()
        fo = self.dynamics.forces(xs, self.law, sps, ms, ys)
        return ca.Function("outputs_sx_" + self.name, [xs, sps, ms, ys], [_output_vector(fo)])

    def _symbols(self) -> tuple[list[Any], list[str]]:
        args = [
            ca.MX.sym("x", N_STATE),
            ca.MX.sym("sp", self.n_steer),
            ca.MX.sym("v_meco"),
            ca.MX.sym("mult", N_SCALARS),
            ca.MX.sym("atm", profile.N_PARAMETERS),
            ca.MX.sym("dt"),
        ]
        return args, ["x", "sp", "v_meco", "mult", "atm", "dt"]

    def _f(self, sp: Any, mult: Any, atm: Any) -> Any:
        def f(xx: Any) -> Any:
            return self.rhs(xx, sp, mult, atmosphere_at(xx, atm, mult))

        return f

    @cached_property
    def step(self) -> ca.Function:
        """One guarded RK4 step (module docstring): (x_next, end_code)."""
        args, arg_names = self._symbols()
        x, sp, v_meco, mult, atm, dt = args
        x1 = rk4_step(self._f(sp, mult, atm), x, dt)
        h1 = altitude_at(x1, mult)
        v1 = ca.norm_2(x1[3:6])
        rho1 = ca.exp(profile.lookup_values(h1, atm)[2])
        planet = planet_of(mult)
        w, mw = planet.rotation_rate_rad_s, planet.minus_rotation_rate_rad_s
        v_rel1 = x1[3:6] - frames.earth_rate_cross(x1[0:3], w, mw)
        q1 = 0.5 * rho1 * ca.dot(v_rel1, v_rel1)
        weight_floor, q_limit = mult[GUARDS.start], mult[GUARDS.start + 1]
        hits = [  # END_REASONS order; a NaN state fails every comparison
            v1 >= v_meco,
            h1 <= C.ALTITUDE_FLOOR_FT,
            x1[6] <= weight_floor,
            x[7] >= TIME_LIMIT_S,
            q1 >= q_limit,
        ]
        going = (
            (v1 < v_meco)
            * (h1 > C.ALTITUDE_FLOOR_FT)
            * (x1[6] > weight_floor)
            * (x[7] < TIME_LIMIT_S)
            * (q1 < q_limit)
        )
        code = ca.MX(END_REASONS.index("nan") + 1)  # 1-based; nan unless a test hit
        for i in reversed(range(len(hits))):
            code = ca.if_else(hits[i], i + 1, code)
        return ca.Function(
            "step_" + self.name,
            args,
            [ca.if_else(going, x1, x), (1 - going) * code],
            arg_names,
            ["x_next", "end_code"],
        )

    @cached_property
    def meco(self) -> ca.Function:
        """MECO inside the step: Newton on g(tau) = |v(RK4(x, tau))| - v_meco."""
        args, arg_names = self._symbols()
        x, sp, v_meco, mult, atm, dt = args
        f = self._f(sp, mult, atm)
        tau = ca.MX.sym("tau")
        v1 = ca.norm_2(rk4_step(f, x, dt)[3:6])
        g = ca.norm_2(rk4_step(f, x, tau)[3:6]) - v_meco
        g_fun = ca.Function("g_" + self.name, [*args, tau], [g, ca.jacobian(g, tau)])
        v0 = ca.norm_2(x[3:6])
        t_k = dt * ca.fmin(ca.fmax((v_meco - v0) / (v1 - v0), 0.0), 1.0)
        for _ in range(MECO_NEWTON_ITERATIONS):
            gk, dgk = g_fun(*args, t_k)
            t_k = ca.fmin(ca.fmax(t_k - gk / dgk, 0.0), dt)
        return ca.Function(
            "meco_" + self.name, args, [rk4_step(f, x, t_k), t_k], arg_names, ["x_meco", "tau"]
        )

    @cached_property
    def outputs(self) -> ca.Function:
        """The OUTPUT_NAMES quantities of a state (x, sp, mult, atm), compiled."""

        def build() -> ca.Function:
            args, _ = self._symbols()
            x, sp, _, mult, atm, _ = args
            return ca.Function(
                "outputs_" + self.name,
                [x, sp, mult, atm],
                [self.outputs_sx(x, sp, mult, atmosphere_at(x, atm, mult))],
            )

        return codegen.compiled_function("outputs_" + self.name, build, self.key)

    @cached_property
    def chunk(self) -> ca.Function:
        return codegen.compiled_function("chunk_" + self.name, self._unrolled_chunk, self.key)

    @cached_property
    def meco_c(self) -> ca.Function:
        return codegen.compiled_function("meco_" + self.name, lambda: self.meco, self.key)

    @cached_property
    def step_c(self) -> ca.Function:
        """`step`, compiled (the guidance outer loops)."""
        return codegen.compiled_function("step_" + self.name, lambda: self.step, self.key)

    def _unrolled_chunk(self) -> ca.Function:
        """CHUNK_STEPS steps in one MX graph -> (states after each step, end code).

        Unrolled rather than `mapaccum`, whose generated code copies the repeated case
        parameters every step (~15x slower here); once a step reports an end, the remaining
        steps are skipped by short-circuit conditionals.
        """
        x = ca.MX.sym("x", N_STATE)
        sp = ca.MX.sym("sp", self.n_steer)
        v_meco = ca.MX.sym("v_meco")
        mult = ca.MX.sym("mult", N_SCALARS)
        atm = ca.MX.sym("atm", profile.N_PARAMETERS)
        dt = ca.MX.sym("dt")
        c = ca.MX.sym("code")
        args = [x, c, sp, v_meco, mult, atm, dt]
        take = ca.Function("take", args, list(self.step(x, sp, v_meco, mult, atm, dt)))
        hold = ca.Function("hold", args, [x, c])
        guarded = ca.Function.if_else("guarded_" + self.name, hold, take)
        cols = []
        xk, code = x, ca.MX(0)
        for _ in range(CHUNK_STEPS):
            xk, code = guarded(code > 0, xk, code, sp, v_meco, mult, atm, dt)
            cols.append(xk)
        return ca.Function(
            "chunk_" + self.name, [x, sp, v_meco, mult, atm, dt], [ca.horzcat(*cols), code]
        )

    def fly(
        self, x0: np.ndarray, sp: np.ndarray, v_meco_fps: float, p: Any, dt_s: float
    ) -> RawFlight:
        """Fly from x0 to the end; states include x0 and, at MECO, the exact MECO state.

        p: the case parameter vector, or its `split_parameters` pair.
        """
        mult, atm = split_parameters(p)
        blocks = [np.asarray(x0, dtype=float).reshape(1, N_STATE)]
        x = blocks[0][0]
        while True:
            xs_dm, code_dm = self.chunk(x, sp, v_meco_fps, mult, atm, dt_s)
            xs = xs_dm.full().T  # (CHUNK_STEPS, 8)
            code = int(code_dm)
            moved = np.any(xs != np.vstack([x, xs[:-1]]), axis=1)
            blocks.append(xs[moved])
            x = xs[-1]
            if code:
                break
        states = np.vstack(blocks)
        reason = END_REASONS[code - 1]
        if reason == "meco":
            x_m = np.asarray(self.meco_c(x, sp, v_meco_fps, mult, atm, dt_s)[0]).ravel()
            reason = meco_check(x_m, v_meco_fps)
            if reason == "meco":
                states = np.vstack([states, x_m])
        return RawFlight(states, reason)

    @lru_cache(maxsize=8)  # noqa: B019 (models live for the process)
    def _mapped(self, n: int, threads: int) -> tuple[ca.Function, ca.Function]:
        """The chunk and MECO functions mapped over n cases on `threads` threads."""
        return self.chunk.map(n, "thread", threads), self.meco_c.map(n, "thread", threads)

    def fly_batch(
        self,
        x0s: np.ndarray,
        sps: np.ndarray,
        v_meco_fps: np.ndarray,
        ps: np.ndarray,
        dt_s: float,
        threads: int = 2,
    ) -> list[RawFlight]:
        """Fly n cases at once (rows of x0s, sps, ps; v_meco_fps of length n) on `threads`
        threads of one process: the chunk function mapped over the cases."""
        n = x0s.shape[0]
        chunk, meco = self._mapped(n, threads)
        mult = ca.DM(np.ascontiguousarray(ps[:, :N_SCALARS].T))
        atm = ca.DM(np.ascontiguousarray(ps[:, N_SCALARS:].T))
        sp = ca.DM(np.ascontiguousarray(np.reshape(sps, (n, -1)).T))
        vm = ca.DM(np.reshape(v_meco_fps, (1, n)))
        x = np.ascontiguousarray(x0s.T)
        blocks: list[list[np.ndarray]] = [[x0s[i : i + 1]] for i in range(n)]
        codes: np.ndarray = np.zeros(n, dtype=int)
        while np.any(codes == 0):
            xs_dm, code_dm = chunk(x, sp, vm, mult, atm, dt_s)
            xs = xs_dm.full().reshape(N_STATE, n, CHUNK_STEPS)
            for j in np.flatnonzero(codes == 0):
                traj = xs[:, j, :].T
                moved = np.any(traj != np.vstack([x[:, j], traj[:-1]]), axis=1)
                blocks[j].append(traj[moved])
            x = np.ascontiguousarray(xs[:, :, -1])
            codes = np.asarray(code_dm.full(), dtype=int).ravel()
        x_m = meco(x, sp, vm, mult, atm, dt_s)[0].full()
        out = []
        for i in range(n):
            states = np.vstack(blocks[i])
            reason = END_REASONS[int(codes[i]) - 1]
            if reason == "meco":
                reason = meco_check(x_m[:, i], float(v_meco_fps[i]))
                if reason == "meco":
                    states = np.vstack([states, x_m[:, i]])
            out.append(RawFlight(states, reason))
        return out

    def histories(self, states: np.ndarray, sp: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Output quantities (n, len(OUTPUT_NAMES)) along a flown trajectory."""
        mult, atm = split_parameters(p)
        return np.asarray(self._outputs_map(states.shape[0])(states.T, sp, mult, atm)).T

    @lru_cache(maxsize=64)  # noqa: B019 (models live for the process)
    def _outputs_map(self, n: int) -> ca.Function:
        """`outputs` mapped over n states (building a map costs more than evaluating it)."""
        return self.outputs if n == 1 else self.outputs.map(n)


@cache
def table_model(aero: AeroTables | None = None) -> FlightModel:
    """Flight model steered by the 10-node alpha table (optimization, open loop)."""
    return FlightModel(
        aero or standin_tables(), steering.table_steering, len(C.ALPHA_NODES_VR_FPS), "table"
    )


@cache
def pitch_model(aero: AeroTables | None = None) -> FlightModel:
    """Flight model steered by a held relative pitch command (guidance methods)."""
    return FlightModel(aero or standin_tables(), steering.pitch_steering, 1, "pitch")
