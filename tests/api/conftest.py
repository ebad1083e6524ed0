"""Fixtures of the API tests: the app on a SQLite file in tmp_path, in-process (the ASGI
transport of Starlette's test client); real servers are in tests/servers.py."""

from collections.abc import Callable, Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.api.app import create_app
from worker.settings import Settings


@pytest.fixture
def make_client(tmp_path) -> Iterator[Callable[..., TestClient]]:
    """make_client(**settings) -> a client of a fresh app on tmp_path (server errors are
    responses, not raised, so a test sees the 500 a real client would)."""
    clients: list[TestClient] = []

    def make(**settings: Any) -> TestClient:
        s = Settings(data_dir=tmp_path / "data", **settings)
        c = TestClient(create_app(s), raise_server_exceptions=False)
        clients.append(c)
        return c

    yield make
    for c in clients:
        c.app.state.engine.dispose()


@pytest.fixture
def client(make_client) -> TestClient:
    return make_client()
