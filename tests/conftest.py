"""Fixtures shared by every test directory: databases.

`pg_url` is a fresh PostgreSQL database on 127.0.0.1:5432 (trust auth), dropped after the
test; `db_url` runs a test once on a SQLite file and once on PostgreSQL. Without a server
the PostgreSQL variants are skipped, unless ASCENT_REQUIRE_POSTGRES=1 (CI sets it), which
turns a missing server into a failure.
"""

import os
import uuid
from collections.abc import Iterator

import pytest
import sqlalchemy as sa

import sim_core  # noqa: F401  (before anything imports numpy: it caps numpy's SIMD dispatch)

PG_ADMIN_URLS = (
    "postgresql+psycopg://postgres@127.0.0.1:5432/postgres",
    "postgresql+psycopg://root@127.0.0.1:5432/postgres",
)


def _pg_admin() -> sa.Engine | None:
    for url in PG_ADMIN_URLS:
        eng = sa.create_engine(url, isolation_level="AUTOCOMMIT")
        try:
            with eng.connect():
                return eng
        except Exception:  # noqa: BLE001 - try the next user
            eng.dispose()
    return None


@pytest.fixture
def pg_url() -> Iterator[str]:
    admin = _pg_admin()
    if admin is None:
        if os.environ.get("ASCENT_REQUIRE_POSTGRES") == "1":
            pytest.fail("no PostgreSQL at 127.0.0.1:5432 and ASCENT_REQUIRE_POSTGRES=1")
        pytest.skip("no PostgreSQL at 127.0.0.1:5432")
    name = f"ascent_test_{uuid.uuid4().hex[:12]}"
    with admin.connect() as c:
        c.exec_driver_sql(f'CREATE DATABASE "{name}"')
    try:
        yield admin.url.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as c:
            c.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
        admin.dispose()


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request: pytest.FixtureRequest, tmp_path) -> str:
    """A test's database: a SQLite file in tmp_path, or a fresh PostgreSQL database."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'ascent.db'}"
    return str(request.getfixturevalue("pg_url"))
