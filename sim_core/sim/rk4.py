"""Fourth-order Runge-Kutta step (thesis eqs. 4.3-4.4), for any right-hand side."""

from collections.abc import Callable
from typing import Any

STAGE_TIMES = (0.0, 0.5, 0.5, 1.0)
"""Where in the step each RK4 stage evaluates the right-hand side (fractions of dt)."""


def rk4_step(f: Callable[[Any], Any], x: Any, dt: Any) -> Any:
    """x(t + dt) from x(t) for the autonomous x_dot = f(x) (time is a state here)."""
    return rk4_staged(lambda xx, _: f(xx), x, dt)


def rk4_staged(f: Callable[[Any, int], Any], x: Any, dt: Any) -> Any:
    """`rk4_step` for a right-hand side f(x, stage) that also depends on the stage (0..3),
    e.g. a steering law sampled at each stage's time (STAGE_TIMES)."""
    k1 = f(x, 0)
    k2 = f(x + 0.5 * dt * k1, 1)
    k3 = f(x + 0.5 * dt * k2, 2)
    k4 = f(x + dt * k3, 3)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
