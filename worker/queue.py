"""Every claim, lease and finish statement of the run queue, in one place (procrastinate-style).

The database is the source of truth. A run moves queued -> running (a claim: attempt + 1, a
lease owner and expiry) -> done | failed | timeout, or back to queued when its worker was lost
or it raised an unexpected error with attempts left. The attempt number is the fencing token:
a result counts only if the row is still `running` at the same attempt and owner
(`UPDATE ... WHERE id = ? AND attempt = ? AND lease_owner = ? AND status = 'running'`), so a
worker that was paused past its lease and resumed cannot overwrite the run's new attempt.

Claims run in one `BEGIN IMMEDIATE` transaction on SQLite (see worker.db) and with
`FOR UPDATE SKIP LOCKED` on PostgreSQL; each claimed row is re-checked by its UPDATE's
rowcount, so two workers never hold one run.
"""

import os
import socket
import uuid
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from worker.db import (
    TERMINAL_RUN_STATUSES,
    Campaign,
    CampaignStatus,
    CaseRow,
    Run,
    RunStatus,
    utcnow,
)

_HOST = socket.gethostname()
ACTIVE_CAMPAIGNS = (CampaignStatus.QUEUED.value, CampaignStatus.RUNNING.value)


def new_owner() -> str:
    """A lease owner id: host, pid and a random part (`host:pid:hex`)."""
    return f"{_HOST}:{os.getpid()}:{uuid.uuid4().hex[:8]}"


def owner_is_dead(owner: str | None) -> bool:
    """True if `owner` is a process on this host that no longer exists (its lease can go)."""
    if not owner:
        return True
    parts = owner.rsplit(":", 2)
    if len(parts) != 3 or parts[0] != _HOST:
        return False
    try:
        pid = int(parts[1])
    except ValueError:
        return False
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


@dataclass(frozen=True)
class Claim:
    """A run held by this worker at `attempt` (the fencing token of its result)."""

    run_id: int
    campaign_id: int
    case_index: int
    method: str
    attempt: int
    deaths: int
    errors: int = 0


def _lease_until(lease_s: float) -> datetime:
    return utcnow() + timedelta(seconds=lease_s)


def claim_runs(
    engine: Engine, owner: str, limit: int, lease_s: float, campaign_id: int | None = None
) -> list[Claim]:
    """Claim up to `limit` queued runs (suspects first: runs whose worker died) for `owner`."""
    if limit <= 0:
        return []
    claims: list[Claim] = []
    with engine.begin() as conn:
        q = (
            sa.select(
                Run.id,
                Run.campaign_id,
                Run.case_index,
                Run.method,
                Run.attempt,
                Run.deaths,
                Run.errors,
            )
            .join(Campaign, Campaign.id == Run.campaign_id)
            .where(
                Run.status == RunStatus.QUEUED.value,
                Campaign.status.in_(ACTIVE_CAMPAIGNS),
                Campaign.prepared_at.is_not(None),
            )  # every case sampled (worker.prepare)
            .order_by(Run.deaths.desc(), Run.campaign_id, Run.id)
            .limit(limit)
            .with_for_update(skip_locked=True, of=Run)
        )
        if campaign_id is not None:
            q = q.where(Run.campaign_id == campaign_id)
        rows = conn.execute(q).all()
        now = utcnow()
        for r in rows:
            res = conn.execute(
                sa.update(Run)
                .where(
                    Run.id == r.id, Run.status == RunStatus.QUEUED.value, Run.attempt == r.attempt
                )
                .values(
                    status=RunStatus.RUNNING.value,
                    attempt=r.attempt + 1,
                    lease_owner=owner,
                    lease_expires_at=_lease_until(lease_s),
                    started_at=now,
                    finished_at=None,
                )
            )
            if res.rowcount == 1:
                claims.append(
                    Claim(
                        r.id,
                        r.campaign_id,
                        r.case_index,
                        r.method,
                        r.attempt + 1,
                        r.deaths,
                        r.errors,
                    )
                )
        started = {c.campaign_id for c in claims}
        if started:
            conn.execute(
                sa.update(Campaign)
                .where(Campaign.id.in_(started), Campaign.status == CampaignStatus.QUEUED.value)
                .values(status=CampaignStatus.RUNNING.value, updated_at=now)
            )
    return claims


def heartbeat(engine: Engine, owner: str, claims: list[Claim], lease_s: float) -> set[int]:
    """Extend the leases of `claims`; returns the run ids this owner still holds."""
    if not claims:
        return set()
    held: set[int] = set()
    with engine.begin() as conn:
        for c in claims:
            res = conn.execute(
                sa.update(Run)
                .where(*_current(c, owner))
                .values(lease_expires_at=_lease_until(lease_s))
            )
            if res.rowcount == 1:
                held.add(c.run_id)
    return held


def _current(c: Claim, owner: str) -> tuple[Any, ...]:
    return (
        Run.id == c.run_id,
        Run.attempt == c.attempt,
        Run.lease_owner == owner,
        Run.status == RunStatus.RUNNING.value,
    )


def finish_done(engine: Engine, c: Claim, owner: str, values: dict[str, Any]) -> bool:
    """Record a result (summary columns, wall_time_s, mcap_path, details) if `c` is still the
    current attempt; False: the result is stale and was refused."""
    with engine.begin() as conn:
        res = conn.execute(
            sa.update(Run)
            .where(*_current(c, owner))
            .values(
                status=RunStatus.DONE.value,
                finished_at=utcnow(),
                lease_owner=None,
                lease_expires_at=None,
                failure_reason=None,
                **values,
            )
        )
        return res.rowcount == 1


def finish_failed(
    engine: Engine,
    c: Claim,
    owner: str,
    reason: str,
    status: RunStatus = RunStatus.FAILED,
    wall_time_s: float | None = None,
) -> bool:
    """A final failure (failed or timeout) with its reason; False if `c` is stale."""
    with engine.begin() as conn:
        res = conn.execute(
            sa.update(Run)
            .where(*_current(c, owner))
            .values(
                status=status.value,
                finished_at=utcnow(),
                lease_owner=None,
                lease_expires_at=None,
                failure_reason=reason[:4000],
                wall_time_s=wall_time_s,
            )
        )
        return res.rowcount == 1


def retry_or_fail(
    engine: Engine, c: Claim, owner: str, reason: str, max_attempts: int, died: bool
) -> str | None:
    """Back to the queue, or failed once the attempts are used up.

    `died`: the process running it died (counted in `deaths`; failed after `max_attempts`
    deaths with "worker died N times"); else an unexpected error (failed after
    `max_attempts` attempts). Returns the new status, None if `c` was stale.
    """
    deaths = c.deaths + 1 if died else c.deaths
    errors = c.errors if died else c.errors + 1
    if died:
        final = deaths >= max_attempts
        reason = f"worker died {deaths} times (last: {reason})"
    else:
        final = errors >= max_attempts
        reason = f"{reason} (error on attempt {c.attempt}; {errors} of {max_attempts} allowed)"
    status = RunStatus.FAILED if final else RunStatus.QUEUED
    with engine.begin() as conn:
        res = conn.execute(
            sa.update(Run)
            .where(*_current(c, owner))
            .values(
                status=status.value,
                deaths=deaths,
                errors=errors,
                lease_owner=None,
                lease_expires_at=None,
                failure_reason=reason[:4000],
                finished_at=utcnow() if final else None,
            )
        )
        return status.value if res.rowcount == 1 else None


def release(engine: Engine, c: Claim, owner: str) -> bool:
    """Give a run back to the queue uncharged (this worker stops, or killed it as a bystander)."""
    with engine.begin() as conn:
        res = conn.execute(
            sa.update(Run)
            .where(*_current(c, owner))
            .values(status=RunStatus.QUEUED.value, lease_owner=None, lease_expires_at=None)
        )
        return res.rowcount == 1


def requeue_lost(engine: Engine) -> int:
    """Re-queue the runs of lost workers: an expired lease, or an owner process on this host
    that is gone. Each counts as a death; after `max_attempts` deaths the run is failed."""
    now = utcnow()
    n = 0
    with engine.begin() as conn:
        rows = conn.execute(
            sa.select(
                Run.id,
                Run.attempt,
                Run.deaths,
                Run.lease_owner,
                Run.lease_expires_at,
                Campaign.definition,
            )
            .join(Campaign, Campaign.id == Run.campaign_id)
            .where(Run.status == RunStatus.RUNNING.value)
        ).all()
        for r in rows:
            expired = r.lease_expires_at is None or r.lease_expires_at < now
            if not (expired or owner_is_dead(r.lease_owner)):
                continue
            max_attempts = int((r.definition or {}).get("max_attempts", 3))
            deaths = r.deaths + 1
            final = deaths >= max_attempts
            why = "lease expired" if expired else "worker process gone"
            res = conn.execute(
                sa.update(Run)
                .where(
                    Run.id == r.id, Run.attempt == r.attempt, Run.status == RunStatus.RUNNING.value
                )
                .values(
                    status=(RunStatus.FAILED if final else RunStatus.QUEUED).value,
                    deaths=deaths,
                    lease_owner=None,
                    lease_expires_at=None,
                    failure_reason=f"worker died {deaths} times (last: {why}, "
                    f"owner {r.lease_owner})",
                    finished_at=now if final else None,
                )
            )
            n += res.rowcount
        _cancel_requeued(conn)
    return n


def _cancel_requeued(conn: sa.Connection) -> None:
    """Runs of a cancelled campaign that went back to the queue (a lost worker, a released
    claim, a retried error) are cancelled too, not left queued forever."""
    cancelled = sa.select(Campaign.id).where(Campaign.status == CampaignStatus.CANCELLED.value)
    conn.execute(
        sa.update(Run)
        .where(Run.status == RunStatus.QUEUED.value, Run.campaign_id.in_(cancelled))
        .values(status=RunStatus.CANCELLED.value, finished_at=utcnow())
    )


def pending_count(engine: Engine, campaign_id: int | None = None) -> int:
    """Runs queued or running (of one campaign or of all active ones)."""
    with engine.begin() as conn:
        q = (
            sa.select(sa.func.count())
            .select_from(Run)
            .join(Campaign, Campaign.id == Run.campaign_id)
            .where(
                Run.status.in_((RunStatus.QUEUED.value, RunStatus.RUNNING.value)),
                Campaign.status.in_(ACTIVE_CAMPAIGNS),
            )
        )
        if campaign_id is not None:
            q = q.where(Run.campaign_id == campaign_id)
        return int(conn.execute(q).scalar_one())


def work_waiting(engine: Engine) -> bool:
    """True if a run waits for a worker or an active campaign's cases are not all sampled
    (two indexed EXISTS queries: cheap however many runs are stored)."""
    queued_run = (
        sa.select(Run.id)
        .join(Campaign, Campaign.id == Run.campaign_id)
        .where(Run.status == RunStatus.QUEUED.value, Campaign.status.in_(ACTIVE_CAMPAIGNS))
        .limit(1)
    )
    unprepared = (
        sa.select(Campaign.id)
        .where(Campaign.status.in_(ACTIVE_CAMPAIGNS), Campaign.prepared_at.is_(None))
        .limit(1)
    )
    with engine.begin() as conn:
        return (
            conn.execute(queued_run).first() is not None
            or conn.execute(unprepared).first() is not None
        )


def complete_campaigns(engine: Engine, campaign_ids: set[int] | None = None) -> list[int]:
    """Mark active campaigns whose runs are all terminal as done; returns their ids."""
    finished: list[int] = []
    with engine.begin() as conn:
        q = sa.select(Campaign.id).where(
            Campaign.status.in_(ACTIVE_CAMPAIGNS), Campaign.prepared_at.is_not(None)
        )
        if campaign_ids is not None:
            q = q.where(Campaign.id.in_(campaign_ids))
        for (cid,) in conn.execute(q).all():
            open_runs = conn.execute(
                sa.select(sa.func.count())
                .select_from(Run)
                .where(
                    Run.campaign_id == cid,
                    Run.status.not_in([s.value for s in TERMINAL_RUN_STATUSES]),
                )
            ).scalar_one()
            if open_runs == 0:
                conn.execute(
                    sa.update(Campaign)
                    .where(Campaign.id == cid)
                    .values(status=CampaignStatus.DONE.value, updated_at=utcnow())
                )
                finished.append(cid)
    return finished


def requeue_campaign(engine: Engine, campaign_id: int) -> None:
    """Make a campaign active again (resume): status running, done campaigns untouched."""
    with engine.begin() as conn:
        conn.execute(
            sa.update(Campaign)
            .where(
                Campaign.id == campaign_id,
                Campaign.status.in_((CampaignStatus.QUEUED.value, CampaignStatus.FAILED.value)),
            )
            .values(status=CampaignStatus.RUNNING.value, updated_at=utcnow())
        )


def case_json(engine: Engine, campaign_id: int, case_index: int) -> dict[str, Any]:
    with engine.begin() as conn:
        return dict(
            conn.execute(
                sa.select(CaseRow.case).where(
                    CaseRow.campaign_id == campaign_id, CaseRow.case_index == case_index
                )
            ).scalar_one()
        )


def cancel_campaign(engine: Engine, campaign_id: int) -> bool:
    """Cancel an active campaign: status cancelled, its queued runs cancelled (never claimed
    again). Runs already flying finish and are recorded; the campaign stays cancelled
    (`complete_campaigns` and claims only touch active campaigns). False if not active."""
    with engine.begin() as conn:
        res = conn.execute(
            sa.update(Campaign)
            .where(Campaign.id == campaign_id, Campaign.status.in_(ACTIVE_CAMPAIGNS))
            .values(status=CampaignStatus.CANCELLED.value, updated_at=utcnow())
        )
        if res.rowcount != 1:
            return False
        _cancel_requeued(conn)
    return True
