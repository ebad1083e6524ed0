"""Case and run routes: the cases of a campaign with their draws and runs, one run's result,
and its MCAP trajectory log (a file path rebuilt from the stored ids, never from the request)."""

import threading
from collections import OrderedDict
from pathlib import Path
from typing import Annotated, Any

import sqlalchemy as sa
from fastapi import APIRouter, HTTPException, Query
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse
from sqlalchemy.engine import Engine

from service.api import deps
from service.api.problems import declare
from service.api.schemas import CasePage, RunOut, RunStatusName
from service.json_safe import finite
from sim_core.uncertainty.parameters import REACHABLE
from worker.execution.methods import METHODS, known_methods
from worker.store.db import DRAW_COLUMNS, SUMMARY_COLUMNS, Campaign, CaseRow, Run
from worker.store.files import mcap_relpath
from worker.store.states import RunStatus

router = APIRouter(tags=["runs"])
NOT_FOUND = declare((404, "no such campaign, case or run"))
BRIEF = (
    "status",
    "attempt",
    "failure_reason",
    "end_reason",
    "injected_weight_lb",
    "perigee_altitude_nmi",
    "apogee_altitude_nmi",
    "in_target_box",
    "wall_time_s",
)


def _method_filter(method: str | None) -> str | None:
    if method is not None and method not in METHODS:
        raise RequestValidationError(
            [
                {
                    "loc": ("query", "method"),
                    "type": "enum",
                    "msg": f"unknown method {method[:64]!r}; known: {known_methods()}",
                }
            ]
        )
    return method


@router.get("/campaigns/{campaign_id}/cases", response_model=CasePage, responses=NOT_FOUND)
async def list_cases(
    campaign_id: deps.CampaignId,
    eng: deps.EngineDep,
    method: Annotated[str | None, Query(max_length=64)] = None,
    status: RunStatusName | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=deps.MAX_ID)] = 0,
) -> Any:
    """Cases in index order with their draws (the typed columns, then every dispersed path;
    units in names) and their runs; with `method`
    and/or `status`, only the cases with such a run, and only those runs."""
    _method_filter(method)
    return await deps.read_in_thread(_case_page, eng, campaign_id, method, status, limit, offset)


def _case_page(
    eng: Engine, campaign_id: int, method: str | None, status: str | None, limit: int, offset: int
) -> dict[str, Any]:
    """The page of `list_cases`, in one read transaction (its non-finite floats are written as
    null by the response model's serializer: pydantic's `ser_json_inf_nan`)."""
    where = [Run.campaign_id == campaign_id]
    if method:
        where.append(Run.method == method)
    if status:
        where.append(Run.status == status)
    with eng.begin() as conn:
        created = conn.execute(
            sa.select(Campaign.created_at).where(Campaign.id == campaign_id)
        ).scalar_one_or_none()
        if created is None:
            raise HTTPException(404, f"no campaign {campaign_id}")
        indices = sa.select(Run.case_index).where(*where).distinct()
        total = conn.execute(sa.select(sa.func.count()).select_from(indices.subquery()))
        n = int(total.scalar_one())
        page = tuple(
            i
            for (i,) in conn.execute(
                indices.order_by(Run.case_index).limit(limit).offset(offset)
            ).all()
        )
        key = (str(eng.url), campaign_id, created, page)
        draws = _draws.get(key)
        if draws is None:
            draws = _case_draws(conn, campaign_id, page)
            _draws.put(key, draws)
        runs = conn.execute(
            sa.select(Run.case_index, Run.method, *(getattr(Run, c) for c in BRIEF)).where(
                *where, Run.case_index.in_(page)
            )
        ).all()
    by_case: dict[int, dict[str, Any]] = {i: {} for i in page}
    for r in runs:
        by_case[r.case_index][r.method] = dict(zip(BRIEF, r[2:], strict=True))
    return {
        "items": [{"case_index": i, "draws": d, "runs": by_case[i]} for i, d in draws],
        "total": n,
        "limit": limit,
        "offset": offset,
    }


def _case_draws(
    conn: sa.Connection, campaign_id: int, page: tuple[int, ...]
) -> list[tuple[int, dict[str, float | None]]]:
    """[(case index, its draws: the typed columns, then every dispersed path)] of the cases
    `page`, in index order."""
    rows = conn.execute(
        sa.select(CaseRow.case_index, CaseRow.draws, *(getattr(CaseRow, c) for c in DRAW_COLUMNS))
        .where(CaseRow.campaign_id == campaign_id, CaseRow.case_index.in_(page))
        .order_by(CaseRow.case_index)
    ).all()
    return [(c[0], dict(zip(DRAW_COLUMNS, c[2:], strict=True)) | _paths(c[1])) for c in rows]


class _DrawsCache:
    """Pages of case draws, the latest `entries`: a case's draws never change once sampled
    (worker.execution.prepare inserts them, nothing updates them), so a poll of the same page
    reads only its runs. Keyed on the database, the campaign and its creation time (another
    database at the same URL is another key) and the page's case indices."""

    def __init__(self, entries: int) -> None:
        self.entries = entries
        self._pages: OrderedDict[Any, list[tuple[int, dict[str, float | None]]]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Any) -> list[tuple[int, dict[str, float | None]]] | None:
        with self._lock:
            if key in self._pages:
                self._pages.move_to_end(key)
            return self._pages.get(key)

    def put(self, key: Any, draws: list[tuple[int, dict[str, float | None]]]) -> None:
        with self._lock:
            self._pages[key] = draws
            while len(self._pages) > self.entries:
                self._pages.popitem(last=False)


_draws = _DrawsCache(64)


def _paths(draws: dict[str, float | None] | None) -> dict[str, float | None]:
    """A case's stored draws under their paths (sim_core.uncertainty.parameters)."""
    return {p: v for k, v in (draws or {}).items() if (p := REACHABLE.stored_name(k))}


def _run_row(eng: Engine, campaign_id: int, case_index: int, method: str) -> Any:
    deps.campaign_or_404(eng, campaign_id)
    deps.known_method(method)
    with eng.begin() as conn:
        row = conn.execute(
            sa.select(Run).where(
                Run.campaign_id == campaign_id, Run.case_index == case_index, Run.method == method
            )
        ).first()
    if row is None:
        raise HTTPException(
            404, f"campaign {campaign_id} has no run of case {case_index} with method {method}"
        )
    return row


def _run_path(campaign_id: int, case_index: int, method: str) -> str:
    return f"/api/v1/campaigns/{campaign_id}/cases/{case_index}/runs/{method}"


@router.get(
    "/campaigns/{campaign_id}/cases/{case_index}/runs/{method}",
    response_model=RunOut,
    responses=NOT_FOUND,
)
def get_run(
    campaign_id: deps.CampaignId,
    case_index: deps.CaseIndex,
    method: deps.MethodName,
    eng: deps.EngineDep,
) -> Any:
    """One run: status, attempt, failure reason, MECO summary, method details."""
    r = _run_row(eng, campaign_id, case_index, method)
    done = r.status == RunStatus.DONE.value
    base = _run_path(campaign_id, case_index, method)
    return finite(
        {
            "campaign_id": r.campaign_id,
            "case_index": r.case_index,
            "method": r.method,
            "status": r.status,
            "attempt": r.attempt,
            "failure_reason": r.failure_reason,
            "wall_time_s": r.wall_time_s,
            "started_at": deps.utc(r.started_at),
            "finished_at": deps.utc(r.finished_at),
            "summary": {c: getattr(r, c) for c in SUMMARY_COLUMNS} if done else None,
            "details": r.details,
            "links": {"self": base, "trajectory": f"{base}/trajectory.mcap" if done else None},
        }
    )


@router.get(
    "/campaigns/{campaign_id}/cases/{case_index}/runs/{method}/trajectory.mcap",
    response_class=FileResponse,
    responses=NOT_FOUND
    | {
        200: {
            "content": {"application/octet-stream": {}},
            "description": "the run's MCAP log (Foxglove opens it)",
        }
    },
)
def get_trajectory(
    campaign_id: deps.CampaignId,
    case_index: deps.CaseIndex,
    method: deps.MethodName,
    eng: deps.EngineDep,
    st: deps.SettingsDep,
) -> FileResponse:
    """The run's MCAP log, streamed from the data directory."""
    r = _run_row(eng, campaign_id, case_index, method)
    if r.status != RunStatus.DONE.value or not r.mcap_path:
        raise HTTPException(
            404, f"run of case {case_index} with {method} is {r.status}: no trajectory yet"
        )
    rel = mcap_relpath(r.campaign_id, r.case_index, r.method, r.attempt)  # stored ids only
    root = Path(st.data_dir).resolve()
    path = (root / rel).resolve()
    if rel != r.mcap_path or not path.is_relative_to(root) or not path.is_file():
        raise HTTPException(404, f"trajectory file of case {case_index} with {method} missing")
    name = f"campaign{campaign_id}_case{case_index}_{method}.mcap"
    return FileResponse(path, media_type="application/octet-stream", filename=name)
