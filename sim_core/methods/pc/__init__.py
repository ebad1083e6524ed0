"""Predictor-corrector guidance (thesis 4.2): a nominal-model inner loop re-targets the orbit
every guidance interval; the outer loop flies the "actual" vehicle at the held pitch command.

- `sequence`: the event sequence the inner loop predicts (three pitch segments, unknowns
  z = (c1 [rad], c2 [s], c3 [rad], t3 [s])), its targets (eq. 4.9 middles), scales, schedule
  (thesis 4.2.2) and limits.
- `inner_loop`: the guidance computer (thesis 4.2.1): prediction on nominal models, damped
  Newton on the squared system, IPOPT feasibility fallback, the nominal optimum.
- `recovery`: the automatic recovery checks (thesis fig. 4.6), one interval's solve, and the
  re-plan of a far-off state.
- `homotopy`: the continuation in the initial state that carries a first solve from the
  nominal start to a dispersed one (pc's and pc-optimal's, not in the thesis).
- `outer_loop`: warm starts, closing to MECO, the result (`fly_pc`), on the closed-loop
  driver every guidance method shares (`sim_core.sim.closed_loop`: the true vehicle between
  solves, `GuidanceFailed`).

"pc-optimal" (not in the thesis, `sim_core.methods.pc_optimal`) flies the same loops with an
inner loop that maximizes the injected weight over a piecewise-linear pitch law.
"""

from sim_core.methods.pc.inner_loop import (
    Evaluation,
    NewtonResult,
    Solution,
    damped_newton,
    inner_loop,
    nominal_solution,
    predict_states,
)
from sim_core.methods.pc.outer_loop import fly_pc, pc_loop, shift_warm_start
from sim_core.methods.pc.recovery import replan, solve_interval
from sim_core.methods.pc.sequence import guidance_interval
from sim_core.sim.closed_loop import GuidanceFailed

__all__ = [
    "Evaluation",
    "GuidanceFailed",
    "NewtonResult",
    "Solution",
    "damped_newton",
    "fly_pc",
    "guidance_interval",
    "inner_loop",
    "nominal_solution",
    "pc_loop",
    "predict_states",
    "replan",
    "shift_warm_start",
    "solve_interval",
]
