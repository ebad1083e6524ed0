"""The app factory: `create_app(settings)` -> the FastAPI app of `ascent serve`.

Routes under /api/v1 (OpenAPI at /api/v1/openapi.json, docs at /api/v1/docs and
/api/v1/redoc: service.api.docs, no CDN), health at /healthz and /api/v1/healthz (the
database, and the workers' heartbeats), Prometheus metrics at /metrics, the dashboard at /. The
schema
is brought to head (Alembic) before the first request. Middleware, outermost first: bearer
auth (service.api.auth), the body limit (service.api.limits). Errors are JSON
`{"detail": ...}`; a refused body is a 422 whose `detail` lists each error with the field in
`loc` (the input itself is not echoed back: it may be huge or not JSON-safe, e.g. NaN).
"""

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import sqlalchemy as sa
from fastapi import APIRouter, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse

from service.api import deps, docs, export, metrics, routes_campaigns, routes_runs, routes_verdicts
from service.api.auth import BearerAuth
from service.api.limits import BodyLimit
from service.api.ratelimit import TokenBuckets
from service.api.schemas import Health
from worker.campaign import make_definition
from worker.db import make_engine, upgrade_schema
from worker.heartbeat import workers
from worker.prepare import check_first_case
from worker.queue import work_waiting
from worker.settings import Settings

API_PREFIX = "/api/v1"
log = logging.getLogger("ascent.api")
health_router = APIRouter(tags=["health"])


@health_router.get(
    "/healthz",
    response_model=Health,
    responses={
        503: {
            "model": Health,
            "description": "database unreachable, or work waiting and no live worker",
        }
    },
)
def healthz(eng: deps.EngineDep, st: deps.SettingsDep) -> Any:
    """Database reachability and the workers' heartbeats (never needs a token): 503 when the
    database is unreachable, or when runs wait (or cases are to be sampled) and no worker has
    heart-beaten for ASCENT_WORKER_STALE_S."""
    try:
        waiting = work_waiting(eng)
        seen = workers(eng, st.worker_stale_s)
    except sa.exc.SQLAlchemyError as exc:
        return JSONResponse(
            {
                "status": "error",
                "database": type(exc).__name__,
                "work_waiting": None,
                "worker": None,
                "detail": "database unreachable",
            },
            503,
        )
    alive = [w for w in seen if w.alive]
    worker = {
        "alive": len(alive),
        "heartbeat_age_s": seen[0].heartbeat_age_s if seen else None,
        "status": alive[0].status if alive else None,
        "statuses": [w.status for w in alive],
    }
    body = {"status": "ok", "database": "ok", "work_waiting": waiting, "worker": worker}
    if waiting and not alive:
        detail = (
            f"no worker running: none has heart-beaten for {st.worker_stale_s:g} s "
            "(ASCENT_WORKER_STALE_S) while work waits"
        )
        return JSONResponse(body | {"status": "error", "detail": detail}, 503)
    return body


async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {
            "loc": list(e.get("loc", ())),
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "")),
        }
        for e in exc.errors()
    ]
    return JSONResponse({"detail": errors}, status_code=422)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return JSONResponse({"detail": f"internal error ({type(exc).__name__})"}, status_code=500)


def _openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema is None:
        schema = get_openapi(
            title=app.title, version=app.version, routes=app.routes, description=app.description
        )
        schema.setdefault("components", {})["securitySchemes"] = {
            "bearer": {
                "type": "http",
                "scheme": "bearer",
                "description": "ASCENT_API_TOKEN, when the server has one",
            }
        }
        schema["security"] = [{"bearer": []}]
        app.openapi_schema = schema
    return app.openapi_schema


def create_app(settings: Settings | None = None) -> FastAPI:
    """The API + dashboard app on `settings` (default: from the ASCENT_* environment)."""
    from service.dashboard import router as dashboard_router

    settings = settings or Settings.from_env()
    upgrade_schema(settings.url)
    engine = make_engine(settings.url)
    check_first_case(make_definition(cases=1, max_cases=settings.max_cases))  # warm the sampler

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        engine.dispose()

    app = FastAPI(
        title="ascent",
        version="1",
        description="Monte Carlo campaigns of launch-vehicle ascent guidance (thesis methods).",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=None,  # service.api.docs: the same pages with their assets served here
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.engine = engine
    rate = settings.submit_rate_per_min
    app.state.submit_buckets = TokenBuckets(rate) if rate > 0 else None
    docs.add_docs(app, API_PREFIX)
    app.state.metrics = metrics.registry(engine)
    app.include_router(health_router)
    app.include_router(health_router, prefix=API_PREFIX)
    for module in (routes_campaigns, routes_runs, routes_verdicts, export):
        app.include_router(module.router, prefix=API_PREFIX)
    app.include_router(metrics.router)
    app.include_router(dashboard_router)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(Exception, _unexpected)
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.add_middleware(BearerAuth, tokens=settings.api_tokens)  # outermost: before any body
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app
