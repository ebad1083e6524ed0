"""A campaign's progress: runs per method and status, and the ETA at the rate so far.

Shared by `ascent campaign run` (progress lines on stderr) and the API (`GET
/api/v1/campaigns/{id}`): one count query, one ETA rule.
"""

from datetime import datetime

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from worker.store.db import Campaign, Run
from worker.store.states import TERMINAL_RUN_STATUSES

FINISHED_STATUSES = frozenset(s.value for s in TERMINAL_RUN_STATUSES)


def method_counts(engine: Engine, campaign_id: int) -> dict[str, dict[str, int]]:
    """{method: {status: number of runs}} of one campaign (statuses with no run left out)."""
    out: dict[str, dict[str, int]] = {}
    with engine.begin() as conn:
        rows = conn.execute(
            sa.select(Run.method, Run.status, sa.func.count())
            .where(Run.campaign_id == campaign_id)
            .group_by(Run.method, Run.status)
        ).all()
    for method, status, n in rows:
        out.setdefault(method, {})[status] = int(n)
    return out


def finished_runs(engine: Engine, campaign_id: int) -> tuple[int, datetime | None]:
    """(runs of the campaign in a final status, the latest finish time): what changes when a
    run finishes (the dashboard's plot versions)."""
    with engine.connect() as conn:
        n, last = conn.execute(
            sa.select(sa.func.count(), sa.func.max(Run.finished_at)).where(
                Run.campaign_id == campaign_id, Run.status.in_(sorted(FINISHED_STATUSES))
            )
        ).one()
    return int(n), last


def runs_version(engine: Engine, campaign_id: int) -> str:
    """'<cases>-<finished runs>-<latest finish>': changes when a run finishes or cases are
    added (the key of the caches of a campaign's analyses and plots; 'None-0-none' for a
    campaign that does not exist). One query."""
    n_cases = sa.select(Campaign.n_cases).where(Campaign.id == campaign_id).scalar_subquery()
    with engine.connect() as conn:
        cases, n, last = conn.execute(
            sa.select(n_cases, sa.func.count(), sa.func.max(Run.finished_at)).where(
                Run.campaign_id == campaign_id, Run.status.in_(sorted(FINISHED_STATUSES))
            )
        ).one()
    return f"{cases}-{n}-{last.isoformat() if last else 'none'}"


def finished(counts: dict[str, int]) -> int:
    """Runs of one method's `counts` in a final status (done, failed, timeout, cancelled)."""
    return sum(n for s, n in counts.items() if s in FINISHED_STATUSES)


def eta_s(remaining: int, finished_in_window: int, window_s: float) -> float | None:
    """Time to finish `remaining` runs [s] at the rate of the `finished_in_window` runs of the
    last `window_s` seconds; 0 when nothing remains, None before the first run finished."""
    if remaining <= 0:
        return 0.0
    if finished_in_window <= 0 or window_s <= 0.0:
        return None
    return remaining * window_s / finished_in_window
