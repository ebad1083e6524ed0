"""The app factory: `create_app(settings)` -> the FastAPI app of `ascent serve`.

Routes under /api/v1 (OpenAPI at /api/v1/openapi.json, docs at /api/v1/docs), health at
/healthz and /api/v1/healthz, Prometheus metrics at /metrics, the dashboard at /. The schema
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

from service.api import deps, export, metrics, routes_campaigns, routes_runs, routes_verdicts
from service.api.auth import BearerAuth
from service.api.limits import BodyLimit
from service.api.schemas import Health
from worker.config import Settings
from worker.db import make_engine, upgrade_schema

API_PREFIX = "/api/v1"
log = logging.getLogger("ascent.api")
health_router = APIRouter(tags=["health"])


@health_router.get("/healthz", response_model=Health,
                   responses={503: {"description": "database unreachable"}})  # fmt: skip
def healthz(eng: deps.EngineDep) -> Any:
    """Liveness and database reachability (never needs a token)."""
    try:
        with eng.connect() as conn:
            conn.execute(sa.text("SELECT 1"))
    except sa.exc.SQLAlchemyError as exc:
        return JSONResponse({"status": "error", "database": type(exc).__name__}, 503)
    return {"status": "ok", "database": "ok"}


async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [{"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")),
               "type": str(e.get("type", ""))} for e in exc.errors()]  # fmt: skip
    return JSONResponse({"detail": errors}, status_code=422)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return JSONResponse({"detail": f"internal error ({type(exc).__name__})"}, status_code=500)


def _openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema is None:
        schema = get_openapi(title=app.title, version=app.version, routes=app.routes,
                             description=app.description)  # fmt: skip
        schema.setdefault("components", {})["securitySchemes"] = {
            "bearer": {"type": "http", "scheme": "bearer",
                       "description": "ASCENT_API_TOKEN, when the server has one"}}  # fmt: skip
        schema["security"] = [{"bearer": []}]
        app.openapi_schema = schema
    return app.openapi_schema


def create_app(settings: Settings | None = None) -> FastAPI:
    """The API + dashboard app on `settings` (default: from the ASCENT_* environment)."""
    from service.dashboard import router as dashboard_router

    settings = settings or Settings.from_env()
    upgrade_schema(settings.url)
    engine = make_engine(settings.url)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        engine.dispose()

    app = FastAPI(
        title="ascent",
        version="1",
        description="Monte Carlo campaigns of launch-vehicle ascent guidance (thesis methods).",
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=f"{API_PREFIX}/docs",
        redoc_url=None,
        swagger_ui_oauth2_redirect_url=f"{API_PREFIX}/docs/oauth2-redirect",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.engine = engine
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
    app.add_middleware(BearerAuth, token=settings.api_token)  # outermost: before any body
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app
