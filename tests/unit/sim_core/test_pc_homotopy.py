"""The inner loops' continuation in the initial state (`sim_core.methods.pc.homotopy`)."""

import numpy as np

from sim_core.methods.pc.homotopy import HOMOTOPY_FIRST_STEP, HOMOTOPY_MAX_SOLVES, homotopy

REACH = 0.3  # the toy solve converges from a warm start at most this far from its state


def _toy(calls: list[float]):
    """A solve whose solution is its state, converging only from a warm start within REACH."""

    def solve(x: np.ndarray, guess: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray]:
        calls.append(float(x[0]))
        ok = bool(np.max(np.abs(x - guess)) <= REACH)
        return ok, x, x

    return solve


def test_homotopy_halves_the_step_after_a_failure_and_reaches_the_end():
    calls: list[float] = []
    result, solves = homotopy(_toy(calls), np.zeros(2), np.ones(2), np.zeros(2))
    assert result is not None and np.allclose(result, 1.0)
    assert calls[0] == HOMOTOPY_FIRST_STEP
    # 0.25 ok, 0.75 too far, 0.5 ok, 1 too far, 0.75 ok, 1 ok
    assert calls == [0.25, 0.75, 0.5, 1.0, 0.75, 1.0] and solves == len(calls)


def test_homotopy_gives_up():
    calls: list[float] = []
    result, solves = homotopy(_toy(calls), np.zeros(1), np.ones(1), np.full(1, 5.0))
    assert result is None and solves == len(calls) <= HOMOTOPY_MAX_SOLVES
