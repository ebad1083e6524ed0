"""What the predictor-corrector's guidance computer knows of its mission (thesis 4.2.1): the
nominal models it predicts on, the targets it aims at and the numbers that pace it.

`aim_of(case, aero)` gives a case's `Aim`, from its definition (none: the thesis'):

- the nominal case's parameters (100% thrust and aero, the planet's nominal atmosphere, no
  wind): graph inputs of the compiled inner loop, so that one build serves every definition
  of the same structure;
- the targets: the middles of the case's eq. 4.9 box (`targets.Box`) in the form the inner
  loop aims with, the mean perigee and apogee altitudes and the geodetic altitude, scaled by
  the ranges' half-widths (|r| = 1 is the edge of the box); for a box that holds a circular
  orbit (`Box.round`) the smooth `targets.ROUND_TARGETS` instead: the mean altitude and
  (a e)^2 at the middles of `Box.round_bounds`, and as the altitude the mean altitude (within
  the box's range), which such an orbit passes (the middle of the box's altitude range may
  lie above its apogee);
- the flight path angle below which a prediction is rejected (the box's low end; free for a
  circular box, whose angle is at most asin(e)), the target orbit's specific energy, the
  weight floor (`Case.guards`), the longest segment (the NLP's longest MECO time,
  `table_limits`);
- the four target ranges in the aimed form (`lower`, `upper`: the box's, or for a circular
  box `Box.round_bounds`), which pc-optimal's inner problem keeps to;
- from `[guidance]` (`sim_core.definition.guidance`) where the definition gives them, else
  derived from the definition's nominal optimum (`optimize.nominal_optimum`) flown open loop:
  the altitude floor (ALTITUDE_FLOOR_SHARE of the start's altitude), the switch to the short
  guidance interval (INTERVAL_SWITCH_SHARE of the nominal burn), pc's first guess of its
  nominal solve (the relative pitch at GUESS_TIMES of the burn, each segment half of it) and
  pc-optimal's (the pitch at LAW_NODES equally spaced times over the burn, and the burn).
"""

from dataclasses import dataclass
from functools import cache

import numpy as np

from sim_core.definition import load
from sim_core.definition.loading import digest
from sim_core.definition.model import Definition
from sim_core.methods import table_limits
from sim_core.models import constants as C
from sim_core.models.aero import AeroTables
from sim_core.models.dynamics import N_SCALARS
from sim_core.sim.case import Case

THESIS_NAME = "thesis-tsto"  # the definition of a case without one
ALTITUDE_FLOOR_SHARE = 0.5  # derived floor: a prediction that loses half the start's altitude
# derived interval switch: the thesis' schedule (3 s intervals from 200 s of a ~278 s burn,
# thesis 4.2.2) as a share of the nominal optimum's burn
INTERVAL_SWITCH_SHARE = 0.72
GUESS_TIMES = (0.25, 0.75)  # shares of the nominal burn where pc's first guess samples the pitch
LAW_NODES = 6  # nodes of pc-optimal's piecewise-linear pitch law


@dataclass(frozen=True, eq=False)
class Aim:
    """A mission as pc's inner loop sees it (module docstring). Angles [rad] inside; times
    [s]; altitudes [ft]; the targets in `targets.PLANET_TARGETS` / `ROUND_TARGETS` units.
    Compared and hashed by identity (`aim_of` gives one per definition and aero): the
    compiled inner loops are cached per aim, looked up every guidance interval."""

    scalars: tuple[float, ...]  # the nominal case's scalars (`dynamics.N_SCALARS`)
    tables: tuple[float, ...]  # its atmosphere tables
    start: tuple[float, ...]  # its initial state (8)
    round_form: bool
    values: tuple[float, float, float]
    scale: tuple[float, float, float]
    flight_path_min_deg: float
    target_energy_ft2_s2: float
    weight_floor_lb: float
    altitude_floor_ft: float
    time_max_s: float
    interval_switch_time_s: float
    nominal_guess: tuple[float, float, float, float]  # z = (c1 [rad], c2 [s], c3 [rad], t3 [s])
    lower: tuple[float, ...]  # the four targets' ranges, aimed form
    upper: tuple[float, ...]
    law_guess: tuple[float, ...]  # pc-optimal's first guess: LAW_NODES pitches [rad], burn [s]


@cache
def _thesis_definition() -> Definition:
    return load(THESIS_NAME).definition


def aim_of(case: Case, aero: AeroTables | None = None) -> Aim:
    """The Aim of a case's definition (the thesis' for a case without one), built once."""
    if case.definition is None:
        return _aim(None, aero)
    key = digest(case.definition)
    _NOMINALS.setdefault(key, Case.nominal(case.definition))
    return _aim(key, aero)


_NOMINALS: dict[str, Case] = {}  # digest -> the nominal case of that definition


@cache
def _aim(key: str | None, aero: AeroTables | None) -> Aim:
    nominal = Case() if key is None else _NOMINALS[key]
    d = _thesis_definition() if key is None else nominal.definition
    assert d is not None
    hints = d.guidance
    box = table_limits.box_of(nominal)
    p = nominal.parameters()
    if box.round:
        lo4, hi4 = box.round_bounds()
    else:
        lo4, hi4 = np.array(box.lower), np.array(box.upper)
    lo, hi = lo4.copy(), hi4.copy()
    lo[2], hi[2] = box.lower[2], box.upper[2]  # the box's altitude range
    values = 0.5 * (lo[:3] + hi[:3])
    scale = tuple(float(v) for v in 0.5 * (hi[:3] - lo[:3]))
    mean_nmi = values[0] if box.round else 0.5 * (values[0] + values[1])
    if box.round:  # the altitude an orbit of that mean altitude passes (ROUND_TARGETS' note)
        values[2] = min(max(mean_nmi * C.FT_PER_NMI, box.lower[2]), box.upper[2])
    planet = nominal.planet_numbers()
    radius_mean = 0.5 * (planet.radius_equatorial_ft + planet.radius_polar_ft)
    a = radius_mean + mean_nmi * C.FT_PER_NMI
    floor = hints.pc_altitude_floor_ft or ALTITUDE_FLOOR_SHARE * nominal.altitude_gd_ft
    switch, guess, law = hints.pc_interval_switch_time_s, _given_guess(d), _given_law(d)
    if switch is None or guess is None or law is None:
        burn_s, derived, derived_law = _from_nominal_optimum(nominal, aero)
        switch = switch or INTERVAL_SWITCH_SHARE * burn_s
        guess = guess or derived
        law = law or derived_law
    return Aim(
        tuple(float(v) for v in p[:N_SCALARS]),
        tuple(float(v) for v in p[N_SCALARS:]),
        tuple(float(v) for v in nominal.initial_state()),
        box.round,
        tuple(float(v) for v in values),  # type: ignore[arg-type]
        scale,  # type: ignore[arg-type]
        -90.0 if box.round else box.lower[3],
        -planet.mu_ft3_s2 / (2.0 * a),
        nominal.guards()[0],
        floor,
        table_limits.limits_of(nominal).meco_time_s[1],
        switch,
        guess,
        tuple(float(v) for v in lo4),
        tuple(float(v) for v in hi4),
        law,
    )


def _given_guess(d: Definition) -> tuple[float, float, float, float] | None:
    """The first guess `[guidance]` gives, as z, or None."""
    pitch, times = d.guidance.pc_pitch_guess_deg, d.guidance.pc_time_guess_s
    if pitch is None or times is None:
        return None
    return (pitch[0] * C.DEG, times[0], pitch[1] * C.DEG, times[1])


def _given_law(d: Definition) -> tuple[float, ...] | None:
    """pc-optimal's first guess `[guidance]` gives (pitches [rad], burn [s]), or None."""
    pitch, burn = d.guidance.pc_optimal_pitch_guess_deg, d.guidance.pc_optimal_burn_guess_s
    if pitch is None or burn is None:
        return None
    if len(pitch) != LAW_NODES:
        raise ValueError(f"guidance.pc_optimal_pitch_guess_deg: needs {LAW_NODES} values")
    return (*np.radians(pitch).tolist(), burn)


def _from_nominal_optimum(
    nominal: Case, aero: AeroTables | None
) -> tuple[float, tuple[float, float, float, float], tuple[float, ...]]:
    """(burn time [s], pc's first guess z, pc-optimal's first law) from the definition's
    nominal optimum, flown open loop."""
    from sim_core.methods.openloop import fly_openloop
    from sim_core.methods.optimize import nominal_optimum

    c = nominal_optimum(aero, case=nominal).controls
    r = fly_openloop(nominal, c.alpha_table_deg, c.meco_velocity_fps, aero=aero)
    t = np.asarray(r.history.time_s)
    pitch = np.radians(r.history.pitch_r_deg)
    burn = float(t[-1] - t[0])
    c1, c3 = (float(np.interp(t[0] + s * burn, t, pitch)) for s in GUESS_TIMES)
    nodes = np.interp(np.linspace(t[0], t[-1], LAW_NODES), t, pitch)
    return burn, (c1, 0.5 * burn, c3, 0.5 * burn), (*nodes.tolist(), burn)
