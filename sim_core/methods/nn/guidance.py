"""Neural-network guidance (thesis 4.3, figs. 4.10-4.11), and what we add to it.

The outer loop is the shared closed-loop driver (`sim_core.sim.closed_loop`): the case's true
conditions, the pitch-steered flight model, one guidance interval (GUIDANCE_INTERVAL_S = 1 s,
thesis 4.3.3) at a held pitch command (`closed_loop.fly_for`). The networks replace the inner
loop (thesis fig. 4.11); every interval, from the current state:

1. net 1 (v_R, h_gd, gamma_R, W) -> (pitch, time-to-go); its pitch is the command while its
   time-to-go is above SWITCH_TIME_TO_GO_S (10 s);
2. from then on (the switch is not undone), net 2 (mean perigee, mean apogee) -> pitch is the
   command, net 1 still estimates the time-to-go, and the closing net (inputs as net 1) ->
   (final pitch, MECO velocity) sets the MECO velocity command;
3. once net 1's time-to-go is below one interval, the closing net's final pitch is held until
   the inertial velocity reaches its MECO velocity.

Feasibility check (thesis 4.3.1): a command further than FEASIBILITY_BOUND_DEG from the cubic
fit of the nominal optimum's pitch history (at the same trajectory time) is replaced by the
fit's value. The thesis gives the bound as "+-10%" of the fit in 4.3.1 and as "the +-10 deg
bounds" in 5.4; 10% of a pitch that crosses zero near 220 s would leave no room at all, so the
bound is the 10 deg of 5.4.

Beyond the thesis (`NNOptions`; `THESIS` switches them off):

* `retarget`: after the switch, a closing re-target (`retarget`) on pc's inner loop (nominal
  models, exact Jacobians): pc's damped Newton (`pc.damped_newton`) on (pitch, burn time) for
  the middles of the perigee and apogee ranges, the pitch held to MECO as the thesis' final
  segment, warm-started from net 2's pitch and net 1's time-to-go. Its pitch and MECO velocity
  are flown, re-solved every `retarget_every_s` (3 s) from the true state (warm start: the last
  solution), and the last one (under RETARGET_FINAL_S of burn left) is flown to MECO. A failed
  re-solve holds the last solution; if the first fails, the networks close as in the thesis.
  This is what puts the orbit inside the eq. 4.9 box: the networks' terminal accuracy (thesis
  5.4: perigee +-0.40 nmi, apogee +-0.25 nmi) is far coarser than the box (0.01 nmi).
* `domain_guard`: net 1's training domain is a tube along the training trajectories
  (`nn.model.DomainTube`: the range of altitude, flight path angle and weight in each band
  of relative velocity). A state further than DOMAIN_LIMIT outside it before the switch, or
  a net 1 command the feasibility check has to cut (the networks are extrapolating), is
  flown by pc-optimal from there on (`pc_optimal.pco_loop`, its first law IPOPT's optimum
  from that state, `_hand_over`), or by the predictor-corrector (pc.pc_loop, warm-started
  from the event sequence's optimum from that state, `pc.replan`) if that first solve
  fails, instead of trusting an extrapolating network (the thesis' 1.8% that diverged to the
  feasibility bounds). Measured on the stress preset (README, "stress"): flying the
  nominal's pitch fit while net 1 is cut and handing over only after 10 s of cuts in a row
  lost 109 lb mean against each case's optimum, 101-108 lb after 1-3 s, 90 lb at the first
  cut (at 4 sigma of thrust or aero the states stay inside the tube for a minute or more
  while the fit's open-loop pitch drains the weight); handing over to pc-optimal rather
  than pc landed stress cases 17 and 62 and a 4-sigma start 338, 71 and 1,104 lb heavier.
  On the thesis' 1-sigma cases no command is cut.

details["guidance"]: one entry per interval: time_s, phase ("net1", "net2", "closing",
"retarget", "handover"; after "handover", the entries of the method it handed to),
pitch_command_deg, predicted_time_to_go_s, meco_velocity_command_fps, feasibility (True if
the command was replaced), domain (net 1's tube distance), retarget_burn_s (burn time left).
details["domain_guard_handover_time_s"] (`sim_core.sim.results.HANDOVER_KEY`): when the domain
guard handed the flight over, absent if it never did (the hand-over's guidance entry says why,
"handover_cause" "domain" or "feasibility", to which method, "handover_to" "pc-optimal" or
"pc", and how the first solve went, "handover_solve"); a failure after a hand-over says so in
its reason and carries the same key in `GuidanceFailed.details`.
"""

import math
import time
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from sim_core.compiled import codegen
from sim_core.methods import pc, pc_optimal
from sim_core.methods.nn.model import RETRAIN, ModelError, NNModel, load_model, recorded_definition
from sim_core.methods.nn.training_set import GUIDANCE_INTERVAL_S, SWITCH_TIME_TO_GO_S
from sim_core.methods.pc.aim import Aim, aim_of
from sim_core.methods.pc.sequence import Z_SCALE
from sim_core.models import constants as C
from sim_core.models import planet_numbers
from sim_core.models.aero import AeroTables
from sim_core.models.atmosphere import profile
from sim_core.models.dynamics import N_STATE, kinematics
from sim_core.models.orbit import apsides_expr
from sim_core.models.planet_numbers import PlanetNumbers
from sim_core.sim import flight, results
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import (
    GuidanceFailed,
    Segment,
    ended_before_meco,
    fly_for,
    segments_result,
)
from sim_core.sim.results import HANDOVER_KEY

DATA_DIR = Path(__file__).parents[2] / "data"
DEFAULT_MODEL_PATH = DATA_DIR / "nn_model_default.json"
SHIPPED_MODELS = "nn_*.json"  # the shipped model files in DATA_DIR
# the shipped models by name (README: their training commands): "default", trained on the
# Table 5.1 initial-state sigmas x 1.5 (wide enough for the stress preset), the thesis' own
# training domain (sigmas x 1), kept for nn-thesis comparisons, and one per other shipped
# definition (sim_core/data/definitions), trained about its own nominal
MODELS = {
    "default": DEFAULT_MODEL_PATH,
    "thesis-1sigma": DATA_DIR / "nn_thesis_1sigma.json",
    "centaur-gto": DATA_DIR / "nn_centaur_gto.json",
    "simple-vacuum": DATA_DIR / "nn_simple_vacuum.json",
}


def model_path(name_or_path: str | Path | None, definition_sha256: str | None = None) -> Path:
    """A shipped model's file by its MODELS name, else the path itself; None: the shipped
    model of the definition of `definition_sha256` (`shipped_model_for`; without a digest,
    the thesis' default), ModelError naming the training command when none is shipped."""
    if name_or_path is not None:
        return MODELS.get(str(name_or_path), Path(name_or_path))
    if definition_sha256 is None:
        return DEFAULT_MODEL_PATH
    found = shipped_model_for(definition_sha256)
    if found is None:
        raise ModelError(
            f"no shipped model is trained on definition {definition_sha256[:12]}: train one "
            f"with `{RETRAIN}` and fly it as nn_model_path (ascent fly --model)"
        )
    return found


def shipped_model_for(definition_sha256: str) -> Path | None:
    """The shipped model trained on the definition of this digest: the first shipped model
    file (SHIPPED_MODELS, the default first, then by name) that records it; None if none."""
    files = sorted(DATA_DIR.glob(SHIPPED_MODELS), key=lambda p: (p != DEFAULT_MODEL_PATH, p.name))
    return next((p for p in files if recorded_definition(p) == definition_sha256), None)


FEASIBILITY_BOUND_DEG = 10.0
DOMAIN_LIMIT = 2.0  # tube widths outside net 1's training tube beyond which it is not trusted
MAX_INTERVALS = 1000
HANDOVER_NOTE = "after the domain guard handed over"  # in the reason of a failure after one
RETARGET_MIN_S = 0.1  # shortest burn time of a closing re-target
RETARGET_FINAL_S = 3.0  # with less burn time left, the last re-target is flown to MECO


@dataclass(frozen=True)
class NNOptions:
    """Which of our additions to the thesis' NN guidance are on (module docstring)."""

    feasibility: bool = True
    retarget: bool = True
    retarget_every_s: float = 3.0  # re-solve the closing re-target this often
    domain_guard: bool = True


THESIS = NNOptions(retarget=False, domain_guard=False)


@lru_cache(maxsize=4)
def _cached(path: str, mtime_ns: int, size: int) -> NNModel:
    """load_model(path); the file's mtime and size are part of the cache key only."""
    return load_model(path)


def cached_model(path: str | Path) -> NNModel:
    """The verified model of a file, loaded once per process while the file is unchanged."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        return load_model(p)  # raises ModelError naming the file
    return _cached(str(p), st.st_mtime_ns, st.st_size)


@cache
def features_function() -> ca.Function:
    """(state, the planet's numbers `PlanetNumbers.vector()`) -> (v_R [ft/s], h_gd [ft],
    gamma_R [deg], W [lb], perigee, apogee [nmi] above the mean radius, eq. 3.1)."""
    return codegen.compiled_function("nn_features", _features_fn)


def _features_fn() -> ca.Function:
    x = ca.SX.sym("x", N_STATE)
    pv = ca.SX.sym("planet", planet_numbers.N_NUMBERS)
    planet = PlanetNumbers.symbolic(pv)
    k = kinematics(x, ca.DM.zeros(profile.N_CHANNELS), planet)  # no wind: v_R Earth-relative
    radius_mean = 0.5 * (planet.radius_equatorial_ft + planet.radius_polar_ft)  # eq. 3.1
    per, apo, _, _ = apsides_expr(x[0:3], x[3:6], planet.mu_ft3_s2, radius_mean)
    out = ca.vertcat(
        k.v_r_fps,
        k.altitude_gd_ft,
        k.flight_path_r_rad / C.DEG,
        x[6],
        per / C.FT_PER_NMI,
        apo / C.FT_PER_NMI,
    )
    return ca.Function("nn_features", [x, pv], [out])


def features(x: np.ndarray, planet: np.ndarray) -> np.ndarray:
    """The networks' inputs of a state on the planet of numbers `planet`
    (`PlanetNumbers.vector()`): net 1's four, then net 2's two (module docstring)."""
    return np.asarray(features_function()(x, planet)).ravel()


def fly_nn(
    case: Case,
    model: NNModel,
    step_s: float = 1.0,
    aero: AeroTables | None = None,
    options: NNOptions = NNOptions(),
    method: str = "nn",
) -> results.FlightResult:
    """Fly `case` with NN guidance -> FlightResult `method` (module docstring)."""
    if not (np.isfinite(step_s) and 0.01 <= step_s <= 10.0):
        raise ValueError("step_s: must be within 0.01..10 s")
    aim = aim_of(case, aero)  # the mission of pc's inner loop (re-target, hand-over)
    if options.retarget or options.domain_guard:
        pc.nominal_solution(aero, aim)  # inner loop built once per process (not timed)
    t_start = time.perf_counter()
    p_true = flight.split_parameters(case.parameters())
    planet = case.planet_numbers().vector()
    nets = model.nets
    fit = tuple(float(c) for c in model.pitch_fit_deg)
    dtg = GUIDANCE_INTERVAL_S
    x = case.initial_state()
    segments: list[Segment] = []
    log: list[dict[str, Any]] = []
    v_meco = math.inf
    phase = "net1"
    held: tuple[Retarget, float] | None = None  # the last closing re-target and its time [s]
    handover_s: float | None = None  # when the domain guard handed the flight over [s]
    end = ""

    def feasible(t: float, pitch_deg: float) -> tuple[float, bool]:
        a, b, c, d = fit
        ref = ((a * t + b) * t + c) * t + d
        if options.feasibility and abs(pitch_deg - ref) > FEASIBILITY_BOUND_DEG:
            return ref, True
        return pitch_deg, False

    def fly(pitch_deg: float, duration_s: float) -> str:
        """Hold the pitch for duration_s (math.inf: until MECO); a MECO velocity command the
        vehicle has already passed cuts off at once."""
        nonlocal x
        if v_meco <= float(np.linalg.norm(x[3:6])):
            segments.append((x[None, :], pitch_deg * C.DEG))
            return "meco"
        if math.isinf(duration_s):
            raw = flight.pitch_model(aero).fly(
                x, np.array([pitch_deg * C.DEG]), v_meco, p_true, step_s
            )
            states, reason = raw.states, raw.end_reason
        else:
            states, reason = fly_for(x, pitch_deg * C.DEG, duration_s, v_meco, p_true, step_s, aero)
        segments.append((states, pitch_deg * C.DEG))
        x = states[-1]
        return reason

    def command(
        entry: dict[str, Any], phase: str, pitch_deg: float, duration_s: float, **logged: Any
    ) -> str:
        """Log this interval's command (guidance history) and fly it."""
        log.append(entry | {"phase": phase, "pitch_command_deg": pitch_deg} | logged)
        return fly(pitch_deg, duration_s)

    for _ in range(MAX_INTERVALS):
        t = float(x[7])
        f = features(x, planet)
        pitch1, tgo = (float(v) for v in nets["net1"](f[None, :4])[0])
        entry: dict[str, Any] = {"time_s": t, "predicted_time_to_go_s": tgo}
        if phase == "net1" and tgo <= SWITCH_TIME_TO_GO_S:
            phase = "net2"
        domain = model.tube.distance(f[:4])
        pitch, cut = feasible(t, pitch1)
        distrusted = "domain" if domain > DOMAIN_LIMIT else "feasibility" if cut else ""
        if phase == "net1" and options.domain_guard and distrusted:
            pitch, _ = feasible(t, math.inf)  # the thesis' fallback: the nominal pitch fit
            entry |= {"phase": "handover", "domain": domain, "pitch_command_deg": pitch}
            entry["handover_cause"] = distrusted
            log.append(entry)
            handover_s = t
            try:
                end = _hand_over(x, pitch * C.DEG, p_true, step_s, aero, aim, segments, log)
            except GuidanceFailed as exc:
                to = entry.get("handover_to", "pc")
                raise GuidanceFailed(
                    f"{HANDOVER_NOTE} to {to} at t = {t:.1f} s: {exc.reason}", {HANDOVER_KEY: t}
                ) from exc
            break
        if phase == "net1":
            end = command(entry, "net1", pitch, dtg, feasibility=cut, domain=domain)
            if end:
                break
            continue
        pitch2 = float(nets["net2"](f[None, 4:6])[0, 0])
        final_pitch, v_close = (float(v) for v in nets["closing"](f[None, :4])[0])
        if options.retarget and (held is None or t - held[1] >= options.retarget_every_s - 1e-9):
            warm = (
                (pitch2 * C.DEG, tgo)
                if held is None
                else (held[0].pitch_rad, held[0].duration_s - (t - held[1]))
            )
            rt = retarget(x, warm[0], warm[1], aero, aim)
            entry["retarget_iterations"] = rt.iterations
            if rt.ok:
                held = (rt, t)
            else:
                entry["retarget_failed"] = True  # the previous solution is held, if any
        if held is not None:
            rt, t_rt = held
            v_meco = rt.v_meco_fps
            remaining = rt.duration_s - (t - t_rt)
            last = remaining <= RETARGET_FINAL_S  # the final re-target is flown to MECO
            end = command(
                entry,
                "retarget",
                rt.pitch_rad / C.DEG,
                math.inf if last else dtg,
                meco_velocity_command_fps=v_meco,
                retarget_burn_s=remaining,
                predicted_altitude_gd_ft=rt.altitude_ft,
            )
            if last or end:
                break
            continue
        v_meco = v_close
        closing = tgo <= dtg  # the closing net's final pitch, flown to MECO
        pitch, cut = feasible(t, final_pitch if closing else pitch2)
        end = command(
            entry,
            "closing" if closing else "net2",
            pitch,
            math.inf if closing else dtg,
            feasibility=cut,
            meco_velocity_command_fps=v_meco,
        )
        if closing or end:
            break
    else:
        end = "time_limit"
    if end != "meco":
        where = "" if handover_s is None else f" ({HANDOVER_NOTE} at t = {handover_s:.1f} s)"
        raise ended_before_meco(
            case, end, x, where, {} if handover_s is None else {HANDOVER_KEY: handover_s}
        )
    frame = results.frame_of(case)
    r = segments_result(method, segments, end, p_true, aero, log, step_s, t_start, frame)
    if handover_s is None:
        return r
    return r.model_copy(update={"details": r.details | {HANDOVER_KEY: handover_s}})


@dataclass(frozen=True)
class Retarget:
    """A closing re-target: hold `pitch_rad` until the inertial velocity is `v_meco_fps`
    (`duration_s` on nominal models) to meet the apsides; `altitude_ft` at MECO predicted."""

    ok: bool
    pitch_rad: float
    duration_s: float
    v_meco_fps: float
    altitude_ft: float
    iterations: int


def retarget(
    x: np.ndarray,
    pitch_rad: float,
    duration_s: float,
    aero: AeroTables | None = None,
    aim: Aim | None = None,
) -> Retarget:
    """Closing re-target from x on pc's inner loop (nominal models, exact Jacobians): pc's
    damped Newton on (pitch, burn time) for the middles of the perigee and apogee ranges, the
    pitch held to MECO (the thesis' final-pitch segment). The geodetic altitude and the
    flight path angle are left free and checked against eq. 4.9 by the caller. `aim`: the
    mission (default: the thesis')."""
    il = pc.inner_loop(aero, aim)
    zs = Z_SCALE

    def system(u: np.ndarray) -> tuple[pc.Evaluation, np.ndarray, np.ndarray]:
        c, t = u[0] * zs[0], u[1] * zs[1]
        ev = il.eval(x, c, 0.0, np.array([c, 0.5 * t, c, 0.5 * t]))
        j = ev.jac[:2]
        jac = np.column_stack([j[:, 0] + j[:, 2], 0.5 * (j[:, 1] + j[:, 3])])
        return ev, ev.r[:2], jac

    def trial(u: np.ndarray, du: np.ndarray, step: float) -> np.ndarray:
        u_try = u + step * du
        u_try[1] = max(u_try[1], RETARGET_MIN_S / zs[1])
        return u_try

    u0 = np.array([pitch_rad / zs[0], max(duration_s, RETARGET_MIN_S) / zs[1]])
    nt = pc.damped_newton(system, trial, u0, 2)
    u, ev = nt.z, nt.evaluation
    return Retarget(
        nt.converged and ev.energy_end < 0.0,
        float(u[0] * zs[0]),
        float(u[1] * zs[1]),
        float(np.linalg.norm(ev.x_end[3:6])),
        float(ev.g[2]),
        nt.iterations,
    )


def _hand_over(
    x: np.ndarray,
    theta_rad: float,
    p_true: tuple[ca.DM, ca.DM],
    step_s: float,
    aero: AeroTables | None,
    aim: Aim,
    segments: list[Segment],
    log: list[dict[str, Any]],
) -> str:
    """Domain-guard recovery from x to MECO, theta flown during the first interval: pc-optimal
    (`pc_optimal.pco_loop`), its first law IPOPT's optimum from the nominal law advanced to
    the current time (the guess check and the wide-bounds retry of `optimize_interval`); if
    that solve fails, the predictor-corrector, warm-started from the event sequence's optimum
    from x (`pc.replan`, from its nominal solution advanced to the current time and a few
    level guesses): the networks may have left the vehicle far from anything the nominal's
    warm start reaches. The hand-over's guidance entry says which ("handover_to":
    "pc-optimal" or "pc"), how its first solve went ("handover_solve") and, for pc, what the
    re-plan found ("replan"). -> the end reason."""
    t = float(x[7])
    dtg = pc.guidance_interval(t, aim)
    il = pc_optimal.optimal_inner_loop(aero, aim)
    law = pc_optimal.shift_law(pc_optimal.nominal_law(aero, aim), t + dtg)
    res, recoveries = pc_optimal.optimize_interval(il, x, theta_rad, theta_rad, dtg, law, False)
    entry = log[-1]
    entry["handover_solve"] = {"status": res.status, "iterations": res.iterations} | (
        {"recoveries": recoveries} if recoveries else {}
    )
    if res.converged:
        entry["handover_to"] = "pc-optimal"
        states, entries, end = pc_optimal.pco_loop(
            x, (theta_rad, theta_rad, dtg), res.law, p_true, step_s, aero, aim=aim
        )
    else:
        entry["handover_to"] = "pc"
        nom = pc.nominal_solution(aero, aim)
        z0 = _advanced(nom.z, t + dtg, dtg)
        z, entry["replan"] = pc.replan(x, theta_rad, dtg, z0, aero, aim)
        states, entries, end = pc.pc_loop(x, theta_rad, z, nom.c4_fps, p_true, step_s, aero, aim)
    segments.extend(states)
    log.extend(entries)
    return end


def _advanced(z: np.ndarray, elapsed_s: float, dtg_s: float) -> np.ndarray:
    """pc's sequence z (c1, c2, c3, t3) from staging, started elapsed_s later: c2 shortened,
    or past its second segment, its last pitch over the rest, split in two."""
    c1, c2, c3, t3 = z
    if c2 - elapsed_s >= dtg_s:
        return np.array([c1, c2 - elapsed_s, c3, t3])
    rest = max(c2 + t3 - elapsed_s, 2.0 * dtg_s)
    return np.array([c3, 0.5 * rest, c3, 0.5 * rest])
