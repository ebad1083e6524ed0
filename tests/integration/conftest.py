"""Campaign integration tests: real SQLite files in tmp_path (and real PostgreSQL databases
for `db_store`), real pools, real signals."""

import os

# the poison methods of worker.faults, registered before any pool or worker module starts
os.environ["ASCENT_ENABLE_FAULT_METHODS"] = "1"

import pytest  # noqa: E402
from campaign_testlib import Store  # noqa: E402


@pytest.fixture
def store(tmp_path):
    s = Store(tmp_path)
    yield s
    s.engine.dispose()


@pytest.fixture
def db_store(tmp_path, db_url):
    """A store on SQLite and on PostgreSQL (the storage-relevant tests run on both)."""
    s = Store(tmp_path, db_url)
    yield s
    s.engine.dispose()


import worker.faults  # noqa: E402
import worker.methods  # noqa: E402

worker.methods.METHODS.update(worker.faults.FAULT_METHODS)
