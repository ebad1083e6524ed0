"""The definition a campaign flies (`sim_core.definition`): resolved from the campaign's
`vehicle` and `mission`, and which methods can fly it.

A source is a shipped definition's name (`sim_core.definition.shipped_names`) or its tables
inline (a dict of what a definition file holds); the CLI may also name files (`files=True`),
the API may not (a server's files are not the client's: inline tables reference shipped
definitions and aero tables only). With a `mission`, the planet and the
vehicle are the vehicle source's and the mission is the mission source's.

What flies: the thesis' definition (digest `thesis().digest`) every method; another one every
built-in method (`DEFINITION_METHODS`; a plug-in flies the thesis only), if the compiled code
takes its numbers (`Case.check_compiled`); the NN methods only with a model trained on the
definition (`nn_refusal`).
"""

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from sim_core.definition import Definition, DefinitionError, Loaded, load, shipped_names
from sim_core.definition.loading import SECTIONS, shipped_dir
from sim_core.models import constants as C
from sim_core.sim.case import Case
from worker.execution.methods import METHODS

THESIS = "thesis-tsto"  # the default definition: the thesis' vehicle and mission
# the methods that fly another definition (the NN ones with a model trained on it: `nn_refusal`)
DEFINITION_METHODS = (
    "openloop",
    "optimize",
    "pc",
    "pc-optimal",
    "peg",
    "peg-delayed",
    "nn",
    "nn-thesis",
)
NN_METHODS = ("nn", "nn-thesis")  # they fly a model trained on the definition (`nn_refusal`)

Source = str | dict[str, Any]


@cache
def thesis() -> Loaded:
    """The shipped thesis definition, loaded once."""
    return load(THESIS)


@cache
def shipped(name: str) -> Loaded:
    """A shipped definition by name, loaded once (DefinitionError for an unknown name)."""
    if name not in shipped_names():
        raise DefinitionError([f"{name}: not a shipped definition ({', '.join(shipped_names())})"])
    return load(name)


def is_thesis(digest: str) -> bool:
    """Does the definition of this digest fly the thesis' numbers?"""
    return digest == thesis().digest


def _check_names(source: Source, files: bool) -> None:
    """Without `files`, a source and the tables it references name shipped definitions only."""
    if files:
        return
    names = [source] if isinstance(source, str) else [source.get(k) for k in SECTIONS]
    for name in names:
        if isinstance(name, str) and name not in shipped_names():
            raise DefinitionError(
                [f"{name}: not a shipped definition ({', '.join(shipped_names())})"]
            )
    vehicle = source.get("vehicle") if isinstance(source, dict) else None
    aero = vehicle.get("aero") if isinstance(vehicle, dict) else None
    table = aero.get("table_file") if isinstance(aero, dict) else None
    data = shipped_dir().parent.resolve()
    if isinstance(table, str) and data not in (shipped_dir() / table).resolve().parents:
        raise DefinitionError(
            [f"vehicle.aero.table_file: {table}: inline, only the shipped data's tables"]
        )


def _absolute(source: Source) -> Source:
    """A file's path made absolute (inline tables name files from the shipped folder)."""
    if isinstance(source, str) and source not in shipped_names():
        return str(Path(source).resolve())
    return source


def resolve(vehicle: Source, mission: Source | None = None, files: bool = False) -> Loaded:
    """The checked, resolved definition of the sources (module docstring); DefinitionError
    with one 'key.path: message' per problem."""
    _check_names(vehicle, files)
    if mission is not None:
        _check_names(mission, files)
    vehicle, mission = _absolute(vehicle), mission if mission is None else _absolute(mission)
    if mission is None:
        return shipped(vehicle) if isinstance(vehicle, str) and not files else load(vehicle)
    tables: dict[str, Any] = {}
    for key, source in (("planet", vehicle), ("vehicle", vehicle), ("mission", mission)):
        table = source if isinstance(source, str) else source.get(key)
        if table is None:
            raise DefinitionError([f"{key}: missing (a [{key}] table or {key} = NAME)"])
        tables[key] = table
    names = [_name(s) for s in (vehicle, mission)]
    return load(tables | {"name": " + ".join(names)})


def _name(source: Source) -> str:
    """A source's name: a shipped name, a file's stem, or the inline tables' `name`."""
    if isinstance(source, dict):
        return str(source.get("name", "(inline)"))
    return source if source in shipped_names() else Path(source).stem


def nominal_case(definition: Definition, digest: str) -> Case | None:
    """The nominal case the campaign's cases are drawn about; None for the thesis' numbers
    (the Case defaults, flown exactly as without a definition)."""
    return None if is_thesis(digest) else Case.nominal(definition)


def refusal(
    method: str, definition: Definition, digest: str, settings: dict[str, Any] | None = None
) -> str | None:
    """Why `method` cannot fly the definition (naming what), None if it can; `settings`: the
    run's (`CampaignDefinition.run_settings_json`; None: the defaults), for the NN model."""
    if not is_thesis(digest) and method not in DEFINITION_METHODS:
        return (
            f"it flies only the thesis definition ({THESIS}); another definition flies "
            f"with the built-in methods ({', '.join(DEFINITION_METHODS)})"
        )
    if method in NN_METHODS and (reason := nn_refusal(digest, settings)) is not None:
        return reason
    if is_thesis(digest):
        return None
    try:
        Case.nominal(definition).check_compiled()
    except ValueError as exc:
        return str(exc)
    return None


def nn_refusal(digest: str, settings: dict[str, Any] | None = None) -> str | None:
    """Why nn / nn-thesis cannot fly the definition of `digest` with the model of `settings`
    (`nn_model_path`; None: the shipped model trained on it): no shipped model is, or the
    model given records another definition (read cheaply: the file is verified when flown;
    one that cannot be read is left to the run to refuse)."""
    from sim_core.methods.nn.guidance import model_path
    from sim_core.methods.nn.model import ModelError, check_recorded, recorded_definition

    given = (settings or {}).get("nn_model_path")
    try:
        path = model_path(given, digest)
    except ModelError as exc:
        return str(exc)
    recorded = recorded_definition(path)
    if given is None or recorded is None:
        return None
    try:
        check_recorded(recorded, digest, given)
    except ModelError as exc:
        return str(exc)
    return None


@dataclass(frozen=True)
class Judging:
    """What a campaign's results are measured from: the middles of its target's apsides
    ranges [nmi] (the apsis errors) and its engines' Isp [s] (the velocity equivalent of a
    weight loss)."""

    perigee_mid_nmi: float
    apogee_mid_nmi: float
    isp_s: float


THESIS_JUDGING = Judging(0.5 * sum(C.TARGET_PERIGEE_NMI), 0.5 * sum(C.TARGET_APOGEE_NMI), C.ISP_S)


def judging(raw: dict[str, Any]) -> Judging:
    """The `Judging` of a stored campaign definition (the thesis' without one)."""
    d = raw.get("definition")
    if not isinstance(d, dict) or is_thesis(stored(raw)[1]):
        return THESIS_JUDGING
    resolved = Definition.model_validate(d).resolved()
    t = resolved.mission.target
    assert t.perigee_altitude_range_nmi and t.apogee_altitude_range_nmi
    return Judging(
        0.5 * sum(t.perigee_altitude_range_nmi),
        0.5 * sum(t.apogee_altitude_range_nmi),
        resolved.vehicle.engines.isp_s,
    )


def stored(raw: dict[str, Any]) -> tuple[str, str]:
    """A stored campaign definition's (definition name, digest); one stored without them is
    the thesis'."""
    d = raw.get("definition")
    name = d.get("name") if isinstance(d, dict) else None
    return str(name or THESIS), str(raw.get("definition_sha256") or thesis().digest)


def summary(name: str) -> dict[str, Any]:
    """A shipped definition's name, description, digest, headline numbers and the methods
    that fly it."""
    loaded = shipped(name)
    d = loaded.definition
    target = d.mission.target
    return {
        "name": name,
        "description": d.description,
        "definition_sha256": loaded.digest,
        "vehicle": d.vehicle.name,
        "mission": d.mission.name,
        "mass_initial_lb": d.vehicle.mass_initial_lb,
        "perigee_altitude_nmi": target.perigee_altitude_nmi,
        "apogee_altitude_nmi": target.apogee_altitude_nmi,
        "methods": [m for m in METHODS if refusal(m, d, loaded.digest) is None],
    }
