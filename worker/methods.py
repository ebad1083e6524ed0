"""The methods a campaign can run on a case, behind one call: `run_method(name, case, s)`.

Each method returns a `FlightResult` (MECO summary, histories, method details) or raises
`RunFailed` with a reason; the campaign engine stores either. New guidance methods register
here (`METHODS`) and nowhere else.
"""

import time
from collections.abc import Callable
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from sim_core.methods.openloop import fly_openloop
from sim_core.models import constants as C
from sim_core.sim.case import Case
from sim_core.sim.results import FlightResult


class MethodSettings(BaseModel):
    """Integration and solver settings shared by a campaign's methods (units in names)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    step_s: float = Field(1.0, ge=0.05, le=10.0, description="RK4 step of flown trajectories")
    optimize_step_s: float = Field(10.0, ge=1.0, le=20.0, description="RK4 step in the NLP")
    alpha_table_deg: tuple[Annotated[float, Field(ge=-90.0, le=90.0)], ...] | None = Field(
        None,
        min_length=len(C.ALPHA_NODES_VR_FPS),
        max_length=len(C.ALPHA_NODES_VR_FPS),
        description="open-loop alpha table; default: the nominal optimum's",
    )
    meco_velocity_fps: float | None = Field(None, ge=20000.0, le=30000.0)
    nn_model_path: str | None = Field(
        None,
        description="nn / nn-thesis model: a shipped model's name (default, thesis-1sigma) or a "
        "file of `ascent nn train`; default: the shipped default",
    )
    peg_delay_dynamic_pressure_psf: float = Field(
        25.0,
        gt=0.0,
        le=1000.0,
        description="peg-delayed: the alpha table is flown until the dynamic pressure falls "
        "below this, then PEG",
    )


class RunFailed(Exception):
    """A method could not produce a valid flight for this case; `reason` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def run_openloop(case: Case, s: MethodSettings) -> FlightResult:
    """The alpha table flown open loop (default: the nominal optimum of `optimize`)."""
    if s.alpha_table_deg is None or s.meco_velocity_fps is None:
        from sim_core.methods.optimize import nominal_optimum

        nom = nominal_optimum().controls
        table = s.alpha_table_deg or nom.alpha_table_deg
        v_meco = s.meco_velocity_fps or nom.meco_velocity_fps
    else:
        table, v_meco = s.alpha_table_deg, s.meco_velocity_fps
    return fly_openloop(case, table, v_meco, s.step_s)


def run_optimize(case: Case, s: MethodSettings) -> FlightResult:
    """The case's own optimum (thesis 4.1); RunFailed if it does not converge."""
    from sim_core.methods.optimize import optimize_case

    t0 = time.perf_counter()
    opt = optimize_case(case, dt_s=s.optimize_step_s, check_step_s=s.step_s)
    if not opt.converged or opt.flight is None:
        raise RunFailed(f"optimization: {opt.reason}")
    details = dict(opt.flight.details) | {
        "iterations": opt.iterations,
        "attempts": [f"{a.strategy}: {a.status} ({a.iterations} it)" for a in opt.attempts],
        "predicted_weight_lb": opt.predicted_weight_lb,
        "suspect_non_optimal": opt.suspect_non_optimal,
        "injected_weight_at_optimize_step_lb": opt.injected_weight_step_lb,
    }
    return opt.flight.model_copy(
        update={"wall_time_s": time.perf_counter() - t0, "details": details}
    )


def run_pc(case: Case, s: MethodSettings) -> FlightResult:
    """Predictor-corrector guidance (thesis 4.2); RunFailed if the guidance fails."""
    from sim_core.methods.pc import GuidanceFailed, fly_pc

    try:
        return fly_pc(case, s.step_s)
    except GuidanceFailed as exc:
        raise RunFailed(f"predictor-corrector: {exc.reason}") from exc


def run_pc_optimal(case: Case, s: MethodSettings) -> FlightResult:
    """Predictor-corrector whose inner loop maximizes injected weight; RunFailed on failure."""
    from sim_core.methods.pc import GuidanceFailed
    from sim_core.methods.pc_optimal import fly_pc_optimal

    try:
        return fly_pc_optimal(case, s.step_s)
    except GuidanceFailed as exc:
        raise RunFailed(f"predictor-corrector (optimal): {exc.reason}") from exc


def _nn(case: Case, s: MethodSettings, thesis: bool) -> FlightResult:
    from sim_core.methods.nn.guidance import (
        THESIS,
        GuidanceFailed,
        NNOptions,
        cached_model,
        fly_nn,
        model_path,
    )
    from sim_core.methods.nn.model import ModelError

    path = str(model_path(s.nn_model_path))
    try:
        model = cached_model(path)
    except ModelError as exc:
        raise RunFailed(f"nn model: {exc}") from exc
    name = "nn-thesis" if thesis else "nn"
    try:
        r = fly_nn(case, model, s.step_s, None, THESIS if thesis else NNOptions(), name)
    except GuidanceFailed as exc:
        raise RunFailed(f"neural network: {exc.reason}") from exc
    provenance = {"nn_model_path": path, "nn_model_sha256": model.content_sha256}
    return r.model_copy(update={"details": dict(r.details) | provenance})


def run_nn(case: Case, s: MethodSettings) -> FlightResult:
    """Neural-network guidance with our re-target and domain guard (sim_core.methods.nn)."""
    return _nn(case, s, thesis=False)


def run_nn_thesis(case: Case, s: MethodSettings) -> FlightResult:
    """Neural-network guidance as in the thesis (4.3): networks and feasibility bound only."""
    return _nn(case, s, thesis=True)


def _peg(case: Case, s: MethodSettings, delayed: bool) -> FlightResult:
    from sim_core.methods.peg.guidance import GuidanceFailed, PegOptions, fly_peg

    options = PegOptions(
        delayed=delayed, delay_dynamic_pressure_psf=s.peg_delay_dynamic_pressure_psf
    )
    try:
        return fly_peg(case, s.step_s, None, options)
    except GuidanceFailed as exc:
        raise RunFailed(f"PEG: {exc.reason}") from exc


def run_peg(case: Case, s: MethodSettings) -> FlightResult:
    """Powered Explicit Guidance from staging, the body along the thrust (sim_core.methods.peg)."""
    return _peg(case, s, delayed=False)


def run_peg_delayed(case: Case, s: MethodSettings) -> FlightResult:
    """The nominal alpha table until q < peg_delay_dynamic_pressure_psf, then PEG."""
    return _peg(case, s, delayed=True)


METHODS: dict[str, Callable[[Case, MethodSettings], FlightResult]] = {
    "openloop": run_openloop,
    "optimize": run_optimize,
    "pc": run_pc,
    "pc-optimal": run_pc_optimal,
    "nn": run_nn,
    "nn-thesis": run_nn_thesis,
    "peg": run_peg,
    "peg-delayed": run_peg_delayed,
}


def run_method(method: str, case: Case, settings: MethodSettings | None = None) -> FlightResult:
    """Run `method` on `case`; KeyError for an unknown method, RunFailed when it fails."""
    return METHODS[method](case, settings or MethodSettings())
