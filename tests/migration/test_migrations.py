"""R13: the schema comes from the Alembic migrations; they build what the models describe, and
upgrade / downgrade / upgrade again works on SQLite and PostgreSQL with data surviving a
downgrade-one / upgrade-one."""

from datetime import datetime

import sqlalchemy as sa
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from worker.db import Base, downgrade_schema, make_engine, upgrade_schema


def _diffs(url: str) -> list:
    eng = make_engine(url)
    try:
        with eng.connect() as conn:
            return compare_metadata(MigrationContext.configure(conn), Base.metadata)
    finally:
        eng.dispose()


def _tables(url: str) -> set[str]:
    eng = make_engine(url)
    try:
        return set(sa.inspect(eng).get_table_names()) - {"alembic_version"}
    finally:
        eng.dispose()


def _seed_rows(url: str) -> None:
    eng = make_engine(url)
    now = datetime(2026, 1, 1)
    with eng.begin() as c:
        c.execute(sa.text(
            "INSERT INTO campaigns (id, name, kind, seed, n_cases, definition, status, "
            "created_at, updated_at) VALUES (1, 'm', 'dispersion', 3, 1, '{}', 'queued', :t, :t)"
        ), {"t": now})  # fmt: skip
        c.execute(sa.text(
            "INSERT INTO cases (campaign_id, case_index, altitude_gd_ft, draws, \"case\") "
            "VALUES (1, 0, 150000.5, '{}', '{}')"
        ))  # fmt: skip
    eng.dispose()


def test_upgrade_head_builds_the_models_schema(db_url):
    upgrade_schema(db_url)
    assert _diffs(db_url) == []
    assert _tables(db_url) == {"campaigns", "cases", "runs"}


def test_upgrade_downgrade_upgrade_keeps_data(db_url):
    upgrade_schema(db_url)
    _seed_rows(db_url)
    downgrade_schema(db_url, "0001")  # drops runs; campaigns and cases stay
    assert _tables(db_url) == {"campaigns", "cases"}
    upgrade_schema(db_url)
    eng = make_engine(db_url)
    with eng.begin() as c:
        assert c.execute(sa.text("SELECT altitude_gd_ft FROM cases")).scalar_one() == 150000.5
        assert c.execute(sa.text("SELECT seed FROM campaigns")).scalar_one() == 3
    eng.dispose()
    assert _diffs(db_url) == []
    downgrade_schema(db_url, "base")
    assert _tables(db_url) == set()
    upgrade_schema(db_url)
    assert _diffs(db_url) == []


def test_run_errors_column_downgrade_upgrade_keeps_runs(db_url):
    """0003 (runs.errors) down and up again: the run rows survive, errors restart at 0."""
    upgrade_schema(db_url)
    _seed_rows(db_url)
    eng = make_engine(db_url)
    with eng.begin() as c:
        c.execute(sa.text(
            "INSERT INTO runs (campaign_id, case_index, method, status, attempt, deaths, errors) "
            "VALUES (1, 0, 'pc', 'failed', 4, 1, 3)"
        ))  # fmt: skip
    downgrade_schema(db_url, "0002")
    upgrade_schema(db_url)
    with eng.begin() as c:
        row = c.execute(sa.text("SELECT method, attempt, deaths, errors FROM runs")).one()
    eng.dispose()
    assert tuple(row) == ("pc", 4, 1, 0)
    assert _diffs(db_url) == []
