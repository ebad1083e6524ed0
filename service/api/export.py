"""`GET /campaigns/{id}/export?format=csv|parquet|json`: one row per run, streamed.

Columns (units in names): campaign_id, case_index, method, status, attempt, failure_reason,
wall_time_s, the flown values of the seven Table 5.1 variables and the atmosphere summaries
(`draw_` + worker.store.db.DRAW_COLUMNS, e.g. `draw_altitude_gd_ft`: the initial state is
dispersed, the MECO state is not), every dispersed path's draw (`draw_` + the path, e.g.
`draw_mission.initial_state.azimuth_r_deg`, in the order of the campaign's draws) and the MECO
summary
(worker.store.db.SUMMARY_COLUMNS, e.g. `injected_weight_lb`, `altitude_gd_ft` at MECO). Rows are
read `BATCH_CASES` cases at a time, each batch in its own short transaction (on SQLite every
transaction holds the write lock), and written out as they come: CSV and JSON as text,
Parquet as one row group per batch. The definition flown: its name and digest in the
`X-Ascent-Definition-Name` and `X-Ascent-Definition-Sha256` headers, and in the Parquet file's
metadata (`ascent.definition_name`, `ascent.definition_sha256`, `ascent.definition`: the
resolved definition's JSON, null for a campaign stored without one, the thesis').
"""

import csv
import io
import json
from collections.abc import Iterator
from typing import Annotated, Any, Literal

import pyarrow as pa
import pyarrow.parquet as pq
import sqlalchemy as sa
from fastapi import APIRouter, Query
from fastapi.responses import StreamingResponse
from sqlalchemy.engine import Engine

from service.api import deps
from service.api.problems import declare
from service.json_safe import finite
from sim_core.uncertainty.parameters import REACHABLE
from worker import definitions
from worker.store.db import DRAW_COLUMNS, SUMMARY_COLUMNS, CaseRow, Run

router = APIRouter(tags=["export"])
BATCH_CASES = 500
RUN_COLUMNS = (
    "campaign_id",
    "case_index",
    "method",
    "status",
    "attempt",
    "failure_reason",
    "wall_time_s",
)
COLUMNS = (*RUN_COLUMNS, *(f"draw_{c}" for c in DRAW_COLUMNS), *SUMMARY_COLUMNS)
DEFINITION_HEADER = "X-Ascent-Definition-Sha256"  # the digest of the definition flown
DEFINITION_NAME_HEADER = "X-Ascent-Definition-Name"
DEFINITION_KEY = "ascent.definition_sha256"  # the Parquet metadata's keys of the same
DEFINITION_NAME_KEY = "ascent.definition_name"
MEDIA = {"csv": "text/csv", "json": "application/json", "parquet": "application/vnd.apache.parquet"}


def _type(column: str) -> pa.DataType:
    if column in ("campaign_id", "case_index", "attempt"):
        return pa.int64()
    if column in ("method", "status", "failure_reason", "end_reason"):
        return pa.string()
    if column == "in_target_box":
        return pa.bool_()
    return pa.float64()


def arrow_schema(names: list[str]) -> pa.Schema:
    """The Parquet schema of the export's `columns`."""
    return pa.schema([(c, _type(c)) for c in names])


def definition_metadata(stored: dict[str, Any]) -> dict[str, str]:
    """The Parquet metadata of the definition a campaign flew, from its stored definition
    (module docstring): `ascent.definition_name`, `ascent.definition_sha256`,
    `ascent.definition`."""
    name, digest = definitions.stored(stored)
    return {
        DEFINITION_NAME_KEY: name,
        DEFINITION_KEY: digest,
        "ascent.definition": json.dumps(stored.get("definition")),
    }


def path_columns(eng: Engine, campaign_id: int) -> list[str]:
    """`draw_` + each dispersed path of the campaign (its first case's draws)."""
    with eng.connect() as conn:
        first = conn.execute(
            sa.select(CaseRow.draws)
            .where(CaseRow.campaign_id == campaign_id)
            .order_by(CaseRow.case_index)
            .limit(1)
        ).scalar()
    paths = [REACHABLE.stored_name(k) for k in first or {}]
    return [f"draw_{p}" for p in paths if p is not None]


def columns(paths: list[str]) -> list[str]:
    """The export's columns, with the campaign's `path_columns` after the typed draws."""
    n = len(RUN_COLUMNS) + len(DRAW_COLUMNS)
    return [*COLUMNS[:n], *paths, *COLUMNS[n:]]


def rows(
    eng: Engine, campaign_id: int, n_cases: int, paths: list[str]
) -> Iterator[list[dict[str, Any]]]:
    """The campaign's runs joined with their case's draws, in batches of BATCH_CASES cases;
    `paths` (path_columns) taken from the stored draws."""
    cols = [
        *(getattr(Run, c) for c in RUN_COLUMNS),
        *(getattr(CaseRow, c).label(f"draw_{c}") for c in DRAW_COLUMNS),
        CaseRow.draws,
        *(getattr(Run, c) for c in SUMMARY_COLUMNS),
    ]
    names = columns(paths)
    for start in range(0, n_cases, BATCH_CASES):
        with eng.begin() as conn:
            batch = conn.execute(
                sa.select(*cols)
                .join(
                    CaseRow,
                    sa.and_(
                        CaseRow.campaign_id == Run.campaign_id, CaseRow.case_index == Run.case_index
                    ),
                )
                .where(
                    Run.campaign_id == campaign_id,
                    Run.case_index >= start,
                    Run.case_index < start + BATCH_CASES,
                )
                .order_by(Run.case_index, Run.method)
            ).all()
        yield [finite(_row(dict(r._mapping), names)) for r in batch]


def _row(r: dict[str, Any], names: list[str]) -> dict[str, Any]:
    """One export row: the stored draws under their `draw_` path columns."""
    draws = {
        f"draw_{p}": v for k, v in (r.pop("draws") or {}).items() if (p := REACHABLE.stored_name(k))
    }
    return {c: draws.get(c) if c.startswith("draw_") and c not in r else r[c] for c in names}


def _csv(batches: Iterator[list[dict[str, Any]]], names: list[str]) -> Iterator[str]:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    w.writeheader()
    for batch in batches:
        w.writerows(batch)
        yield buf.getvalue()
        buf.seek(0)
        buf.truncate()
    yield buf.getvalue()


def _json(batches: Iterator[list[dict[str, Any]]]) -> Iterator[str]:
    sep = "[\n"
    for batch in batches:
        for r in batch:
            yield sep + json.dumps(r, allow_nan=False)
            sep = ",\n"
    yield "[]\n" if sep == "[\n" else "\n]\n"


class _Chunks(io.RawIOBase):
    """A write-only sink that hands out what was written so far (Parquet streamed)."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.position = 0

    def writable(self) -> bool:
        return True

    def write(self, b: Any) -> int:
        data = bytes(b)
        self.parts.append(data)
        self.position += len(data)
        return len(data)

    def tell(self) -> int:
        return self.position

    def take(self) -> bytes:
        out, self.parts = b"".join(self.parts), []
        return out


def _parquet(
    batches: Iterator[list[dict[str, Any]]], names: list[str], metadata: dict[str, str]
) -> Iterator[bytes]:
    sink = _Chunks()
    schema = arrow_schema(names).with_metadata(metadata)
    with pq.ParquetWriter(sink, schema) as writer:
        for batch in batches:
            writer.write_table(pa.Table.from_pylist(batch, schema=schema))
            yield sink.take()
    yield sink.take()


@router.get(
    "/campaigns/{campaign_id}/export",
    response_class=StreamingResponse,
    responses={
        **declare((404, "no such campaign")),
        200: {
            "content": {m: {} for m in MEDIA.values()},
            "description": "one row per run: draws and MECO summary",
        },
    },
)
def export_campaign(
    campaign_id: deps.CampaignId,
    eng: deps.EngineDep,
    format: Annotated[Literal["csv", "parquet", "json"], Query()] = "csv",
) -> StreamingResponse:
    """Every run of the campaign with its case's draws and MECO summary (units in names)."""
    row = deps.campaign_or_404(eng, campaign_id)
    paths = path_columns(eng, campaign_id)
    names = columns(paths)
    batches = rows(eng, campaign_id, row.n_cases, paths)
    metadata = definition_metadata(row.definition)
    body: Iterator[str] | Iterator[bytes] = (
        _parquet(batches, names, metadata)
        if format == "parquet"
        else _csv(batches, names)
        if format == "csv"
        else _json(batches)
    )
    name = f"campaign{campaign_id}.{format}"
    headers = {
        "Content-Disposition": f'attachment; filename="{name}"',
        DEFINITION_NAME_HEADER: metadata[DEFINITION_NAME_KEY],
        DEFINITION_HEADER: metadata[DEFINITION_KEY],
    }
    return StreamingResponse(body, media_type=MEDIA[format], headers=headers)
