"""The predictor-corrector's event sequence, targets and schedule (thesis 4.2.1-4.2.2).

From the current state the inner loop predicts

1. the current pitch command for dtg (the guidance interval), N_SEG1 RK4 steps;
2. pitch = c1 for c2 seconds, N_SEG2 RK4 steps of c2 / N_SEG2;
3. pitch = c3 for t3 seconds, N_SEG3 RK4 steps of t3 / N_SEG3; MECO at the end, so the
   MECO inertial velocity c4 = |v(end)| is a result.

Carrying t3 instead of c4 (as table_nlp.py carries t_f) keeps the end state smooth in the
controls: fixed step counts of variable length, no fractional last step. The unknowns are
z = (c1 [rad], c2 [s], c3 [rad], t3 [s]); c4 follows from z.

Targets: eq. 4.9 aimed at the middle of each range (`aim.Aim`: for the thesis perigee 50.005
nmi, apogee 100.005 nmi, geodetic altitude 377,500 ft); residuals scaled by the half-widths,
controls by Z_SCALE. The constants of the schedule, the Newton solve and the recoveries
(thesis fig. 4.6) live here, shared by the inner loop, its recoveries and the outer loop;
`GuidanceFailed` is the closed-loop driver's (`sim_core.sim.closed_loop`).
"""

import numpy as np

from sim_core.methods.pc.aim import Aim
from sim_core.models import constants as C
from sim_core.models.dynamics import N_STATE

# --- guidance schedule (thesis 4.2.2) ---------------------------------------------------------
GUIDANCE_INTERVAL_EARLY_S = 5.0
GUIDANCE_INTERVAL_LATE_S = 3.0
MIN_TIME_TO_GO_S = 10.0  # below this predicted time-to-go, stop guiding and fly to MECO
MAX_INTERVALS = 400  # safety stop on the guidance loop
MAX_FAILED_INTERVALS = 3  # consecutive intervals without a solution -> GuidanceFailed

# --- inner-loop discretization ----------------------------------------------------------------
N_SEG1 = 2  # RK4 steps over the current guidance interval
N_SEG2 = 20  # RK4 steps of c2 / N_SEG2
N_SEG3 = 20  # RK4 steps of t3 / N_SEG3
N_Z = 4  # (c1, c2, c3, t3)
N_TARGETED = 3  # perigee, apogee, geodetic altitude (eq. 4.9 middles)
WEIGHT = N_STATE - 2  # the weight's index in the state [lb]

# --- scales ----------------------------------------------------------------------------------
# control scale: 10 deg of pitch weighs as much as 10 s of segment time (the gauge metric)
PITCH_SCALE_RAD = 10.0 * C.DEG
TIME_SCALE_S = 10.0
Z_SCALE = np.array([PITCH_SCALE_RAD, TIME_SCALE_S, PITCH_SCALE_RAD, TIME_SCALE_S])
W_SCALE_LB = 1.0e4

# --- Newton --------------------------------------------------------------------------------
NEWTON_TOLERANCE = 1e-2  # max scaled residual (5e-5 nmi on the apsides, 25 ft of altitude)
NEWTON_MAX_ITERATIONS = 12
IPOPT_TOLERANCE = 0.5 * NEWTON_TOLERANCE  # IPOPT's target band, inside Newton's acceptance
LINE_SEARCH_HALVINGS = 8
ARMIJO = 1e-4

# --- bounds and recoveries (thesis 4.2.1, fig. 4.6) --------------------------------------------
PITCH_BOUND_DEG = 15.0  # +- about the warm start
PITCH_LIMITS_DEG = (-60.0, 80.0)  # absolute pitch limits of the inner loop
PITCH_BOUND_RAISE_DEG = 15.0  # altitude-floor recovery: raise the upper pitch bound
HYPERBOLIC_PITCH_DROP_DEG = 5.0  # hyperbolic-orbit recovery: lower the pitch guesses
DESCENDING_C3_RAISE_DEG = 5.0  # descending-branch recovery: raise the last pitch guess
C2_SHORTEN_FACTOR = 0.5  # third-event (and mass) recovery: shorter c2 (t3) guess
T3_MIN_S = 1.0  # shortest last segment
MAX_RECOVERIES = 6  # recovery attempts per guidance interval
IPOPT_MAX_ITERATIONS = 100  # per IPOPT solve (feasibility fallback, nominal optimum)
CONVERGED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def guidance_interval(time_s: float, aim: Aim) -> float:
    """The guidance interval dtg [s] at trajectory time t (thesis 4.2.2: the short one from
    the aim's switch time on)."""
    if time_s < aim.interval_switch_time_s - 1e-9:
        return GUIDANCE_INTERVAL_EARLY_S
    return GUIDANCE_INTERVAL_LATE_S
