"""The check-step flight of an optimum against eq. 4.9 (thesis 4.1): the miss, and a
Gauss-Newton polish onto the ranges (`optimize_case` after its defect correction).

Controls here are one vector u = (the alpha table [deg] at constants.ALPHA_NODES_VR_FPS, the
MECO velocity [ft/s]), flown by a `FlightModel` whose steering is the alpha table.
"""

from typing import Any

import numpy as np

from sim_core.models import constants as C
from sim_core.models.targets import Box
from sim_core.sim import flight

# residual outside the eq. 4.9 ranges accepted after refinement (nmi, nmi, ft, deg)
REFINE_TOLERANCE = np.array([1e-4, 1e-4, 1.0, 1e-4])
POLISH_ITERATIONS = 6  # Gauss-Newton steps on the check-step flight (`polish`)
POLISH_STEP = 1e-4  # its finite-difference step (deg of alpha, hundreds of ft/s)
# how far inside its range a polished target is aimed (nmi, nmi, ft, deg)
POLISH_MARGIN = np.array([0.0025, 0.0025, 100.0, 0.01])
# the targets a polish step holds even inside their ranges: the 0.01 nmi apsis ranges (the
# altitude and flight path angle, wide ranges, are moved only when outside; holding all four
# would ask for an orbit position the apsides and altitude already fix)
POLISH_HELD = np.array([True, True, False, False])
N_ALPHA = len(C.ALPHA_NODES_VR_FPS)


def inside(raw: flight.RawFlight, box: Box) -> bool:
    """Whether a flight's end state meets the box's eq. 4.9 ranges to the refinement
    tolerance."""
    g = box.values(raw.states[-1])
    return bool(np.all(np.array(list(box.residuals(g).values())) <= REFINE_TOLERANCE))


def polish(
    model: flight.FlightModel,
    x0: np.ndarray,
    case_p: Any,
    u0: np.ndarray,
    raw: flight.RawFlight,
    step_s: float,
    box: Box,
) -> tuple[np.ndarray, flight.RawFlight, int]:
    """Gauss-Newton on the check-step flight itself, for the cases defect correction leaves
    outside the ranges: the shift (check-step minus NLP targets) is not a smooth function of
    the controls, since the 10 s steps put the 3 g throttle-down and MECO inside different
    steps as the controls move, and on some cases it jumps between two values, each sending
    the next solution to the other side of the 0.01 nmi apsis ranges (thesis campaign seed 1,
    cases 74 and 99: tests/data/optimize_refine_two_cycle_*.json). Each step flies the
    controls u0 (module docstring) and their finite-difference perturbations at `step_s` and
    takes the least-norm control change that puts every target outside its range
    POLISH_MARGIN inside it (the others held); the weight moves by the multipliers times that
    change, a few lb. -> (controls, flight, steps taken); u0 and `raw` when no step lands
    inside."""
    lo, hi = np.array(box.lower), np.array(box.upper)
    scale = np.r_[np.ones(N_ALPHA), 100.0]  # deg, then hundreds of ft/s
    u = np.asarray(u0, dtype=float) / scale

    def fly(uu: np.ndarray) -> tuple[flight.RawFlight, np.ndarray]:
        v = uu * scale
        r = model.fly(x0, np.radians(v[:N_ALPHA]), float(v[N_ALPHA]), case_p, step_s)
        return r, box.values(r.states[-1])

    g = box.values(raw.states[-1])
    for step in range(1, POLISH_ITERATIONS + 1):
        aim = np.clip(g, lo + POLISH_MARGIN, hi - POLISH_MARGIN)
        rows = (aim != g) | POLISH_HELD
        jac = np.column_stack(
            [(fly(u + POLISH_STEP * e)[1] - g) / POLISH_STEP for e in np.eye(N_ALPHA + 1)]
        )
        u = u + np.linalg.lstsq(jac[rows], (aim - g)[rows], rcond=None)[0]
        r, g = fly(u)
        if r.end_reason != "meco":
            break
        if inside(r, box):
            return u * scale, r, step
    return np.asarray(u0, dtype=float), raw, step
