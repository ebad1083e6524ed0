"""Continuation in the initial state (not in the thesis): the inner loop's solve carried from a
state its warm start solves to the state it has to solve from.

The first warm start of pc and pc-optimal is the nominal solution, an optimum from the nominal
initial state. A dispersed start far from it (on a long, low thrust-to-weight burn a few
degrees of flight path angle are enough) can make that warm start's prediction useless: the
nominal pitch program from a shallow start sinks through the planet's surface, where the
prediction diverges and the recovery checks read a hyperbolic orbit, and IPOPT finds no way
from there. Between the two states the solution moves smoothly, so `homotopy` solves from the
states x(s) = x_from + s (x_to - x_from), s from 0 to 1, each solve warm-started from the last
one's solution: a first share of HOMOTOPY_FIRST_STEP of the way, the share doubled after a
converged solve and halved after a failed one, given up below HOMOTOPY_MIN_STEP or after
HOMOTOPY_MAX_SOLVES solves. The caller's `solve` is one interval's solve (pc: its recovery
checks, Newton and IPOPT; pc-optimal: IPOPT), from a state and a warm start.
"""

from collections.abc import Callable
from typing import TypeVar

import numpy as np

HOMOTOPY_FIRST_STEP = 0.25  # share of the way from x_from to x_to of the first solve
HOMOTOPY_MIN_STEP = 1.0 / 64.0  # a shorter share: given up
HOMOTOPY_MAX_SOLVES = 16  # solves at most (converged and failed)

Result = TypeVar("Result")
Guess = TypeVar("Guess")
# (state, warm start) -> (converged, the solution as the next warm start, the solve's result)
Solve = Callable[[np.ndarray, Guess], tuple[bool, Guess, Result]]


def homotopy(
    solve: Solve[Guess, Result], x_from: np.ndarray, x_to: np.ndarray, guess: Guess
) -> tuple[Result | None, int]:
    """Solve from x_to by continuation from x_from, where `guess` is (nearly) the solution
    (module docstring) -> (the result of the converged solve from x_to, or None; the number
    of solves)."""
    s, step, solves = 0.0, HOMOTOPY_FIRST_STEP, 0
    while solves < HOMOTOPY_MAX_SOLVES and step >= HOMOTOPY_MIN_STEP:
        s_try = min(1.0, s + step)
        ok, solved, result = solve(x_from + s_try * (x_to - x_from), guess)
        solves += 1
        if ok and s_try == 1.0:
            return result, solves
        if ok:
            s, guess, step = s_try, solved, 2.0 * step
        else:
            step *= 0.5
    return None, solves
