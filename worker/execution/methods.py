"""The methods a campaign can fly, in one registry: `METHODS[name]` is a `Method`.

Two contract levels:

* a method: `fly(case, settings, aero=None) -> FlightResult` (MECO summary, histories, method
  details) or raises `RunFailed` with a reason (and the details the failed run keeps, e.g. a
  hand-over's `sim_core.sim.results.HANDOVER_KEY`). `settings` is an instance of the method's
  `settings_model`: `MethodSettings` (the shared integration and solver settings; the built-in
  methods' options are fields of it: `nn_model_path`, `peg_delay_dynamic_pressure_psf`) or a
  subclass of it adding the method's own fields. A campaign's `settings` are the shared
  values, its `method_settings[name]` that method's own values over them
  (`run_settings_json`). `aero` is the vehicle's aero tables (None: the shipped stand-in;
  campaigns fly the stand-in, `ascent fly --aero` others). A method whose record has
  `seeded=True` is also given `seed=` (`method_seed`: a numpy SeedSequence from the
  campaign's seed, the case index and the method's name), the same whichever worker flies it;
* a guidance law (`Method.from_law`): `make_law(settings, seed) -> law`, then
  `law(state, time_s) -> Command` every guidance cycle; the closed-loop driver
  (`sim_core.sim.closed_loop.fly_guidance_law`) owns the events, MECO and the history.

A method enters the registry through `register(Method(...))` and no other way; the CLI
(`ascent fly --method`, `campaign run --methods`), campaign definitions (validation), the API
(validation, `GET /api/v1/methods` with each method's settings schema), the dashboard's method
list and `ascent build` (each method's `build`) read `METHODS`. The eight methods below are
registered at import, then the plug-ins' (`worker.execution.plugins`: the modules of
ASCENT_PLUGINS and the `ascent.methods` entry points, which call `register` with records made
by `described`, `Method.from_law` or `Method`).
"""

import hashlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType
from typing import TYPE_CHECKING, Annotated, Any, Protocol, cast

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim_core.methods.openloop import fly_openloop
from sim_core.models import constants as C
from sim_core.models.aero import AeroTables
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import (
    GUIDANCE_INTERVAL_S,
    GuidanceFailed,
    GuidanceLaw,
    fly_guidance_law,
)
from sim_core.sim.results import FlightResult
from worker.execution.plugins import load_plugins

if TYPE_CHECKING:
    from sim_core.methods.optimize import Optimum

OPTIMUM = "optimize"  # the method whose runs are each case's optimum (paired comparisons)


class MethodSettings(BaseModel):
    """Integration and solver settings shared by a campaign's methods (units in names); a
    method's own settings model subclasses it (`Method.settings_model`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    step_s: float = Field(1.0, ge=0.05, le=10.0, description="RK4 step of flown trajectories")
    optimize_step_s: float = Field(10.0, ge=1.0, le=20.0, description="RK4 step in the NLP")
    alpha_table_deg: tuple[Annotated[float, Field(ge=-90.0, le=90.0)], ...] | None = Field(
        None,
        min_length=len(C.ALPHA_NODES_VR_FPS),
        max_length=len(C.ALPHA_NODES_VR_FPS),
        description="open-loop alpha table; default: the nominal optimum's",
    )
    meco_velocity_fps: float | None = Field(
        None,
        gt=0.0,
        le=60000.0,  # above the escape speed at any altitude of the Earth's
        description="open-loop MECO inertial speed [ft/s]; default: the nominal optimum's",
    )
    nn_model_path: str | None = Field(
        None,
        description="nn / nn-thesis model: a shipped model's name (default, thesis-1sigma, "
        "centaur-gto, simple-vacuum) or a file of `ascent nn train`; default: the shipped model "
        "trained on the definition flown (the thesis': default)",
    )
    peg_delay_dynamic_pressure_psf: float = Field(
        25.0,
        gt=0.0,
        le=1000.0,
        description="peg-delayed: the alpha table is flown until the dynamic pressure falls "
        "below this, then PEG",
    )


class RunFailed(Exception):
    """A method could not produce a valid flight for this case; `reason` says why, `details`
    (JSON-able) what the failed run's details keep (e.g. `sim_core.sim.results.HANDOVER_KEY`)."""

    def __init__(self, reason: str, details: dict[str, Any] | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.details = dict(details or {})

    def __reduce__(self) -> tuple[Any, ...]:  # pickled whole to the worker's main process
        return (type(self), (self.reason, self.details))


class Fly(Protocol):
    """The method contract (module docstring)."""

    def __call__(
        self, case: Case, settings: MethodSettings, aero: AeroTables | None = None, /
    ) -> FlightResult: ...


class SeededFly(Protocol):
    """The method contract of a `seeded` method: also its run's seed (`method_seed`)."""

    def __call__(
        self,
        case: Case,
        settings: MethodSettings,
        aero: AeroTables | None = None,
        /,
        *,
        seed: np.random.SeedSequence,
    ) -> FlightResult: ...


class MakeLaw(Protocol):
    """The guidance-law contract (module docstring): a fresh law for one flight."""

    def __call__(self, settings: Any, seed: np.random.SeedSequence, /) -> GuidanceLaw: ...


Notes = Callable[[FlightResult], dict[str, object]]


def no_notes(result: FlightResult) -> dict[str, object]:
    return {}


def method_seed(campaign_seed: int, case_index: int, method: str) -> np.random.SeedSequence:
    """The seed of `method` on case `case_index` of a campaign seeded `campaign_seed`:
    SeedSequence(campaign_seed, spawn_key=(case_index, the first 8 bytes of sha256(method) as
    an integer)); independent of the worker, its kind and the order runs are flown in."""
    name_key = int.from_bytes(hashlib.sha256(method.encode()).digest()[:8], "big")
    return np.random.SeedSequence(campaign_seed, spawn_key=(case_index, name_key))


@dataclass(frozen=True)
class Method:
    """One method a campaign can fly, and what each front end needs to know of it."""

    name: str
    fly: Fly | SeededFly  # SeededFly if `seeded`
    description: str  # one line: the dashboard's method list, GET /api/v1/methods
    paired: bool = (
        True  # its runs are compared with OPTIMUM's on the same case (worker.analysis.stats)
    )
    build: Callable[[], None] | None = None  # constructs what it compiles (`ascent build`)
    notes: Notes = no_notes  # what `ascent fly` prints after the MECO summary
    start_note: str = ""  # what `ascent fly` says on stderr before a flight that may compile
    settings_model: type[MethodSettings] = MethodSettings  # the settings `fly` is given
    seeded: bool = False  # `fly` takes `seed=` (a SeedSequence, `method_seed`)

    def __post_init__(self) -> None:
        if not issubclass(self.settings_model, MethodSettings):
            raise TypeError(f"method {self.name!r}: settings_model must subclass MethodSettings")

    def own_settings_schema(self) -> dict[str, Any]:
        """The JSON schema of the settings this method adds to MethodSettings (its
        `method_settings` entry; GET /api/v1/methods, the dashboard)."""
        schema = self.settings_model.model_json_schema()
        shared = MethodSettings.model_fields
        props = {k: v for k, v in schema.get("properties", {}).items() if k not in shared}
        return {"type": "object", "properties": props, "additionalProperties": False} | (
            {"$defs": schema["$defs"]} if "$defs" in schema else {}
        )

    def run(
        self,
        case: Case,
        settings: MethodSettings | Mapping[str, Any] | None = None,
        aero: AeroTables | None = None,
        seed: np.random.SeedSequence | None = None,
    ) -> FlightResult:
        """Fly this method: `settings` (its model, or JSON values validated by it; None: the
        defaults), `seed` (None: `method_seed(0, 0, name)`) given if `seeded`."""
        s = (
            settings
            if isinstance(settings, self.settings_model)
            else self.settings_model.model_validate(
                settings.model_dump() if isinstance(settings, MethodSettings) else settings or {}
            )
        )
        aero = case.aero_tables() if aero is None else aero
        if not self.seeded:
            return cast(Fly, self.fly)(case, s, aero)
        return cast(SeededFly, self.fly)(
            case, s, aero, seed=method_seed(0, 0, self.name) if seed is None else seed
        )

    @classmethod
    def from_law(
        cls,
        name: str,
        make_law: MakeLaw,
        settings_model: type[MethodSettings] = MethodSettings,
        guidance_interval_s: float = GUIDANCE_INTERVAL_S,
        **record: Any,
    ) -> "Method":
        """The record of the guidance law `make_law` makes (module docstring) under `name`,
        flown by the closed-loop driver every `guidance_interval_s` [s], described by
        `make_law`'s docstring's first line unless `description=` is given; a law that ends
        its flight other than at MECO fails its run (RunFailed)."""

        def fly(
            case: Case,
            settings: MethodSettings,
            aero: AeroTables | None = None,
            *,
            seed: np.random.SeedSequence,
        ) -> FlightResult:
            law = make_law(settings, seed)
            try:
                return fly_guidance_law(case, law, name, settings.step_s, aero, guidance_interval_s)
            except GuidanceFailed as exc:
                raise RunFailed(f"{name}: {exc.reason}", exc.details) from exc

        record.setdefault("description", _first_line(make_law.__doc__))
        record.setdefault("build", _build_closed_loop)
        return cls(name, fly, settings_model=settings_model, seeded=True, **record)


def _first_line(doc: str | None) -> str:
    return next(iter((doc or "").strip().splitlines()), "")


_REGISTRY: dict[str, Method] = {}
METHODS: Mapping[str, Method] = MappingProxyType(_REGISTRY)  # read-only: `register` adds


def register(method: Method) -> Method:
    """Add `method` to the registry; registering the same record again is a no-op, another
    method under a taken name a ValueError."""
    known = _REGISTRY.setdefault(method.name, method)
    if known is not method:
        raise ValueError(f"method {method.name!r} is registered already")
    return method


def known_methods() -> str:
    """The registered names, sorted, for an error message: 'nn, openloop, ...'."""
    return ", ".join(sorted(METHODS))


def paired(method: str) -> bool:
    """Are `method`'s runs compared with OPTIMUM's on the same case (worker.analysis.stats)? A name
    not registered here (a stored campaign's test method) is."""
    known = METHODS.get(method)
    return known.paired if known is not None else True


def run_method(
    method: str,
    case: Case,
    settings: MethodSettings | Mapping[str, Any] | None = None,
    seed: np.random.SeedSequence | None = None,
) -> FlightResult:
    """Fly `method` on `case` (`Method.run`); KeyError for an unknown method, RunFailed when it
    fails."""
    return METHODS[method].run(case, settings, seed=seed)


# --- the methods ----------------------------------------------------------------------------------
def run_openloop(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """The alpha table flown open loop (default: `openloop_controls`)."""
    if s.alpha_table_deg is None or s.meco_velocity_fps is None:
        try:
            nom_table, nom_v = openloop_controls(case, s, aero)
        except ValueError as exc:
            raise RunFailed(str(exc)) from exc
        table = s.alpha_table_deg or nom_table
        v_meco = s.meco_velocity_fps or nom_v
    else:
        table, v_meco = s.alpha_table_deg, s.meco_velocity_fps
    return fly_openloop(case, table, v_meco, s.step_s, aero)


def openloop_controls(
    case: Case, s: MethodSettings, aero: AeroTables | None = None
) -> tuple[tuple[float, ...], float]:
    """The alpha table [deg] and MECO speed [ft/s] open loop flies by default (a campaign
    stores them once: `worker.execution.prepare.resolve_settings`). The thesis': its nominal
    optimum, the NLP's at its 10 s step (flown at 1 s it misses the box by the steps'
    difference, as the thesis' open loop does). A definition's: the optimum of its nominal case
    as `optimize` flies it, refined at `step_s` into the box (`optimize_case`). ValueError if
    that nominal case does not optimize."""
    from sim_core.definition.loading import digest
    from sim_core.methods.optimize import nominal_optimum, optimize_case

    if case.definition is None:
        nom = nominal_optimum(aero, case=case).controls
        return nom.alpha_table_deg, nom.meco_velocity_fps
    key = (digest(case.definition), aero.digest if aero else "", s.optimize_step_s, s.step_s)
    if key not in _OPENLOOP_CONTROLS:
        nominal = Case.nominal(case.definition)
        opt = optimize_case(nominal, aero, dt_s=s.optimize_step_s, check_step_s=s.step_s)
        if not opt.converged:
            raise ValueError(f"openloop: the nominal case does not optimize ({opt.reason})")
        c = opt.controls
        _OPENLOOP_CONTROLS[key] = (tuple(c.alpha_table_deg), float(c.meco_velocity_fps))
    return _OPENLOOP_CONTROLS[key]


# (definition digest, aero digest, NLP step, flown step) -> a definition's open-loop controls
_OPENLOOP_CONTROLS: dict[tuple[str, str, float, float], tuple[tuple[float, ...], float]] = {}


def fly_optimum(
    case: Case, s: MethodSettings, aero: AeroTables | None = None
) -> "tuple[FlightResult, Optimum]":
    """The flight of the case's optimum (`run_optimize`) and the `optimize_case` outcome it
    came from (what `ascent fly --free-control` starts from); RunFailed if not converged."""
    from sim_core.methods.optimize import optimize_case

    t0 = time.perf_counter()
    opt = optimize_case(case, aero, dt_s=s.optimize_step_s, check_step_s=s.step_s)
    if not opt.converged or opt.flight is None:
        raise RunFailed(f"optimization: {opt.reason}")
    details = dict(opt.flight.details) | {
        "iterations": opt.iterations,
        "attempts": [f"{a.strategy}: {a.status} ({a.iterations} it)" for a in opt.attempts],
        "predicted_weight_lb": opt.predicted_weight_lb,
        "suspect_non_optimal": opt.suspect_non_optimal,
        "injected_weight_at_optimize_step_lb": opt.injected_weight_step_lb,
    }
    flight = opt.flight.model_copy(
        update={"wall_time_s": time.perf_counter() - t0, "details": details}
    )
    return flight, opt


def run_optimize(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """The case's own optimum (thesis 4.1); RunFailed if it does not converge."""
    return fly_optimum(case, s, aero)[0]


def run_pc(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """Predictor-corrector guidance (thesis 4.2); RunFailed if the guidance fails."""
    from sim_core.methods.pc import GuidanceFailed, fly_pc

    try:
        return fly_pc(case, s.step_s, aero)
    except GuidanceFailed as exc:
        raise RunFailed(f"predictor-corrector: {exc.reason}") from exc


def run_pc_optimal(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """Predictor-corrector whose inner loop maximizes injected weight; RunFailed on failure."""
    from sim_core.methods.pc import GuidanceFailed
    from sim_core.methods.pc_optimal import fly_pc_optimal

    try:
        return fly_pc_optimal(case, s.step_s, aero)
    except GuidanceFailed as exc:
        raise RunFailed(f"predictor-corrector (optimal): {exc.reason}") from exc


@cache
def _thesis_digest() -> str:
    """The digest of the thesis definition (what a case without a definition flies)."""
    from sim_core.definition import load

    return load("thesis-tsto").digest


def _nn(case: Case, s: MethodSettings, aero: AeroTables | None, thesis: bool) -> FlightResult:
    from sim_core.definition.loading import digest
    from sim_core.methods.nn.guidance import (
        THESIS,
        GuidanceFailed,
        NNOptions,
        cached_model,
        fly_nn,
        model_path,
    )
    from sim_core.methods.nn.model import ModelError, check_definition

    flown = _thesis_digest() if case.definition is None else digest(case.definition)
    try:
        path = str(model_path(s.nn_model_path, flown))
        model = cached_model(path)
        check_definition(model, flown, path)
    except ModelError as exc:
        raise RunFailed(f"nn model: {exc}") from exc
    name = "nn-thesis" if thesis else "nn"
    try:
        r = fly_nn(case, model, s.step_s, aero, THESIS if thesis else NNOptions(), name)
    except GuidanceFailed as exc:
        raise RunFailed(f"neural network: {exc.reason}", exc.details) from exc
    provenance = {"nn_model_path": path, "nn_model_sha256": model.content_sha256}
    return r.model_copy(update={"details": dict(r.details) | provenance})


def run_nn(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """Neural-network guidance with our re-target and domain guard (sim_core.methods.nn)."""
    return _nn(case, s, aero, thesis=False)


def run_nn_thesis(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """Neural-network guidance as in the thesis (4.3): networks and feasibility bound only."""
    return _nn(case, s, aero, thesis=True)


def _peg(case: Case, s: MethodSettings, aero: AeroTables | None, delayed: bool) -> FlightResult:
    from sim_core.methods.peg.guidance import GuidanceFailed, PegOptions, fly_peg

    options = PegOptions(
        delayed=delayed, delay_dynamic_pressure_psf=s.peg_delay_dynamic_pressure_psf
    )
    try:
        return fly_peg(case, s.step_s, aero, options)
    except GuidanceFailed as exc:
        raise RunFailed(f"PEG: {exc.reason}") from exc


def run_peg(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """Powered Explicit Guidance from staging, the body along the thrust (sim_core.methods.peg)."""
    return _peg(case, s, aero, delayed=False)


def run_peg_delayed(case: Case, s: MethodSettings, aero: AeroTables | None = None) -> FlightResult:
    """The nominal alpha table until q < peg_delay_dynamic_pressure_psf, then PEG."""
    return _peg(case, s, aero, delayed=True)


# --- what each method compiles (`ascent build`, worker.execution.build)
# ----------------------------------
def _build_table() -> None:
    from sim_core.methods import table_nlp
    from sim_core.sim import flight

    m = flight.table_model()
    _ = m.chunk, m.meco_c, m.outputs
    table_nlp.problem()  # the nominal optimum's NLP (the open-loop default table)


def _build_optimize() -> None:
    from sim_core.methods import table_nlp

    _build_table()
    _ = table_nlp.problem().targeter


def _build_closed_loop() -> None:
    from sim_core.sim import flight

    m = flight.pitch_model()
    _ = m.chunk, m.meco_c, m.outputs, m.step_c


def _build_pc() -> None:
    from sim_core.methods import pc

    _build_closed_loop()
    pc.inner_loop()


def _build_pc_optimal() -> None:
    from sim_core.methods import pc_optimal

    _build_pc()
    pc_optimal.optimal_inner_loop()


def _build_nn() -> None:
    from sim_core.methods.nn import guidance as nn_guidance

    _build_pc()
    nn_guidance.features_function()


def _build_peg() -> None:
    from sim_core.methods.peg import cycle as peg_cycle

    _build_pc()
    peg_cycle.iterate_function()
    peg_cycle.navigation_function()


# --- what `ascent fly` reports beyond the MECO summary, from a flight's details -----------------
def _guidance(r: FlightResult) -> list[dict[str, Any]]:
    g = r.details.get("guidance", [])
    return g if isinstance(g, list) else []


def _phases(r: FlightResult) -> dict[str, object]:
    """The number of guidance intervals of a flight and how many of each phase."""
    phases = [e.get("phase") for e in _guidance(r)]
    return {
        "guidance_intervals": len(phases),
        "phases": {p: phases.count(p) for p in dict.fromkeys(phases)},
    }


def _optimize_notes(r: FlightResult) -> dict[str, object]:
    d: dict[str, Any] = dict(r.details)  # as run_optimize stores them
    return {
        "converged": True,  # a flight of `optimize` is its converged optimum (else RunFailed)
        "status": "converged",
        "alpha_table_deg": [round(a, 3) for a in d["alpha_table_deg"]],
        "meco_velocity_fps": round(d["meco_velocity_command_fps"], 3),
        "iterations": d["iterations"],
        "solve_time_s": round(r.wall_time_s, 3),
        "attempts": d["attempts"],
        "predicted_weight_lb": round(d["predicted_weight_lb"], 1),
        "suspect_non_optimal": d["suspect_non_optimal"],
    }


def _pc_notes(r: FlightResult) -> dict[str, object]:
    g = _guidance(r)
    recoveries = sum(len(e.get("recoveries", [])) for e in g)
    return {"guidance_intervals": len(g), "recoveries": recoveries}


def _nn_notes(r: FlightResult) -> dict[str, object]:
    return _phases(r) | {"model_sha256": r.details["nn_model_sha256"]}


def _peg_notes(r: FlightResult) -> dict[str, object]:
    return _phases(r) | {"held_cycles": sum(1 for e in _guidance(r) if e.get("note"))}


def described(name: str, fly: Fly, **record: Any) -> Method:
    """The record of `fly` under `name`, described by its docstring's first line."""
    return Method(name, fly, _first_line(fly.__doc__), **record)


_COMPILING = (
    "(the {}'s compiled code is built here if `ascent build` has not cached it: minutes, once)..."
)
_GUIDED = "flying with guidance " + _COMPILING.format("inner loop")
for _method in (
    described("openloop", run_openloop, build=_build_table),
    described(
        OPTIMUM,
        run_optimize,
        paired=False,
        build=_build_optimize,
        notes=_optimize_notes,
        start_note="optimizing " + _COMPILING.format("NLP"),
    ),
    described("pc", run_pc, build=_build_pc, notes=_pc_notes, start_note=_GUIDED),
    described(
        "pc-optimal", run_pc_optimal, build=_build_pc_optimal, notes=_pc_notes, start_note=_GUIDED
    ),
    described("nn", run_nn, build=_build_nn, notes=_nn_notes),
    described("nn-thesis", run_nn_thesis, build=_build_nn, notes=_nn_notes),
    described("peg", run_peg, build=_build_peg, notes=_peg_notes),
    described("peg-delayed", run_peg_delayed, build=_build_peg, notes=_peg_notes),
):
    register(_method)


load_plugins()  # after the built-in methods: a plug-in may build on them (run_openloop)
