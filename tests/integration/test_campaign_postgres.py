"""The same engine on PostgreSQL (claims with FOR UPDATE SKIP LOCKED), a fresh database per
test, dropped after; skipped when no server answers at 127.0.0.1:5432."""

import sqlalchemy as sa
from campaign_testlib import FAST_SETTINGS

from worker.campaign import make_definition
from worker.db import make_engine, upgrade_schema
from worker.engine import Worker, create_campaign
from worker.trajectory_log import read_mcap_summary


def test_campaign_on_postgres(pg_url, tmp_path):
    upgrade_schema(pg_url)
    engine = make_engine(pg_url)
    d = make_definition(cases=6, methods=["openloop"], seed=5, settings=FAST_SETTINGS)
    cid = create_campaign(engine, d, idempotency_key="k-1")
    assert create_campaign(engine, d, idempotency_key="k-1") == cid  # idempotent submit
    Worker(engine, tmp_path, workers=2, lease_s=30).run(cid)
    with engine.begin() as conn:
        rows = conn.execute(sa.text("SELECT status, attempt, mcap_path FROM runs")).all()
        status = conn.execute(sa.text("SELECT status FROM campaigns")).scalar_one()
    engine.dispose()
    assert status == "done" and len(rows) == 6
    for st, attempt, path in rows:
        assert st == "done" and attempt == 1
        assert read_mcap_summary(tmp_path / path) is not None
