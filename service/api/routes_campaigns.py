"""Campaign routes: submit (idempotent), list, show (counts, progress, ETA, timings), cancel,
statistics, presets."""

from datetime import datetime
from pathlib import Path
from typing import Annotated, Any, cast

from fastapi import APIRouter, Depends, Header, HTTPException, Query, Request, Response
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError
from sqlalchemy.engine import Engine

from service.api import deps
from service.api.analysis_cache import cached
from service.api.problems import declare
from service.api.ratelimit import submit_rate_limit
from service.api.schemas import (
    CampaignCreated,
    CampaignLinks,
    CampaignOut,
    CampaignPage,
    CampaignStatusName,
    CampaignSubmit,
    StatsOut,
    VehicleOut,
    strict_submit,
)
from service.json_safe import finite
from worker import definitions
from worker.analysis.stats import method_stats, thesis_figures
from worker.campaign import PRESETS, CampaignDefinition, make_definition
from worker.execution.prepare import body_sha256, check_first_case, enqueue_campaign
from worker.store import listing, queue
from worker.store.db import utcnow
from worker.store.progress import eta_s, finished
from worker.store.states import ACTIVE_CAMPAIGNS, PENDING_RUN_STATUSES, CampaignStatus, RunStatus

router = APIRouter(tags=["campaigns"])
NOT_FOUND = declare((404, "no such campaign"))
IdempotencyKey = Annotated[
    str | None,
    Header(
        max_length=200,
        pattern=r"^[\x21-\x7e]+$",
        description="a retried submit with the same key and body returns the same "
        "campaign (200); the same key with another body is a 422 (IETF Idempotency-Key "
        "draft); keys are forgotten after ASCENT_IDEMPOTENCY_TTL_S",
    ),
]


def links(campaign_id: int) -> CampaignLinks:
    base = f"/api/v1/campaigns/{campaign_id}"
    return CampaignLinks(
        self=base,
        cases=f"{base}/cases",
        stats=f"{base}/stats",
        export=f"{base}/export?format=csv",
        cancel=f"{base}/cancel",
        dashboard=f"/campaigns/{campaign_id}",
    )


def campaign_out(listed: listing.ListedCampaign) -> CampaignOut:
    """The full view of one campaign (worker.store.listing)."""
    row, first, last = listed.row, listed.first_started_at, listed.last_finished_at
    counts = {m: dict(c) for m, c in listed.counts.items()}  # a copy: never-run runs added
    methods = list(row.definition.get("methods", []))
    timings = {
        m: {"mean_wall_time_s": mean, "total_wall_time_s": total}
        for m, (mean, total) in listed.done_wall_time_s.items()
    }
    active = row.status in ACTIVE_CAMPAIGNS
    never = row.n_cases - row.cases_ready if row.prepared_at is None and not active else 0
    for m in methods if never > 0 else ():  # cancelled (or failed) before these cases existed:
        per = counts.setdefault(m, {})  # their runs will never fly
        per[RunStatus.CANCELLED] = per.get(RunStatus.CANCELLED, 0) + never
    total = sum(sum(c.values()) for c in counts.values())
    fin = sum(finished(c) for c in counts.values())
    end: datetime = utcnow() if active or last is None else last
    elapsed = max(0.0, (end - first).total_seconds()) if first is not None else 0.0
    remaining = sum(sum(c.get(s, 0) for s in PENDING_RUN_STATUSES) for c in counts.values())
    sampling = active and row.prepared_at is None
    definition_name, definition_sha256 = definitions.stored(row.definition)
    if sampling:  # the runs of the cases not sampled yet count too
        total = row.n_cases * len(methods)
        remaining = total - fin
    return CampaignOut(
        id=row.id,
        name=row.name,
        kind=row.kind,
        seed=row.seed,
        n_cases=row.n_cases,
        status=row.status,
        methods=methods,
        cases_ready=row.cases_ready,
        sampling=sampling,
        status_reason=row.status_reason,
        created_at=deps.utc(row.created_at),
        updated_at=deps.utc(row.updated_at),
        definition=row.definition,
        definition_name=definition_name,
        definition_sha256=definition_sha256,
        counts={m: counts.get(m, {}) for m in methods},
        progress={
            "runs_total": total,
            "runs_finished": fin,
            "fraction": fin / total if total else 0.0,
            "eta_s": eta_s(remaining, fin, elapsed) if active or not remaining else None,
            "elapsed_s": elapsed,
        },
        timings={
            m: timings.get(m, {"mean_wall_time_s": None, "total_wall_time_s": None})
            for m in methods
        },
        links=links(row.id),
    )


def _body_error(exc: ValidationError, prefix: tuple[str, ...], note: str) -> Exception:
    return RequestValidationError(
        [
            {"loc": (*prefix, *e["loc"]), "msg": note + e["msg"], "type": e["type"]}
            for e in exc.errors()
        ]
    )


async def strict_body(request: Request) -> None:
    """The submit's body refused (422) where only a lax reading would take it (`"cases": true`
    is no number of cases): schemas.strict_submit."""
    try:
        strict_submit(await request.body())
    except ValidationError as exc:
        raise _body_error(exc, ("body",), "") from None


@router.get("/vehicles", response_model=list[VehicleOut])
def vehicles() -> list[dict[str, Any]]:
    """The shipped definitions a campaign's `vehicle` and `mission` may name, with their
    digest, headline numbers and the methods that fly them (another definition: inline)."""
    return [definitions.summary(name) for name in definitions.shipped_names()]


@router.get("/presets", response_model=dict[str, dict[str, Any]])
def presets() -> dict[str, dict[str, Any]]:
    """The preset definitions a submit starts from (the dashboard's form prefills from them)."""
    return {
        name: CampaignDefinition.model_construct(**cast(dict[str, Any], fields)).model_dump(
            mode="json"
        )
        for name, fields in PRESETS.items()
    }


def _profile_folder_refused(d: CampaignDefinition, root: Path | None) -> str | None:
    """Why the server may not read the campaign's atmosphere profile folder (None: it may or
    none is named): only folders below the setting `api_profile_root` (ASCENT_API_PROFILE_ROOT),
    so that a client cannot make the server read any folder it can name."""
    source = d.dispersions.atmosphere.source
    if source is None:
        return None
    if root is None:
        return (
            "the server reads no atmosphere profile folder named by a client unless its "
            "operator sets ASCENT_API_PROFILE_ROOT (the CLI reads any)"
        )
    if not Path(source.folder).is_relative_to(root.expanduser().resolve()):
        return f"a profile folder must lie below ASCENT_API_PROFILE_ROOT ({root})"
    return None


def _key_reused(key: str) -> Exception:
    return RequestValidationError(
        [
            {
                "loc": ("header", "idempotency-key"),
                "type": "idempotency_key_reused",
                "msg": f"Idempotency-Key {key!r} was already used with a different request body; "
                "use a new key for a new campaign",
            }
        ]
    )


@router.post(
    "/campaigns",
    status_code=201,
    response_model=CampaignCreated,
    responses={
        200: {"model": CampaignCreated, "description": "a retried submit (same key)"},
    }
    | declare(400, 413, 429),
    dependencies=[Depends(submit_rate_limit), Depends(strict_body)],
)
def submit_campaign(
    body: CampaignSubmit,
    response: Response,
    eng: deps.EngineDep,
    st: deps.SettingsDep,
    idempotency_key: IdempotencyKey = None,
) -> CampaignCreated:
    """Queue a campaign: the fields given over the preset, if one is named, over the
    definition's defaults (thesis chapter 5, as `ascent campaign run`). It answers at once:
    a worker samples the cases (the campaign is `queued`, `sampling`, until they all exist).
    With an `Idempotency-Key` already used with the same body, the campaign it created is
    returned (200); with another body, 422 naming the key."""
    given = {k: getattr(body, k) for k in body.model_fields_set if k != "preset"}
    if given and "name" not in given:
        given["name"] = ""  # another campaign than the preset's: not named after it
    try:
        d = make_definition(body.preset, max_cases=st.max_cases, **given)
    except ValidationError as exc:
        raise _body_error(exc, ("body",), "") from None
    refused = _profile_folder_refused(d, st.api_profile_root)
    if refused:
        raise RequestValidationError(
            [
                {
                    "loc": ("body", "dispersions", "atmosphere", "source", "folder"),
                    "msg": refused,
                    "type": "value_error",
                }
            ]
        )
    try:
        check_first_case(d)
    except ValidationError as exc:  # a draw outside its Case field's range
        raise _body_error(exc, ("body", "dispersions"), "a draw is out of range: ") from None
    except ValueError as exc:  # e.g. an atmosphere dispersion whose tables are not finite
        raise RequestValidationError(
            [
                {
                    "loc": ("body", "dispersions"),
                    "msg": f"draws give an invalid case: {exc}",
                    "type": "value_error",
                }
            ]
        ) from None
    found, created = enqueue_campaign(eng, d, idempotency_key, st.idempotency_ttl_s)
    if not created:
        assert idempotency_key is not None
        if found.body_sha256 is not None and found.body_sha256 != body_sha256(d):
            raise _key_reused(idempotency_key)
        response.status_code = 200  # (a campaign from before 0004 has no hash: a replay)
    return CampaignCreated(id=found.id, status=found.status, links=links(found.id))


@router.get("/campaigns", response_model=CampaignPage)
def list_campaigns(
    eng: deps.EngineDep,
    status: CampaignStatusName | None = None,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
    offset: Annotated[int, Query(ge=0, le=deps.MAX_ID)] = 0,
) -> CampaignPage:
    """Campaigns, newest first, optionally of one status."""
    n, listed = listing.list_campaigns(eng, status, limit, offset, newest_first=True)
    return CampaignPage(
        items=[campaign_out(c) for c in listed], total=n, limit=limit, offset=offset
    )


def campaign_view(eng: Engine, campaign_id: int) -> CampaignOut:
    """The full view of a stored campaign, or a 404 naming it."""
    listed = listing.campaign_with_runs(eng, campaign_id)
    if listed is None:
        raise HTTPException(404, f"no campaign {campaign_id}")
    return campaign_out(listed)


@router.get("/campaigns/{campaign_id}", response_model=CampaignOut, responses=NOT_FOUND)
async def get_campaign(campaign_id: deps.CampaignId, eng: deps.EngineDep) -> CampaignOut:
    """Status, runs per method and status, progress and ETA, wall times."""
    return await deps.read_in_thread(campaign_view, eng, campaign_id)


@router.post(
    "/campaigns/{campaign_id}/cancel",
    response_model=CampaignOut,
    responses=declare((404, "no such campaign"), (409, "already finished")),
)
def cancel_campaign(campaign_id: deps.CampaignId, eng: deps.EngineDep) -> CampaignOut:
    """Cancel: queued runs are never flown; runs in flight finish and are kept."""
    deps.campaign_or_404(eng, campaign_id)
    if not queue.cancel_campaign(eng, campaign_id):
        row = deps.campaign_or_404(eng, campaign_id)
        if row.status != CampaignStatus.CANCELLED:
            raise HTTPException(409, f"campaign {campaign_id} is {row.status}: nothing to cancel")
    return campaign_view(eng, campaign_id)


def stats_view(eng: Engine, campaign_id: int) -> dict[str, Any]:
    """The body of `campaign_stats`, computed once per state of the campaign's runs
    (service.api.analysis_cache): a poll between two finishes is one query. A campaign that
    does not exist has nothing cached: its computation is the 404."""
    return cached(eng, campaign_id, "stats", lambda: _stats_body(eng, campaign_id))


def _stats_body(eng: Engine, campaign_id: int) -> dict[str, Any]:
    row = deps.campaign_or_404(eng, campaign_id)
    thesis = thesis_figures(definitions.stored(row.definition)[1])
    stats = method_stats(eng, campaign_id)
    return {"methods": [finite(s.as_dict()) for s in stats], "thesis": thesis}


@router.get("/campaigns/{campaign_id}/stats", response_model=StatsOut, responses=NOT_FOUND)
async def campaign_stats(campaign_id: deps.CampaignId, eng: deps.EngineDep) -> Any:
    """The per-method table (worker.analysis.stats), next to the thesis' figures (for a
    campaign on the thesis definition)."""
    return await deps.read_in_thread(stats_view, eng, campaign_id)
