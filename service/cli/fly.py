"""`ascent fly`: fly one case with one registered method (worker.execution.methods) and print its
MECO
summary next to the thesis optimum, and what the method reports beyond it (`Method.notes`).

`--atmosphere FILE` flies the atmosphere of a profile file (GRAM output or a case-table CSV:
sim_core.models.atmosphere.profile_files) instead of the case's. A bad case file, aero table,
profile file or option value ends with one line naming it (exit code 2).
"""

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from service.cli.errors import UserError
from sim_core.compiled import codegen
from sim_core.definition import DefinitionError
from sim_core.models import constants as C
from sim_core.models.aero import AeroTableError, AeroTables, load_tables, unit_tables
from sim_core.models.atmosphere.profile_files import (
    FORMATS,
    ProfileFileError,
    check_covers,
    read_profile,
)
from sim_core.sim.case import AtmosphereTable, Case
from sim_core.sim.results import FlightResult
from worker.definitions import (
    DEFINITION_METHODS,
    THESIS,
    nominal_case,
    refusal,
    resolve,
    thesis,
)
from worker.execution.methods import METHODS, OPTIMUM, MethodSettings, RunFailed, fly_optimum
from worker.validation import error_line, first_error

THESIS_NOMINAL = {  # thesis 4.1.1, the POST2/NPSOL optimum
    "injected_weight_lb": 50435.0,
    "propellant_fraction": 0.835,
    "perigee_altitude_nmi": 49.996,
    "apogee_altitude_nmi": 99.993,
    "altitude_gd_ft": 374994.0,
    "flight_path_i_deg": 0.351,
    "velocity_i_fps": 25752.26,
}


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None


def _read_case(path: str | None) -> Case:
    if path is None:
        return Case()
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise UserError(f"--case {path}: cannot read ({exc.strerror})") from None
    try:
        return Case.model_validate_json(text)
    except ValidationError as exc:
        raise UserError(f"--case {path}: {error_line(exc, '(file)')}") from None


def _with_atmosphere(case: Case, path: str | None, fmt: str) -> Case:
    """The case with the atmosphere of a profile file (sim_core.models.atmosphere.profile_files),
    checked to cover its flight; the case as given without one."""
    if path is None:
        return case
    try:
        loaded = read_profile(path, fmt)
        check_covers(loaded, case.altitude_gd_ft)
    except ProfileFileError as exc:
        raise UserError(f"--atmosphere: {exc}") from None
    return case.model_copy(update={"atmosphere": AtmosphereTable.on_grid(loaded.profile())})


def _definition_case(args: argparse.Namespace) -> Case | None:
    """The nominal case of `--vehicle` / `--mission` (None without them); what cannot fly yet
    is refused naming it (worker.definitions.refusal)."""
    if not (args.vehicle or args.mission):
        return None
    if args.case:
        raise UserError("--case: not with --vehicle / --mission (the case is the mission's)")
    try:
        loaded = resolve(args.vehicle or THESIS, args.mission, files=True)
    except DefinitionError as exc:
        raise UserError(f"--vehicle / --mission: {exc.errors[0]}") from None
    reason = refusal(args.method, loaded.definition, loaded.digest, {"nn_model_path": args.model})
    if reason is not None:
        raise UserError(f"--method {args.method}: {reason}")
    return nominal_case(loaded.definition, loaded.digest) or Case()


def _build_constant_aero(case: Case, method: str, nominal: bool) -> None:
    """Build the code of constant-aero vehicles the flight needs if it is not cached
    (`build.missing_for`; `nominal`: open loop flies the nominal optimum, not a given
    table), saying so, with `ascent build`'s progress lines."""
    from worker.execution.build import build_libraries, missing_for, progress_line

    todo = missing_for(case, (method, "optimize") if nominal else (method,))
    if codegen.compiler() is None or not todo:
        return
    print(
        "ascent fly: building the compiled code of constant-aero vehicles (once per install, "
        "minutes; `ascent build --constant-aero` builds it ahead)",
        file=sys.stderr,
        flush=True,
    )
    build_libraries(
        todo, lambda k, n, b: print(progress_line(k, n, b), file=sys.stderr, flush=True)
    )


def _read_aero(
    path: str | None, case: Case, method: str, nominal: bool = False
) -> AeroTables | None:
    """The aero tables flown: `--aero`'s, the unit tables of a constant-aero vehicle (its
    coefficients fly as factors on the case's multipliers, `Case.aero_constants`), else None
    (the stand-in)."""
    constant = case.definition is not None and case.definition.vehicle.aero.kind == "constant"
    if path is not None and constant:
        raise UserError('--aero: the vehicle\'s aero is constant (kind = "constant")')
    if constant:
        _build_constant_aero(case, method, nominal)
        return unit_tables()
    if path is None:
        return None
    try:
        return load_tables(path)
    except AeroTableError as exc:
        raise UserError(str(exc)) from None


FLY_OPTIONS = {"nn_model_path": "--model"}  # a MethodSettings field -> its `ascent fly` option


def _method_settings(args: argparse.Namespace) -> MethodSettings:
    """The flight's settings from the options (`--method-settings`: the method's own fields),
    validated by the method's settings model; a value out of range is refused naming its
    option (and the field)."""
    try:
        own = json.loads(args.method_settings) if args.method_settings else {}
    except json.JSONDecodeError as exc:
        raise UserError(f"--method-settings: not JSON: {exc}") from None
    if not isinstance(own, dict):
        raise UserError("--method-settings: must be a JSON object")
    fields = {
        "step_s": args.step_s,
        "alpha_table_deg": args.alpha_table_deg,
        "meco_velocity_fps": args.meco_velocity_fps,
        "nn_model_path": args.model,
        "peg_delay_dynamic_pressure_psf": args.peg_delay_dynamic_pressure_psf,
    }
    try:
        return METHODS[args.method].settings_model.model_validate(fields | own)
    except ValidationError as exc:
        e = first_error(exc)
        name = str(e.loc[0])
        if name in own:
            raise UserError(f"--method-settings {e.field}: {e.msg}") from None
        option = FLY_OPTIONS.get(name, "--" + name.replace("_", "-"))
        where = "".join(f" value {i + 1}" for i in e.loc[1:] if isinstance(i, int))
        raise UserError(f"{option}{where}: {e.msg}") from None


def _open_loop_defaults(args: argparse.Namespace, case: Case) -> argparse.Namespace:
    """The alpha table and MECO velocity left out: the definition's first guesses
    (`[mission.steering]`: the thesis' Table 4.1), else None (open loop then flies the
    definition's nominal optimum)."""
    steering = (case.definition or thesis().definition).mission.steering
    table = args.alpha_table_deg
    if table is None and steering.alpha_guess_deg is not None:
        table = list(steering.alpha_guess_deg)
    v = args.meco_velocity_fps
    if v is None:
        v = steering.meco_velocity_i_guess_fps
    return argparse.Namespace(**vars(args) | {"alpha_table_deg": table, "meco_velocity_fps": v})


def _fly(args: argparse.Namespace) -> tuple[Case, FlightResult, dict[str, object]]:
    """Fly the chosen method (worker.execution.methods); returns the case, the result and extra
    lines to report."""
    case = _with_atmosphere(
        _definition_case(args) or _read_case(args.case), args.atmosphere, args.atmosphere_format
    )
    given = _open_loop_defaults(args, case)
    nominal = args.method == "openloop" and given.alpha_table_deg is None
    aero = _read_aero(args.aero, case, args.method, nominal)  # builds what it flies on
    settings = _method_settings(given)
    method = METHODS[args.method]
    if args.free_control and method.name != OPTIMUM:
        raise UserError(f"--free-control: only with --method {OPTIMUM}")
    if method.start_note:
        print(method.start_note, file=sys.stderr)
    try:
        if args.free_control:
            return (case, *_free_control(case, settings, aero))
        result = method.run(case, settings, aero)
    except RunFailed as exc:
        raise UserError(exc.reason) from None
    except ValueError as exc:  # a case the simulation refuses
        raise UserError(str(exc)) from None
    return case, result, method.notes(result)


def _free_control(
    case: Case, settings: MethodSettings, aero: AeroTables | None
) -> tuple[FlightResult, dict[str, object]]:
    """The optimum, and from it the free-control optimum: what the 10-node table costs."""
    from sim_core.methods.free_control import optimize_free

    result, opt = fly_optimum(case, settings, aero)
    free = optimize_free(case, aero, opt)
    return result, METHODS[OPTIMUM].notes(result) | {
        "free_control_status": free.status,
        "free_control_injected_weight_lb": round(free.injected_weight_lb, 1),
        "parameterization_gap_lb": round(free.gap_lb, 1),
        "free_control_solve_time_s": round(free.solve_time_s, 2),
    }


def _print_summary(result: FlightResult, thesis: bool) -> None:
    """The MECO summary, beside the thesis optimum's when the thesis definition flew."""
    s = result.summary.model_dump()
    print(
        f"method {result.method}: {s['end_reason']} at t = {s['meco_time_s']:.2f} s "
        f"({result.wall_time_s * 1e3:.1f} ms wall)"
    )
    print(f"{'':24s} {'this run':>14s}" + (f" {'thesis optimum':>15s}" if thesis else ""))
    for key, ref in THESIS_NOMINAL.items():
        print(f"{key:24s} {s[key]:14.3f}" + (f" {ref:15.3f}" if thesis else ""))
    box = "inside" if s["in_target_box"] else "OUTSIDE"
    print(f"eq. 4.9 target box: {box}")


def cmd_fly(args: argparse.Namespace) -> int:
    """`ascent fly`: fly one case and report its MECO summary."""
    case, result, extra = _fly(args)
    if args.mcap:
        from worker.execution.trajectory_log import write_mcap

        write_mcap(result, args.mcap)
    if args.plot:
        from service.plots import plot_flight

        plot_flight(result, args.plot)
    if args.json:
        print(json.dumps(result.summary.model_dump() | {"method": result.method} | extra))
    else:
        _print_summary(result, case.definition is None)
        for key, value in extra.items():
            print(f"{key}: {value}")
        for label, path in (("MCAP log", args.mcap), ("plot", args.plot)):
            if path:
                print(f"{label}: {path}")
    return 0


def add_fly_command(sub: Any) -> None:
    """Add `fly` to the `ascent` parser."""
    fly = sub.add_parser(
        "fly",
        help="fly one case to MECO and print its summary",
        description="Fly one case from staging to MECO. With no options: the thesis' nominal "
        "alpha table (Table 4.1) and MECO velocity, nominal case.",
    )
    fly.add_argument(
        "--method",
        choices=tuple(METHODS),
        default="openloop",
        help="guidance method (worker.execution.methods; default: openloop)",
    )
    fly.add_argument(
        "--alpha-table-deg",
        type=_floats,
        default=None,
        metavar="A1,...,A10",
        help="angle of attack [deg] at the mission's alpha-table nodes (the thesis': relative "
        "velocities "
        + ", ".join(f"{v / 1000:g}" for v in C.ALPHA_NODES_VR_FPS)
        + " kft/s; default: the definition's alpha_guess_deg, the thesis' Table 4.1, else its "
        "nominal optimum)",
    )
    fly.add_argument(
        "--meco-velocity-fps",
        type=float,
        default=None,
        help="inertial velocity at MECO [ft/s] (default: the definition's "
        f"meco_velocity_i_guess_fps, the thesis' {C.MECO_VELOCITY_NOMINAL_FPS}, else its "
        "nominal optimum's)",
    )
    fly.add_argument(
        "--case",
        metavar="FILE.json",
        help="case file (initial state, multipliers, atmosphere); default nominal",
    )
    fly.add_argument(
        "--atmosphere",
        metavar="FILE",
        help="fly the atmosphere of a profile file (GRAM Suite CSV, Earth-GRAM 2016 special "
        "output or a case-table CSV) instead of the case's",
    )
    fly.add_argument(
        "--atmosphere-format",
        choices=("auto", *FORMATS),
        default="auto",
        help="the --atmosphere file's format (default: from its header)",
    )
    fly.add_argument(
        "--vehicle",
        metavar="NAME|FILE",
        help="a definition (`ascent vehicle list`) or its file: fly its nominal case "
        f"(methods {', '.join(DEFINITION_METHODS)}; a definition the compiled code cannot "
        "take yet is refused, naming what)",
    )
    fly.add_argument(
        "--mission",
        metavar="NAME|FILE",
        help="the mission from another definition or file (default: the vehicle's; alone: "
        "with the thesis vehicle)",
    )
    fly.add_argument(
        "--aero",
        metavar="FILE.csv",
        help="aero tables in the stand-in's CSV format (default: shipped stand-in)",
    )
    fly.add_argument(
        "--step-s", type=float, default=1.0, help="RK4 integration step [s] (default: %(default)s)"
    )
    fly.add_argument(
        "--json", action="store_true", help="print the MECO summary as one JSON object"
    )
    fly.add_argument(
        "--free-control",
        action="store_true",
        help="with --method optimize: also solve the free-control optimum and "
        "report the cost of the 10-node table (parameterization gap)",
    )
    fly.add_argument(
        "--model",
        metavar="MODEL.json",
        help="with --method nn / nn-thesis: a shipped model's name (default, "
        "thesis-1sigma: the thesis' 1-sigma training domain) or a model file of "
        "`ascent nn train` (default: default)",
    )
    fly.add_argument(
        "--peg-delay-dynamic-pressure-psf",
        type=float,
        default=25.0,
        metavar="Q",
        help="with --method peg-delayed: fly the nominal alpha table "
        "until the dynamic pressure falls below Q [psf], then PEG (default: "
        "%(default)s)",
    )
    fly.add_argument(
        "--method-settings",
        metavar="JSON",
        help="the method's own settings, a JSON object (GET /api/v1/methods: each method's "
        "settings schema), e.g. for a plug-in's guidance law",
    )
    fly.add_argument("--mcap", metavar="FILE.mcap", help="write the time histories as MCAP")
    fly.add_argument("--plot", metavar="FILE.png", help="write a plot of the time histories")
    fly.set_defaults(func=cmd_fly)
