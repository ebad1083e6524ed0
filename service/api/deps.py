"""What routes share: the app's engine and settings, bounded id parameters, UTC times.

The engine and settings dependencies are coroutines: they only read `app.state`, and a plain
function would cost every request a hop to the threadpool and back for each of them.

The polled routes (a campaign's status, cases and stats) are coroutines that hand their
database work to `read_in_thread`: one hop per request, and at most READ_THREADS of them at
once, in the order they came. One API process runs one thread of Python at a time (the GIL),
so more threads add no throughput, only contention for it: with 32 closed-loop pollers on
the default 40 threads, some polls waited several times the median, with 4 they all wait
about the same.
"""

from collections.abc import Callable
from datetime import UTC, datetime
from functools import partial
from typing import Annotated, Any, TypeVar

import anyio
from anyio.lowlevel import RunVar
from fastapi import Depends, HTTPException, Path, Request
from sqlalchemy.engine import Engine

from worker.execution.methods import METHODS, known_methods
from worker.settings import Settings
from worker.store.listing import campaign_row

MAX_ID = 2**31 - 1  # ids and indices are 32-bit integer columns
CampaignId = Annotated[int, Path(ge=1, le=MAX_ID, description="campaign id")]
CaseIndex = Annotated[int, Path(ge=0, le=MAX_ID, description="case index (0-based)")]
MethodName = Annotated[str, Path(max_length=64, description="method name, e.g. openloop")]


READ_METHODS = frozenset({"GET", "HEAD"})
READ_THREADS = 4  # threads running the polled routes' database work at once
T = TypeVar("T")
_reads: RunVar[anyio.CapacityLimiter] = RunVar("ascent_read_threads")  # one per event loop


async def read_in_thread(fn: Callable[..., T], *args: Any) -> T:
    """`fn(*args)` in a thread, at most READ_THREADS at once (first come, first served)."""
    try:
        limiter = _reads.get()
    except LookupError:
        limiter = anyio.CapacityLimiter(READ_THREADS)
        _reads.set(limiter)
    return await anyio.to_thread.run_sync(partial(fn, *args), limiter=limiter)


async def _engine(request: Request) -> Engine:
    """The app's engine; for GET and HEAD its read engine (SQLite: DEFERRED transactions,
    worker.store.db.make_engine), so that polls do not queue for the write lock."""
    if request.method in READ_METHODS:
        reader: Engine = request.app.state.read_engine
        return reader
    engine: Engine = request.app.state.engine
    return engine


async def _settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


EngineDep = Annotated[Engine, Depends(_engine)]
SettingsDep = Annotated[Settings, Depends(_settings)]


def campaign_or_404(eng: Engine, campaign_id: int) -> Any:
    """The campaign's row, or a 404 naming it."""
    row = campaign_row(eng, campaign_id)
    if row is None:
        raise HTTPException(404, f"no campaign {campaign_id}")
    return row


def known_method(method: str) -> str:
    """A method name from a path or query, checked against the registry before any query."""
    if method not in METHODS:
        raise HTTPException(404, f"no method {method[:64]!r}; known: {known_methods()}")
    return method


def utc(t: datetime | None) -> datetime | None:
    """A stored (naive UTC) time as an aware one, so it serializes with its offset."""
    return t.replace(tzinfo=UTC) if t is not None else None
