"""Training sets of the three networks, sampled from optimized trajectories (thesis 4.3.1).

Each optimized case (nominal thrust, aero and US76; random initial state) gives a
`Trajectory` (its 1 s time histories to MECO). From them:

* net 1: inputs (relative velocity [ft/s], geodetic altitude [ft], relative flight path angle
  [deg], weight [lb]) -> (pitch command [deg], time-to-go [s]) over the whole trajectory, at
  times spaced `net1_spacing_s` apart with a per-case random offset (so the cases fill the
  time axis between each other's samples; thesis: about 3,000 pairs from 100 cases);
* net 2: inputs (mean perigee, mean apogee altitude [nmi]) -> pitch command [deg] over the last
  SWITCH_TIME_TO_GO_S seconds, linearly interpolated to `net2_per_case` pairs per case
  (thesis: about 1,000 pairs);
* closing net: inputs as net 1 -> (final pitch [deg], MECO inertial velocity [ft/s]) over the
  same last seconds (`net2_per_case` pairs per case).

The pitch command target at time t is the pitch the optimum flies half a guidance interval
later (the mean of the interval the command is held over), not the pitch at t: a command held
for one interval then lags the optimum by half an interval instead of a whole one. Rows carry
their case index so the validation split holds out whole trajectories.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim_core.models import constants as C
from sim_core.models.orbit import apsides

SWITCH_TIME_TO_GO_S = 10.0  # thesis 4.3.1: net 2 and the closing net take over here
GUIDANCE_INTERVAL_S = 1.0  # thesis 4.3.3
NET1_SPACING_S = 10.0  # ~28 pairs per 280 s trajectory: ~3,000 from 100 cases (thesis)
NET2_PER_CASE = 10  # ~1,000 pairs from 100 cases (thesis)
Planet = tuple[float, float] | None  # (mu [ft^3/s^2], mean radius [ft]); None: the thesis'
NET1_INPUTS = ("velocity_r_fps", "altitude_gd_ft", "flight_path_r_deg", "weight_lb")
NET1_OUTPUTS = ("pitch_r_deg", "time_to_go_s")
NET2_INPUTS = ("perigee_altitude_nmi", "apogee_altitude_nmi")
NET2_OUTPUTS = ("pitch_r_deg",)
CLOSING_OUTPUTS = ("final_pitch_r_deg", "meco_velocity_i_fps")


@dataclass(frozen=True)
class Trajectory:
    """An optimized flight's histories (1-D arrays over its time points, MECO last)."""

    time_s: np.ndarray
    velocity_r_fps: np.ndarray
    altitude_gd_ft: np.ndarray
    flight_path_r_deg: np.ndarray
    weight_lb: np.ndarray
    pitch_r_deg: np.ndarray
    velocity_i_fps: np.ndarray
    position_eci_ft: np.ndarray  # (n, 3)
    velocity_eci_fps: np.ndarray  # (n, 3)

    @property
    def meco_time_s(self) -> float:
        return float(self.time_s[-1])

    def net1_inputs_at(self, t: np.ndarray) -> np.ndarray:
        cols = [np.interp(t, self.time_s, getattr(self, name)) for name in NET1_INPUTS]
        return np.column_stack(cols)

    def pitch_command_at(self, t: np.ndarray) -> np.ndarray:
        """The pitch [deg] the optimum flies half an interval after t (held-command target)."""
        tc = np.minimum(t + 0.5 * GUIDANCE_INTERVAL_S, self.meco_time_s)
        return np.interp(tc, self.time_s, self.pitch_r_deg)

    def apsides_nmi(self, idx: np.ndarray, planet: Planet = None) -> np.ndarray:
        """(perigee, apogee) altitudes [nmi] at the history points idx (eq. 3.1) on `planet`
        (mu [ft^3/s^2], mean radius [ft]; None: the thesis')."""
        out = []
        for i in idx:
            a = apsides(self.position_eci_ft[i], self.velocity_eci_fps[i], planet)
            out.append((a.perigee_altitude_ft / C.FT_PER_NMI, a.apogee_altitude_ft / C.FT_PER_NMI))
        return np.array(out)


@dataclass(frozen=True)
class TrainingSet:
    """Inputs (N, n_in), targets (N, n_out) and the case index of every row."""

    inputs: np.ndarray
    targets: np.ndarray
    case: np.ndarray
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    def split(self, validation_cases: np.ndarray) -> tuple["TrainingSet", "TrainingSet"]:
        """(training rows, validation rows): the rows of `validation_cases` held out."""
        held = np.isin(self.case, validation_cases)
        return self._rows(~held), self._rows(held)

    def _rows(self, m: np.ndarray) -> "TrainingSet":
        return TrainingSet(
            self.inputs[m], self.targets[m], self.case[m], self.input_names, self.output_names
        )


def _stack(
    parts: list[tuple[np.ndarray, np.ndarray, int]], ins: tuple[str, ...], outs: tuple[str, ...]
) -> TrainingSet:
    return TrainingSet(
        np.vstack([p[0] for p in parts]),
        np.vstack([p[1] for p in parts]),
        np.concatenate([np.full(len(p[0]), p[2]) for p in parts]),
        ins,
        outs,
    )


def build_sets(
    trajectories: Sequence[Trajectory],
    seed: int,
    net1_spacing_s: float = NET1_SPACING_S,
    net2_per_case: int = NET2_PER_CASE,
    planet: Planet = None,
) -> dict[str, TrainingSet]:
    """The three training sets {"net1", "net2", "closing"} of thesis 4.3.1 (module doc), the
    apsides on `planet` (`results.SummaryFrame.planet` of the trajectories' definition)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2,)))
    net1, net2, closing = [], [], []
    for k, tr in enumerate(trajectories):
        tf = tr.meco_time_s
        t1 = np.arange(rng.uniform(0.0, net1_spacing_s), tf, net1_spacing_s)
        net1.append((tr.net1_inputs_at(t1), np.column_stack([tr.pitch_command_at(t1), tf - t1]), k))
        # last seconds: apsides at the history points, then interpolated (thesis 4.3.1)
        last = np.flatnonzero(tr.time_s >= tf - SWITCH_TIME_TO_GO_S - GUIDANCE_INTERVAL_S)
        aps = tr.apsides_nmi(last, planet)
        t2 = (
            tf
            - SWITCH_TIME_TO_GO_S
            + SWITCH_TIME_TO_GO_S
            * (np.arange(net2_per_case) + rng.uniform(0.0, 1.0))
            / net2_per_case
        )
        per = np.interp(t2, tr.time_s[last], aps[:, 0])
        apo = np.interp(t2, tr.time_s[last], aps[:, 1])
        net2.append((np.column_stack([per, apo]), tr.pitch_command_at(t2)[:, None], k))
        final = np.array([[tr.pitch_r_deg[-1], tr.velocity_i_fps[-1]]])
        closing.append((tr.net1_inputs_at(t2), np.repeat(final, len(t2), axis=0), k))
    return {
        "net1": _stack(net1, NET1_INPUTS, NET1_OUTPUTS),
        "net2": _stack(net2, NET2_INPUTS, NET2_OUTPUTS),
        "closing": _stack(closing, NET1_INPUTS, CLOSING_OUTPUTS),
    }
