"""Argument types of the `ascent` command line: a bad value is argparse's one-line usage
error (exit 2) naming the option, never a traceback."""

import argparse
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T", int, float)


def _checked(
    parse: Callable[[str], T], what: str, ok: Callable[[T], bool], rule: str
) -> Callable[[str], T]:
    def check(text: str) -> T:
        try:
            v = parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {v}")
        return v

    return check


positive_int = _checked(int, "an integer", lambda v: v >= 1, "at least 1")
seed = _checked(int, "an integer", lambda v: 0 <= v < 2**63, "a non-negative integer < 2**63")
sigma_scale = _checked(float, "a number", lambda v: 0.0 < v <= 5.0, "in (0, 5]")
