"""Stored campaigns with their runs counted: `ascent campaign list` and the API's views.

`list_campaigns(engine, status, limit, offset, newest_first)` gives a page of campaigns (all
of them without `limit`), `campaign_row(engine, id)` one campaign's row, and
`with_runs(engine, rows)` campaign rows with their runs per method and status, the wall times
of the done ones, the first start and the last finish; `campaign_with_runs(engine, id)` one
campaign so (the status poll: both queries in one read transaction). A listing costs one
query for the campaigns and one for all of their runs (grouped by campaign, method and
status), however many campaigns it holds.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from worker.store.db import Campaign, Run
from worker.store.states import RunStatus


@dataclass(frozen=True)
class ListedCampaign:
    """One campaign row and its runs."""

    row: Any  # the `campaigns` row
    counts: dict[str, dict[str, int]]  # {method: {status: runs}}, statuses without runs left out
    done_wall_time_s: dict[str, tuple[float, float]]  # {method: (mean, total)} of done runs
    first_started_at: datetime | None  # of any run
    last_finished_at: datetime | None

    def runs(self, status: str | None = None) -> int:
        """The number of its runs (of one status)."""
        return sum(n for c in self.counts.values() for s, n in c.items() if status in (None, s))


def campaign_row(engine: Engine, campaign_id: int) -> Any:
    """The `campaigns` row of one campaign, None if there is none."""
    with engine.begin() as conn:
        return conn.execute(sa.select(Campaign).where(Campaign.id == campaign_id)).first()


def campaign_with_runs(engine: Engine, campaign_id: int) -> ListedCampaign | None:
    """One campaign with its runs, None if there is none (two queries, one transaction)."""
    with engine.begin() as conn:
        row = conn.execute(sa.select(Campaign).where(Campaign.id == campaign_id)).first()
        if row is None:
            return None
        groups = conn.execute(_GROUPS.where(Run.campaign_id == campaign_id)).all()
    return _listed(row, list(groups))


def with_runs(engine: Engine, rows: Sequence[Any]) -> list[ListedCampaign]:
    """Campaign `rows` with their runs (one query)."""
    return _with_runs(engine, rows, [r.id for r in rows])


_GROUPS = sa.select(
    Run.campaign_id,
    Run.method,
    Run.status,
    sa.func.count(),
    sa.func.avg(Run.wall_time_s),
    sa.func.sum(Run.wall_time_s),
    sa.func.min(Run.started_at),
    sa.func.max(Run.finished_at),
).group_by(Run.campaign_id, Run.method, Run.status)


def _with_runs(engine: Engine, rows: Sequence[Any], ids: Any) -> list[ListedCampaign]:
    """`rows` with the runs of the campaigns `ids` (a list, or a select of campaign ids)."""
    with engine.begin() as conn:
        groups = conn.execute(_GROUPS.where(Run.campaign_id.in_(ids))).all()
    by_campaign: dict[int, list[Any]] = {}
    for g in groups:
        by_campaign.setdefault(g[0], []).append(g)
    return [_listed(r, by_campaign.get(r.id, [])) for r in rows]


def _listed(row: Any, groups: list[Any]) -> ListedCampaign:
    counts: dict[str, dict[str, int]] = {}
    walls: dict[str, tuple[float, float]] = {}
    for _, method, status, n, mean, total, _, _ in groups:
        counts.setdefault(method, {})[status] = int(n)
        if status == RunStatus.DONE.value:
            walls[method] = (mean, total)
    starts = [g[6] for g in groups if g[6] is not None]
    ends = [g[7] for g in groups if g[7] is not None]
    return ListedCampaign(
        row, counts, walls, min(starts) if starts else None, max(ends) if ends else None
    )


def list_campaigns(
    engine: Engine,
    status: str | None = None,
    limit: int | None = None,
    offset: int = 0,
    newest_first: bool = False,
) -> tuple[int, list[ListedCampaign]]:
    """(how many campaigns there are of `status` (None: all), the page of them from `offset`
    in id order, at most `limit`)."""
    where = [Campaign.status == status] if status else []
    order = Campaign.id.desc() if newest_first else Campaign.id
    with engine.begin() as conn:
        rows = conn.execute(
            sa.select(Campaign).where(*where).order_by(order).limit(limit).offset(offset)
        ).all()
        if limit is None and offset == 0:
            total = len(rows)
        else:
            count = sa.select(sa.func.count()).select_from(Campaign).where(*where)
            total = int(conn.execute(count).scalar_one())
    # a page: its ids; every campaign: a select of them (not thousands of parameters)
    ids = [r.id for r in rows] if limit is not None else sa.select(Campaign.id).where(*where)
    return total, _with_runs(engine, rows, ids)
