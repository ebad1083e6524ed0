"""pc-optimal (not in the thesis): the predictor-corrector (`sim_core.methods.pc`) with an
inner loop that maximizes the injected weight over a piecewise-linear pitch law.

- `inner_loop`: the nominal-model NLP (pitch nodes [rad], burn time [s]), IPOPT, the Newton
  re-targeting on its active constraints, the guess check, the nominal optimum;
- `outer_loop`: the flight (`fly_pc_optimal`; `pco_loop` from any state), pc's outer loop
  flying the law.
"""

from sim_core.methods.pc_optimal.inner_loop import (
    LawSolve,
    OptimalInnerLoop,
    ascending_guess,
    law_pitch,
    nominal_law,
    optimal_inner_loop,
    optimize_interval,
    shift_law,
)
from sim_core.methods.pc_optimal.outer_loop import fly_pc_optimal, pco_loop

__all__ = [
    "LawSolve",
    "OptimalInnerLoop",
    "ascending_guess",
    "fly_pc_optimal",
    "law_pitch",
    "nominal_law",
    "optimal_inner_loop",
    "optimize_interval",
    "pco_loop",
    "shift_law",
]
