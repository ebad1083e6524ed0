"""Fourth-order Runge-Kutta step (thesis eqs. 4.3-4.4), for any right-hand side."""

from collections.abc import Callable
from typing import Any


def rk4_step(f: Callable[[Any], Any], x: Any, dt: Any) -> Any:
    """x(t + dt) from x(t) for the autonomous x_dot = f(x) (time is a state here)."""
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
