"""Fault injection for the reliability tests: inert unless its environment variables are set.

* `ASCENT_FAULT=<step>` makes the worker's main process exit abruptly (`os._exit(1)`) at one
  step of saving a result: `after_solve`, `after_mcap`, `before_commit`, `after_commit`;
  `ASCENT_FAULT_AFTER=N` (default 1) at the N-th time that step is reached; and of
  preparing a campaign (worker.prepare): `before_cases_commit`, `after_cases_chunk`.
* `ASCENT_ENABLE_FAULT_METHODS=1` has the method registry (`worker.methods`, through its
  `register` door) register the poison methods of `fault_methods` in every process that
  imports it: `fault_raise` (RuntimeError), `fault_segfault` (a read of address 0),
  `fault_memory` (allocates past an address-space limit set in the child -> MemoryError),
  `fault_hang` (sleeps forever), `fault_slow` (sleeps `ASCENT_FAULT_SLEEP_S`, default 3 s,
  then flies open loop) and `fault_partial_result` (a pool child that dies halfway through
  sending its result: it writes the header of a message on the pool's result pipe, then
  exits). They take the method contract's arguments and ignore them (`fault_slow` passes
  them on).
"""

import os
import time
from collections.abc import Callable

from sim_core.sim.case import Case
from sim_core.sim.results import FlightResult

FAULT_METHODS_ENV = "ASCENT_ENABLE_FAULT_METHODS"
FAULT_METHODS = (  # the names of `fault_methods`
    "fault_raise",
    "fault_segfault",
    "fault_memory",
    "fault_hang",
    "fault_slow",
    "fault_partial_result",
)
FAULT_STEPS = ("after_solve", "after_mcap", "before_commit", "after_commit")
_hits: dict[str, int] = {}


def fault_point(step: str) -> None:
    """Exit the process here if `ASCENT_FAULT` names this step (at its N-th hit)."""
    if os.environ.get("ASCENT_FAULT") != step:
        return
    _hits[step] = _hits.get(step, 0) + 1
    if _hits[step] >= int(os.environ.get("ASCENT_FAULT_AFTER", "1")):
        os._exit(1)


Fly = Callable[..., FlightResult]  # worker.methods.Fly (this module is imported by it)


def fault_raise(case: Case, *_: object) -> FlightResult:
    """Raises RuntimeError (a method's bug: retried, then failed with the message)."""
    raise RuntimeError("injected fault: fault_raise")


def fault_segfault(case: Case, *_: object) -> FlightResult:
    """Reads address 0: the pool child dies of SIGSEGV."""
    import ctypes

    ctypes.string_at(0)  # SIGSEGV
    raise AssertionError("unreachable")


def fault_memory(case: Case, *_: object) -> FlightResult:
    """Allocates past a 2 GB address-space limit: MemoryError."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (2 * 1024**3, hard))
    hog: list[bytearray] = []
    try:
        while True:
            hog.append(bytearray(256 * 1024**2))
    finally:
        hog.clear()
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def fault_hang(case: Case, *_: object) -> FlightResult:
    """Sleeps forever (a timeout)."""
    while True:
        time.sleep(3600)


def fault_partial_result(case: Case, *_: object) -> FlightResult:
    """Dies halfway through sending its result (in a process pool child only)."""
    import struct
    import sys
    from types import FrameType

    frame: FrameType | None = sys._getframe()
    while frame is not None and frame.f_code.co_name != "_process_worker":
        frame = frame.f_back
    if frame is None:
        raise RuntimeError("fault_partial_result runs only in a process pool child")
    results = frame.f_locals["result_queue"]  # concurrent.futures.process: the result pipe
    os.write(results._writer.fileno(), struct.pack("!i", 1 << 20))  # a 1 MB message, begun
    os._exit(1)


def fault_methods(openloop: Fly) -> dict[str, Fly]:
    """The poison methods by name (FAULT_METHODS); `fault_slow` flies `openloop` after its
    sleep."""

    def fault_slow(case: Case, *args: object) -> FlightResult:
        """Sleeps ASCENT_FAULT_SLEEP_S (default 3 s), then flies open loop."""
        time.sleep(float(os.environ.get("ASCENT_FAULT_SLEEP_S", "3")))
        return openloop(case, *args)

    poison = (
        fault_raise,
        fault_segfault,
        fault_memory,
        fault_hang,
        fault_slow,
        fault_partial_result,
    )
    return {f.__name__: f for f in poison}
