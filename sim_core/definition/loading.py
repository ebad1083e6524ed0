"""Read a definition from TOML or JSON files, check it, resolve it, and give its digest.

    from sim_core.definition import load
    loaded = load("thesis-tsto")                  # a shipped name
    loaded = load("my_stage.toml", "gto.toml")    # a vehicle file and a mission file
    loaded.definition.vehicle.engines.isp_s, loaded.warnings, loaded.digest

A source is a shipped name (`shipped_names()`: the files of `sim_core/data/definitions/`),
the path of a `.toml` or `.json` file, or the tables inline (a dict of a file's content, its
relative names read from the shipped folder). The files' top-level tables `planet`, `vehicle` and
`mission` (and `name`, `description`) are merged; a table given by two files is refused. A
table may instead name another source, `planet = "thesis-tsto"`, to take that source's table.
An aero `table_file` is read relative to the file that names it.

Errors (bad keys and values, and the physics checks of `checks`) raise DefinitionError with
one line per error, each beginning with the key's path (`vehicle.engines.isp_s: ...`) as the
file spells it. Nothing is written anywhere.

The digest is the SHA-256 of the canonical JSON of the resolved definition (keys sorted, no
spaces, floats in their shortest round-trip form), without its free text (`name`,
`description`, the propellants' names, `*_note`) and with an aero table's file named by the
SHA-256 of its bytes: two files that fly the same numbers have the same digest.
"""

import hashlib
import json
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from sim_core.definition import units
from sim_core.definition.checks import check
from sim_core.definition.model import Definition
from sim_core.models.aero import AeroTableError, load_tables

SECTIONS = ("planet", "vehicle", "mission")
TOP_KEYS = ("name", "description", *SECTIONS)
SUFFIXES = (".toml", ".json")
FREE_TEXT = ("name", "description", "fuel_name", "oxidizer_name")  # and every `*_note`
MAX_REFERENCE_DEPTH = 4


class DefinitionError(ValueError):
    """A definition that cannot be used: `errors` holds one 'key.path: message' per problem."""

    def __init__(self, errors: list[str]) -> None:
        super().__init__("\n".join(errors))
        self.errors = errors


@dataclass(frozen=True)
class Loaded:
    """A resolved, checked definition, its warnings of physics and its digest."""

    definition: Definition
    warnings: list[str]
    digest: str


def shipped_dir() -> Path:
    """The folder of the shipped definitions (package data)."""
    return Path(str(resources.files("sim_core") / "data" / "definitions"))


def shipped_names() -> list[str]:
    """Names of the shipped definitions, sorted."""
    return sorted(p.stem for p in shipped_dir().iterdir() if p.suffix in SUFFIXES)


def source_path(source: str | Path) -> Path:
    """The file a source names: a shipped name, or a path."""
    s = str(source)
    if s in shipped_names():
        return next(p for p in shipped_dir().iterdir() if p.stem == s and p.suffix in SUFFIXES)
    path = Path(s)
    if path.suffix not in SUFFIXES:
        names = ", ".join(shipped_names())
        raise DefinitionError([f"{s}: not a shipped definition ({names}) nor a .toml/.json file"])
    if not path.is_file():
        raise DefinitionError([f"{s}: no such file"])
    return path


def read_file(path: Path) -> dict[str, Any]:
    """The file's tables as plain data (TOML or JSON by the suffix)."""
    try:
        text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise DefinitionError([f"{path}: cannot read ({exc})"]) from None
    if not isinstance(data, dict):
        raise DefinitionError([f"{path}: the top level must be a table"])
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise DefinitionError(
            [f"{k}: unknown top-level key (expected {', '.join(TOP_KEYS)})" for k in unknown]
        )
    return data


INLINE = "(inline)"


def _read_source(source: str | Path | dict[str, Any]) -> tuple[Path, dict[str, Any]]:
    """The file a source names (inline: a name in the shipped folder) and its tables."""
    if not isinstance(source, dict):
        path = source_path(source)
        return path, read_file(path)
    unknown = [k for k in source if k not in TOP_KEYS]
    if unknown:
        raise DefinitionError(
            [f"{k}: unknown top-level key (expected {', '.join(TOP_KEYS)})" for k in unknown]
        )
    return shipped_dir() / f"{INLINE}.toml", source


def load(*sources: str | Path | dict[str, Any]) -> Loaded:
    """Load, merge, validate, resolve and check the sources; raises DefinitionError."""
    if not sources:
        sources = ("thesis-tsto",)
    merged: dict[str, Any] = {}
    origin: dict[str, Path] = {}
    for source in sources:
        path, tables = _read_source(source)
        for key, value in tables.items():
            if key in origin and key in SECTIONS:
                raise DefinitionError([f"{key}: given by {origin[key]} and by {path}"])
            origin.setdefault(key, path)
            if key in SECTIONS:
                value = _section(key, value, path, 0)
            merged.setdefault(key, value)
    if len(sources) == 1 and "name" not in merged:
        only = sources[0]
        merged["name"] = INLINE if isinstance(only, dict) else source_path(only).stem
    missing = [k for k in SECTIONS if k not in merged]
    if missing:
        raise DefinitionError([f"{k}: missing (a [{k}] table or {k} = NAME)" for k in missing])
    try:
        definition = Definition.model_validate(merged).resolved()
    except ValidationError as exc:
        raise DefinitionError(format_errors(exc, merged)) from None
    findings = check(definition)
    if findings.errors:
        raise DefinitionError(findings.errors)
    return Loaded(definition, findings.warnings, digest(definition))


def _section(key: str, value: Any, path: Path, depth: int) -> Any:
    """A table as data, following a reference to another source's table; an aero table's
    file made absolute and hashed."""
    if isinstance(value, str):
        if depth >= MAX_REFERENCE_DEPTH:
            raise DefinitionError([f"{key}: references nested too deep ({value})"])
        try:
            ref = source_path(value if value in shipped_names() else _beside(path, value))
            other = read_file(ref)
        except DefinitionError as exc:
            raise DefinitionError([f"{key}: {e}" for e in exc.errors]) from None
        if key not in other:
            raise DefinitionError([f"{key}: {value} has no [{key}] table"])
        return _section(key, other[key], ref, depth + 1)
    if key == "vehicle" and isinstance(value, dict) and isinstance(value.get("aero"), dict):
        value = {**value, "aero": _aero_table(value["aero"], path)}
    return value


def _beside(path: Path, name: str) -> str:
    """A file named relative to the file that names it (an absolute name as it is)."""
    return str(path.parent / name) if Path(name).suffix in SUFFIXES else name


def _aero_table(aero: dict[str, Any], path: Path) -> dict[str, Any]:
    """The aero table with its CSV file checked, made absolute and hashed."""
    if aero.get("kind") != "table" or not isinstance(aero.get("table_file"), str):
        return aero
    file = (path.parent / aero["table_file"]).resolve()
    try:
        load_tables(file)
        sha = hashlib.sha256(file.read_bytes()).hexdigest()
    except (AeroTableError, OSError) as exc:
        raise DefinitionError([f"vehicle.aero.table_file: {exc}"]) from None
    given = aero.get("table_sha256")
    if given and given != sha:
        raise DefinitionError([f"vehicle.aero.table_sha256: {file} has SHA-256 {sha}"])
    return {**aero, "table_file": str(file), "table_sha256": sha}


def format_errors(exc: ValidationError, data: dict[str, Any]) -> list[str]:
    """One line per error, 'key.path: message', the path spelled as the file spells it."""
    lines = []
    for err in exc.errors():
        loc = list(err["loc"])
        ctx = err.get("ctx") or {}
        if "key" in ctx:
            loc += str(ctx["key"]).split(".")
        message = ctx["message"] if "message" in ctx else err["msg"]
        lines.append(f"{_user_path(loc, data)}: {message}")
    return lines


def _user_path(loc: list[Any], data: Any) -> str:
    """The error's location as the user's keys: union tags and model names dropped, a field
    named by the spelling (unit suffix) the file used."""
    parts: list[str] = []
    cur = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(cur, dict):
            key = part if part in cur else _spelling(str(part), cur)
            if key is not None:
                parts.append(str(key))
                cur = cur[key]
                continue
            if last or not _is_tag(part, cur):
                parts.append(str(part))
                cur = None
        elif isinstance(cur, list) and isinstance(part, int) and part < len(cur):
            parts.append(f"[{part}]")
            cur = cur[part]
        else:
            parts.append(f"[{part}]" if isinstance(part, int) else str(part))
            cur = None
    return ".".join(parts).replace(".[", "[")


def _spelling(field: str, table: dict[str, Any]) -> str | None:
    """The key of `table` that spells the quantity field (same stem, any unit)."""
    split = units.split_key(field)
    stem = field if split is None else split[0]
    for key in table:
        other = units.split_key(str(key))
        if key == stem or (other is not None and other[0] == stem):
            return str(key)
    return None


def _is_tag(part: Any, table: dict[str, Any]) -> bool:
    """A union's tag in an error location (the table's `kind`, or a model's name)."""
    return part == table.get("kind") or (isinstance(part, str) and part[:1].isupper())


def canonical(definition: Definition) -> dict[str, Any]:
    """The resolved definition as the digest sees it (free text out, table files by hash)."""
    data = definition.model_dump(mode="json")
    return _strip(data)


def _strip(data: Any) -> Any:
    if isinstance(data, dict):
        out = {}
        for k, v in data.items():
            if k in FREE_TEXT or k.endswith("_note") or k == "table_file":
                continue
            out[k] = _strip(v)
        return out
    if isinstance(data, list):
        return [_strip(v) for v in data]
    return data


def digest(definition: Definition, omit: tuple[str, ...] = ()) -> str:
    """SHA-256 of the canonical JSON of a resolved definition, without the keys `omit`
    (dotted paths, e.g. a method's own section for a digest of what another method reads)."""
    data = canonical(definition)
    for path in omit:
        *tables, key = path.split(".")
        table = data
        for name in tables:
            table = table[name]
        table.pop(key, None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()
