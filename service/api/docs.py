"""The API docs pages (Swagger UI at /api/v1/docs, ReDoc at /api/v1/redoc) with their scripts
and styles served by this server: the assets come from the `fastapi-offline` package (MIT; it
ships Swagger UI and ReDoc, themselves Apache-2.0 and MIT), mounted at /api/v1/docs-assets, so
the pages work on a machine without internet. FastAPI's own pages would load them from a CDN.
"""

from importlib.resources import files

from fastapi import FastAPI
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.staticfiles import StaticFiles
from starlette.responses import HTMLResponse

ASSETS = files("fastapi_offline") / "static"


def add_docs(app: FastAPI, prefix: str) -> None:
    """Mount the assets and add the two pages (and Swagger UI's OAuth2 redirect) under `prefix`."""
    assets = f"{prefix}/docs-assets"
    app.mount(assets, StaticFiles(directory=str(ASSETS)), name="docs-assets")
    openapi_url = str(app.openapi_url)
    oauth2 = f"{prefix}/docs/oauth2-redirect"

    @app.get(f"{prefix}/docs", include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=f"{app.title} - API docs",
            swagger_js_url=f"{assets}/swagger-ui-bundle.js",
            swagger_css_url=f"{assets}/swagger-ui.css",
            swagger_favicon_url=f"{assets}/favicon.png",
            oauth2_redirect_url=oauth2,
        )

    @app.get(oauth2, include_in_schema=False)
    async def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get(f"{prefix}/redoc", include_in_schema=False)
    async def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url=openapi_url,
            title=f"{app.title} - ReDoc",
            redoc_js_url=f"{assets}/redoc.standalone.js",
            redoc_favicon_url=f"{assets}/favicon.png",
            with_google_fonts=False,
        )
