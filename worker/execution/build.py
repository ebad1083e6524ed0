"""Build every compiled library the registered methods need, ahead of any request.

`build_all(progress, jobs)` first probes, in this process, which libraries the methods ask for
(each registered method's `build` constructs what the method compiles, with compiling
switched off: present libraries load, missing ones are kept with their functions), then
compiles the missing ones from those functions, `jobs` compilers at a time (no process and
no graph per library: the probe built them once). Run by `ascent build` (and so by `make run`
/ `make test`) and by a worker at start; with everything cached it costs one probe (about a
second).
"""

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    wait,
)
from dataclasses import dataclass
from multiprocessing import get_context

from sim_core.compiled import codegen
from sim_core.methods.table_limits import box_of
from sim_core.sim.case import Case
from worker.execution.methods import METHODS


def triggers() -> dict[str, Callable[[], None]]:
    """Method name -> its `build` (worker.execution.methods: constructs what it compiles), for every
    registered method that compiles code of its own."""
    return {name: m.build for name, m in METHODS.items() if m.build is not None}


def _build_constant_aero() -> None:
    """What open loop and optimize compile for constant-aero vehicles (`aero.unit_tables`:
    one structure for all of them): the flight model and the optimization NLP."""
    from sim_core.methods import table_nlp
    from sim_core.models.aero import unit_tables
    from sim_core.sim import flight

    m = flight.table_model(unit_tables())
    _ = m.chunk, m.meco_c, m.outputs
    for round_form in (False, True):
        _ = table_nlp.problem(unit_tables(), table_nlp.DEFAULT_STEP_S, round_form).targeter


def _build_constant_aero_guided() -> None:
    """What the closed-loop methods compile for constant-aero vehicles: the pitch-steered
    flight model (PEG's and the NN's own functions take no aero)."""
    from sim_core.models.aero import unit_tables
    from sim_core.sim import flight

    m = flight.pitch_model(unit_tables())
    _ = m.chunk, m.meco_c, m.outputs, m.step_c


def _build_constant_aero_pc() -> None:
    """What pc and pc-optimal (and the NN's re-target and hand-over) compile for
    constant-aero vehicles: their inner loops in both target forms (`pc.aim.Aim.round_form`;
    the aim's numbers are run-time inputs, so the thesis' stands in for any)."""
    from dataclasses import replace

    from sim_core.methods import pc, pc_optimal
    from sim_core.methods.pc.aim import aim_of
    from sim_core.models.aero import unit_tables

    _build_constant_aero_guided()
    aero = unit_tables()
    for round_form in (False, True):
        aim = replace(aim_of(Case()), round_form=round_form)
        pc.inner_loop(aero, aim)
        pc_optimal.optimal_inner_loop(aero, aim)


CONSTANT_AERO_LIBRARIES = ("chunk_table", "meco_table", "outputs_table")
"""The alpha-table flight model's libraries `_build_constant_aero` compiles (keyed by the
digest; the NLP's are `table_nlp.LIBRARIES`)."""


def missing_constant_aero(nlp_forms: Sequence[bool] = (False, True)) -> dict[str, str]:
    """The constant-aero libraries of open loop and optimize not cached (library -> trigger):
    the flight model's and the NLP's of `nlp_forms` (`table_nlp.TableProblem.round_form`),
    found without constructing the model or the NLP."""
    from sim_core.methods import table_nlp
    from sim_core.models.aero import unit_tables

    digest = unit_tables().digest
    keys = [(name, digest) for name in CONSTANT_AERO_LIBRARIES]
    for round_form in nlp_forms:
        nlp_key = table_nlp.library_key(digest, table_nlp.DEFAULT_STEP_S, round_form)
        keys += [(name, nlp_key) for name in table_nlp.LIBRARIES]
    return {
        name: "constant-aero" for name, key in keys if not codegen.library_path(name, key).exists()
    }


PC_METHODS = ("pc", "pc-optimal", "nn")  # the methods that fly pc's inner loops
# the methods that solve the definition's nominal optimum (optimize's NLP): their first
# guesses come from it (`pc.aim`, peg-delayed's alpha table)
NLP_METHODS = ("optimize", *PC_METHODS, "peg-delayed")


def missing_for(case: Case, methods: Sequence[str] = ("optimize",)) -> dict[str, str]:
    """What a case flies on with `methods` beyond `ascent build`'s libraries and is not cached
    (library -> trigger): for a constant-aero vehicle open loop's flight model, optimize's NLP
    of its box's form (`NLP_METHODS`), the closed-loop methods' flight model and pc's inner
    loops (`PC_METHODS`); nothing for table aero."""
    if case.aero_tables() is None:
        return {}
    nlp = (box_of(case).round,) if set(methods) & set(NLP_METHODS) else ()
    todo = missing_constant_aero(nlp)
    closed = [m for m in methods if m not in ("openloop", "optimize")]
    if closed:
        trigger = "constant-aero-pc" if set(closed) & set(PC_METHODS) else "constant-aero-guided"
        todo |= probe((trigger,))
    return todo


OPTIONAL: dict[str, Callable[[], None]] = {
    "constant-aero": _build_constant_aero,
    "constant-aero-guided": _build_constant_aero_guided,
    "constant-aero-pc": _build_constant_aero_pc,
}
"""Builds made only when asked (`ascent build --constant-aero`, or the first flight of a
vehicle that needs one): most installs never fly them, and each costs minutes."""


@dataclass(frozen=True)
class Built:
    """One library's outcome: 'built' or 'failed', and the wall time [s] of its process."""

    name: str
    status: str
    wall_time_s: float


Progress = Callable[[int, int, Built], None]  # (done, total, the library just finished)


def probe(names: Sequence[str] | None = None) -> dict[str, str]:
    """Library -> trigger (method, or OPTIONAL build) of every library the triggers `names`
    (default: every method's) need that is not cached."""
    chosen = triggers() if names is None else {n: _all_triggers()[n] for n in names}
    previous = os.environ.get(codegen.ONLY_ENV)
    loaded = dict(codegen.STATUS)  # what this process loaded before: given back after
    os.environ[codegen.ONLY_ENV] = ""  # compile nothing here
    missing: dict[str, str] = {}
    try:
        for method, trigger in chosen.items():
            codegen.STATUS.clear()
            trigger()
            for name, status in codegen.STATUS.items():
                if status != "cached":
                    missing.setdefault(name, method)
    finally:
        codegen.STATUS.clear()
        codegen.STATUS.update(loaded)
        if previous is None:
            del os.environ[codegen.ONLY_ENV]
        else:
            os.environ[codegen.ONLY_ENV] = previous
    return missing


def build_one(name: str, method: str) -> Built:
    """In a fresh process: compile library `name` alone by running its method's trigger."""
    t0 = time.perf_counter()
    os.environ[codegen.ONLY_ENV] = name
    try:
        _all_triggers()[method]()
        status = codegen.STATUS.get(name, "failed")
    except Exception:  # noqa: BLE001 (reported as a failed library; runs fall back to the VM)
        status = "failed"
    return Built(
        name, "built" if status in ("built", "cached") else "failed", time.perf_counter() - t0
    )


def _all_triggers() -> dict[str, Callable[[], None]]:
    return triggers() | OPTIONAL


def build_all(
    progress: Progress | None = None, jobs: int = 2, names: Sequence[str] | None = None
) -> list[Built]:
    """Build every missing library of the triggers `names` (default: every method's; OPTIONAL
    ones by name) in `jobs` parallel processes; `progress` is called after each one. Returns
    the outcomes (empty when everything was cached)."""
    if codegen.compiler() is None:
        return []
    return build_libraries(probe(names), progress, jobs)


def build_order(names: Sequence[str] | dict[str, str]) -> list[str]:
    """The libraries in the order they are built: the longest first (the NLP Hessians, then
    the Jacobians, then the rest), so that a parallel build ends soonest."""
    return sorted(names, key=lambda n: (not n.endswith("_hess_l"), not n.endswith("_jac_g")))


def build_libraries(
    todo: dict[str, str], progress: Progress | None = None, jobs: int = 2
) -> list[Built]:
    """Build the libraries `todo` (library -> its trigger), `jobs` at a time. Those a probe
    of this process constructed (`codegen.SKIPPED`: `build_all`'s) are compiled here, one
    thread each generating its C and waiting on its compiler; the others (a process that
    flies after building calls this with `missing_constant_aero()`, which constructs
    nothing) each in a fresh process running its trigger (`build_one`)."""
    if not todo:
        return []
    order = build_order(todo)
    here = [n for n in order if n in codegen.SKIPPED]
    elsewhere = [n for n in order if n not in codegen.SKIPPED]
    done: list[Built] = []
    if here:
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as threads:
            _collect({threads.submit(_build_here, n) for n in here}, done, len(todo), progress)
    if elsewhere:
        pool = ProcessPoolExecutor(
            max_workers=max(1, jobs), mp_context=get_context("spawn"), max_tasks_per_child=1
        )
        with pool:
            futures = {pool.submit(build_one, n, todo[n]) for n in elsewhere}
            _collect(futures, done, len(todo), progress)
    return done


def _build_here(name: str) -> Built:
    t0 = time.perf_counter()
    try:
        built = codegen.build_skipped(name)
    except Exception:  # noqa: BLE001 (reported as a failed library; runs fall back to the VM)
        built = False
    return Built(name, "built" if built else "failed", time.perf_counter() - t0)


def _collect(
    pending: "set[Future[Built]]", done: list[Built], total: int, progress: Progress | None
) -> None:
    """Wait for `pending`, appending each outcome to `done` and reporting it as it ends."""
    while pending:
        finished, pending = wait(pending, return_when=FIRST_COMPLETED)
        for fut in finished:
            done.append(fut.result())
            if progress:
                progress(len(done), total, done[-1])


def progress_line(k: int, n: int, b: Built) -> str:
    """'built 3/7 pc_predict in 12.3 s' (or 'FAILED ...')."""
    word = "built" if b.status == "built" else "FAILED to build"
    return f"{word} {k}/{n} {b.name} in {b.wall_time_s:.1f} s"
