"""Campaigns from submit to runnable: `enqueue_campaign` stores the definition alone (a submit
returns at once); `prepare_step` (a worker's job) then resolves what is slow to compute (the
nominal optimum an openloop run flies) and samples the cases in chunks.

Each chunk is one transaction that inserts its cases and their queued runs and advances
`campaigns.cases_ready`, and only if `cases_ready` is still what the sampler read (case k's
draws depend on (seed, k) only, so a chunk sampled twice is the same chunk). A worker killed
mid-sampling leaves the chunks it committed; the next one, here or elsewhere, goes on from
`cases_ready`. When the last case exists `prepared_at` is set; only then are the runs claimed
(the campaign stays `queued` until all its cases exist). A case that cannot be sampled (a draw
outside its field's range) fails the campaign with the reason in `status_reason`.

`create_campaign` does both at once (the CLI and the tests: the cases exist when it returns).
"""

import hashlib
import json
from dataclasses import dataclass
from datetime import timedelta
from typing import Any

import sqlalchemy as sa
from pydantic import ValidationError
from sqlalchemy.engine import Engine

from sim_core.sim.case import Case
from sim_core.uncertainty.dispersions import (
    SURVEY_LEVELS_SIGMA,
    VARIABLES,
    SampledCase,
    sample_case,
    survey_cases,
)
from worker import definitions
from worker.campaign import CampaignDefinition, definition_error
from worker.execution.faults import fault_point
from worker.settings import CHUNK_CASES
from worker.store import queue
from worker.store.db import DRAW_COLUMNS, Campaign, CaseRow, Run, finite_or_none, utcnow
from worker.store.states import ACTIVE_CAMPAIGNS, CampaignStatus, RunStatus


def n_cases_of(d: CampaignDefinition) -> int:
    """How many cases the campaign has: `cases`, or the survey's 27."""
    return len(SURVEY_LEVELS_SIGMA) ** 3 if d.kind == "survey" else d.cases


def sampled_cases(
    d: CampaignDefinition, start: int = 0, stop: int | None = None
) -> list[SampledCase]:
    """Cases start..stop-1 of the campaign: the survey's, or draws from (seed, index), about
    the definition's nominal case."""
    n = n_cases_of(d)
    stop = n if stop is None else min(stop, n)
    nominal = nominal_case(d)
    if d.kind == "survey":
        return survey_cases(d.dispersions, nominal)[start:stop]
    return [sample_case(d.dispersions, d.seed, i, n, nominal) for i in range(start, stop)]


def nominal_case(d: CampaignDefinition) -> Case | None:
    """The campaign's nominal case: its definition's (None: the thesis', `Case()`)."""
    if d.definition is None:  # never: validation resolves it
        return None
    return definitions.nominal_case(d.definition, d.definition_sha256)


def body_sha256(d: CampaignDefinition) -> str:
    """SHA-256 of the canonical JSON of a validated definition (sorted keys, no spaces): the
    body an Idempotency-Key is bound to."""
    text = json.dumps(d.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class KeyedCampaign:
    id: int
    status: str
    body_sha256: str | None


def campaign_for_key(
    engine: Engine, idempotency_key: str, ttl_s: float | None = None
) -> KeyedCampaign | None:
    """The campaign a submit with this key created, or None. With `ttl_s`, a key older than
    that is forgotten here (cleared on its campaign, so it can be used again)."""
    with engine.begin() as conn:
        row = conn.execute(
            sa.select(
                Campaign.id, Campaign.status, Campaign.body_sha256, Campaign.created_at
            ).where(Campaign.idempotency_key == idempotency_key)
        ).first()
        if row is None:
            return None
        if ttl_s is not None and row.created_at < utcnow() - timedelta(seconds=ttl_s):
            conn.execute(
                sa.update(Campaign).where(Campaign.id == row.id).values(idempotency_key=None)
            )
            return None
    return KeyedCampaign(int(row.id), row.status, row.body_sha256)


def enqueue_campaign(
    engine: Engine,
    d: CampaignDefinition,
    idempotency_key: str | None = None,
    ttl_s: float | None = None,
) -> tuple[KeyedCampaign, bool]:
    """Store a queued campaign without its cases (a worker samples them: `prepare_step`).
    Returns (the campaign, created); with a key already used, the key's campaign and False
    (the caller compares `body_sha256` with the new body's)."""
    digest = body_sha256(d)
    if idempotency_key is not None:
        found = campaign_for_key(engine, idempotency_key, ttl_s)
        if found is not None:
            return found, False
    now = utcnow()
    try:
        with engine.begin() as conn:
            cid = conn.execute(
                sa.insert(Campaign)
                .values(
                    name=d.name,
                    kind=d.kind,
                    seed=d.seed,
                    n_cases=n_cases_of(d),
                    definition=d.model_dump(mode="json"),
                    status=CampaignStatus.QUEUED.value,
                    idempotency_key=idempotency_key,
                    body_sha256=digest,
                    cases_ready=0,
                    created_at=now,
                    updated_at=now,
                )
                .returning(Campaign.id)
            ).scalar_one()
    except sa.exc.IntegrityError:
        if idempotency_key is None:
            raise
        return enqueue_campaign(engine, d, idempotency_key, ttl_s)  # a concurrent submit won
    return KeyedCampaign(int(cid), CampaignStatus.QUEUED.value, digest), True


def create_campaign(
    engine: Engine, d: CampaignDefinition, idempotency_key: str | None = None
) -> int:
    """Store a campaign and prepare it here (cases and runs exist on return); its id. With an
    idempotency key already used, the existing campaign's id."""
    found, _ = enqueue_campaign(engine, d, idempotency_key)
    while prepare_step(engine, found.id) is not None:
        pass
    return found.id


def resolve_settings(d: CampaignDefinition) -> CampaignDefinition:
    """Store the open-loop alpha table and MECO velocity the campaign flies: by default
    `openloop_controls` of the definition's nominal case, solved once here rather than in
    every pool process (and again after every pool rebuild); the stored definition then says
    exactly what was flown. ValueError if the definition's nominal case does not optimize."""
    s = d.settings
    if "openloop" not in d.methods or (s.alpha_table_deg and s.meco_velocity_fps):
        return d
    from worker.execution.methods import openloop_controls

    case = nominal_case(d) or Case()
    table, v_meco = openloop_controls(case, s, case.aero_tables())
    settings = s.model_copy(
        update={
            "alpha_table_deg": s.alpha_table_deg or table,
            "meco_velocity_fps": s.meco_velocity_fps or v_meco,
        }
    )
    return d.model_copy(update={"settings": settings})


def _case_row(cid: int, sc: SampledCase) -> dict[str, Any]:
    draws = {k: float(v) for k, v in sc.draws.items()}
    row: dict[str, Any] = {"campaign_id": cid, "case_index": sc.index}
    typed = {v: float(getattr(sc.case, v)) for v in VARIABLES} | draws  # the Case flown
    row.update({k: finite_or_none(typed.get(k)) for k in DRAW_COLUMNS})
    row["draws"] = {k: finite_or_none(v) for k, v in draws.items()}
    row["case"] = sc.case.model_dump(mode="json")
    return row


def unprepared_campaigns(engine: Engine, campaign_id: int | None = None) -> list[int]:
    """Ids of active campaigns whose cases are not all sampled yet, oldest first."""
    q = (
        sa.select(Campaign.id)
        .where(Campaign.status.in_(ACTIVE_CAMPAIGNS), Campaign.prepared_at.is_(None))
        .order_by(Campaign.id)
    )
    if campaign_id is not None:
        q = q.where(Campaign.id == campaign_id)
    with engine.begin() as conn:
        return [int(i) for (i,) in conn.execute(q).all()]


def _fail(engine: Engine, cid: int, reason: str) -> None:
    with engine.begin() as conn:
        queue.move_campaigns(
            conn,
            ACTIVE_CAMPAIGNS,
            CampaignStatus.FAILED,
            Campaign.id == cid,
            status_reason=reason[: queue.REASON_CHARS],
        )


def prepare_step(engine: Engine, cid: int, chunk: int = CHUNK_CASES) -> str | None:
    """One step of preparing campaign `cid`: resolve its settings, or sample and store one chunk
    of cases. Returns what it did (a status text), None when there is nothing (left) to do."""
    with engine.begin() as conn:
        row = conn.execute(
            sa.select(
                Campaign.status,
                Campaign.prepared_at,
                Campaign.cases_ready,
                Campaign.n_cases,
                Campaign.definition,
            ).where(Campaign.id == cid)
        ).first()
    if row is None or row.status not in ACTIVE_CAMPAIGNS or row.prepared_at is not None:
        return None
    d = CampaignDefinition.model_validate(row.definition)
    try:
        resolved = resolve_settings(d)
    except ValueError as exc:
        _fail(engine, cid, str(exc))
        return f"campaign {cid}: failed ({exc})"
    if resolved is not d:  # the nominal optimum (slow once, then cached): stored first
        with engine.begin() as conn:
            conn.execute(
                sa.update(Campaign)
                .where(Campaign.id == cid)
                .values(definition=resolved.model_dump(mode="json"))
            )
        return f"campaign {cid}: open-loop settings from the nominal optimum"
    start, n = int(row.cases_ready), int(row.n_cases)
    try:
        cases = sampled_cases(d, start, start + chunk)
    except ValidationError as exc:
        _fail(engine, cid, f"a case could not be sampled: {definition_error(exc)}")
        return f"campaign {cid}: failed (a case could not be sampled)"
    except ValueError as exc:
        _fail(engine, cid, f"a case could not be sampled: {exc}")
        return f"campaign {cid}: failed (a case could not be sampled)"
    stop = start + len(cases)
    now = utcnow()
    fault_point("before_cases_commit")
    with engine.begin() as conn:
        current = conn.execute(  # locks the row on PostgreSQL; SQLite: BEGIN IMMEDIATE
            sa.select(Campaign.cases_ready, Campaign.status)
            .where(Campaign.id == cid)
            .with_for_update()
        ).one()
        if current.cases_ready != start or current.status not in ACTIVE_CAMPAIGNS:
            return f"campaign {cid}: chunk at case {start} already stored by another worker"
        if cases:
            conn.execute(sa.insert(CaseRow), [_case_row(cid, sc) for sc in cases])
            conn.execute(
                sa.insert(Run),
                [
                    {
                        "campaign_id": cid,
                        "case_index": sc.index,
                        "method": m,
                        "status": RunStatus.QUEUED.value,
                        "attempt": 0,
                        "deaths": 0,
                        "errors": 0,
                    }
                    for sc in cases
                    for m in d.methods
                ],
            )
        done = stop >= n
        conn.execute(
            sa.update(Campaign)
            .where(Campaign.id == cid)
            .values(cases_ready=stop, updated_at=now, prepared_at=now if done else None)
        )
    fault_point("after_cases_chunk")
    return f"sampling campaign {cid}: {stop} of {n} cases"


LHS_EXTEND_REFUSED = (
    "campaign {id} uses Latin hypercube sampling (dispersions.sampling = lhs): its strata "
    "depend on the number of cases, so added cases would not make an LHS design; create a new "
    "campaign with more cases (or use sampling = random)"
)


class ExtendRefused(ValueError):
    """A campaign that cannot be extended (survey, Latin hypercube, cancelled, too large)."""

    def __init__(self, field: str, msg: str) -> None:
        super().__init__(msg)
        self.field = field


def extend_campaign(
    engine: Engine, campaign_id: int, more_cases: int, max_cases: int, sample: bool = True
) -> int:
    """Add cases k = n .. n + more_cases - 1 to a stored campaign and queue their runs; returns
    the new number of cases. Random draws depend only on (seed, k), so the extended campaign's
    cases are those of a campaign created that large from the start. The campaign goes back to
    being prepared (`prepared_at` cleared, `cases_ready` kept): with `sample` the new cases are
    sampled here, else a worker samples them (`prepare_step`, as after a submit).

    Refused (ExtendRefused) for a survey (its 27 cases are the whole design), for Latin
    hypercube sampling (the hypercube of n cases is not the first n rows of one of n + N:
    every stratum would change, so the cases flown would no longer be those of any LHS
    design), for a cancelled or failed campaign, past `max_cases`, and when case 0 of the
    larger campaign cannot be sampled (e.g. a by-index atmosphere folder with fewer profiles
    than cases: sim_core.uncertainty.atmosphere_profiles)."""
    if more_cases < 1:
        raise ExtendRefused("cases", "at least 1 more case")
    with engine.begin() as conn:
        row = conn.execute(
            sa.select(Campaign.status, Campaign.n_cases, Campaign.definition)
            .where(Campaign.id == campaign_id)
            .with_for_update()
        ).one()
        d = CampaignDefinition.model_validate(row.definition)
        if d.kind == "survey":
            raise ExtendRefused(
                "cases",
                f"campaign {campaign_id} is a survey: its 27 cases are "
                "the whole design; nothing to extend",
            )
        if d.dispersions.sampling == "lhs":
            raise ExtendRefused("cases", LHS_EXTEND_REFUSED.format(id=campaign_id))
        if row.status in (CampaignStatus.CANCELLED, CampaignStatus.FAILED):
            raise ExtendRefused("cases", f"campaign {campaign_id} is {row.status}")
        n, total = int(row.n_cases), int(row.n_cases) + more_cases
        try:  # the case limit of a new campaign that large (worker.campaign), and its case 0
            # (e.g. more cases than a by-index atmosphere folder has profiles)
            new = CampaignDefinition.model_validate(
                d.model_dump(mode="json") | {"cases": total}, context={"max_cases": max_cases}
            )
            check_first_case(new)
        except ValidationError as exc:
            raise ExtendRefused(
                "cases", f"{n} + {more_cases} cases: {definition_error(exc)}"
            ) from None
        except ValueError as exc:
            raise ExtendRefused("cases", f"{n} + {more_cases} cases: {exc}") from None
        conn.execute(
            sa.update(Campaign)
            .where(Campaign.id == campaign_id)
            .values(
                n_cases=total,
                definition=new.model_dump(mode="json"),
                prepared_at=None,
                updated_at=utcnow(),
            )
        )  # queued or running stays so; done has new cases to sample:
        queue.move_campaigns(
            conn, [CampaignStatus.DONE], CampaignStatus.QUEUED, Campaign.id == campaign_id
        )
    if sample:
        while prepare_step(engine, campaign_id) is not None:
            pass
    return total


def load_definition(engine: Engine, campaign_id: int) -> CampaignDefinition:
    """A stored campaign's definition (LookupError: unknown id)."""
    with engine.begin() as conn:
        raw = conn.execute(
            sa.select(Campaign.definition).where(Campaign.id == campaign_id)
        ).scalar_one_or_none()
    if raw is None:
        raise LookupError(f"no campaign {campaign_id}")
    return CampaignDefinition.model_validate(raw)


def load_case(engine: Engine, campaign_id: int, case_index: int) -> Case:
    """A stored case (NoResultFound: no such case)."""
    return Case.model_validate(queue.case_json(engine, campaign_id, case_index))


def check_first_case(d: CampaignDefinition) -> None:
    """Sample case 0 alone (milliseconds): a definition whose draws break the case model is
    refused at submit (ValidationError / ValueError) rather than failed later in the worker."""
    sampled_cases(d, 0, 1)
