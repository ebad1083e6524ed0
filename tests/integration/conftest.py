"""Campaign integration tests: real SQLite files in tmp_path (and real PostgreSQL databases
for the tests marked `ON_BOTH_DATABASES`), real pools, real signals."""

import os

# the poison methods of worker.faults, registered before any pool or worker module starts
os.environ["ASCENT_ENABLE_FAULT_METHODS"] = "1"

import pytest  # noqa: E402
from campaign_testlib import Store  # noqa: E402


@pytest.fixture
def store(request, tmp_path):
    """A store on a SQLite file; parametrized with `ON_BOTH_DATABASES`, also on a fresh
    PostgreSQL database (the storage-relevant tests)."""
    db = getattr(request, "param", "sqlite")
    s = Store(tmp_path, None if db == "sqlite" else request.getfixturevalue("pg_url"))
    yield s
    s.engine.dispose()


import worker.methods  # noqa: E402

worker.methods.register_fault_methods()  # if another test directory imported it earlier
