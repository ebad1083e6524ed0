"""Bearer-token authentication of every route but health, as an ASGI middleware.

With `ASCENT_API_TOKEN` set, a request must carry the token as `Authorization: Bearer <token>`,
or as the `ascent_token` cookie (so dashboard `<img src>` and static files load), or as
`?token=` on a GET (the dashboard link; the cookie is then set so the page's own requests
carry it). Anything else is a 401 with `WWW-Authenticate: Bearer`. Tokens are compared with
`secrets.compare_digest`. A middleware rather than a route dependency, so that every route,
mount and unknown path is covered, not only the routes that remember to ask.
"""

import secrets
from http.cookies import SimpleCookie
from urllib.parse import parse_qs

from starlette.datastructures import MutableHeaders
from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

HEALTH_PATHS = frozenset({"/healthz", "/api/v1/healthz"})
COOKIE = "ascent_token"


def _matches(given: str | None, token: bytes) -> bool:
    return given is not None and secrets.compare_digest(given.encode(), token)


def _bearer(headers: dict[bytes, bytes]) -> str | None:
    raw = headers.get(b"authorization", b"").decode("latin-1")
    scheme, _, value = raw.partition(" ")
    return value.strip() if scheme.lower() == "bearer" and value.strip() else None


def _cookie(headers: dict[bytes, bytes]) -> str | None:
    raw = headers.get(b"cookie", b"").decode("latin-1")
    try:
        morsel = SimpleCookie(raw).get(COOKIE)
    except Exception:  # noqa: BLE001 - a malformed cookie header is no token
        return None
    return morsel.value if morsel is not None else None


def _query(scope: Scope) -> str | None:
    if scope.get("method") != "GET":
        return None
    values = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token")
    return values[0] if values else None


class BearerAuth:
    """Refuse every request without the token (401), except the health routes."""

    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app = app
        self.token = token.encode()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not self.token or scope["path"] in HEALTH_PATHS:
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers", []))
        if _matches(_bearer(headers), self.token) or _matches(_cookie(headers), self.token):
            await self.app(scope, receive, send)
            return
        if _matches(_query(scope), self.token):
            await self.app(scope, receive, self._set_cookie(send))
            return
        given = b"authorization" in headers
        response = JSONResponse(
            {"detail": "invalid token" if given else "missing token: send Authorization: "
             "Bearer <ASCENT_API_TOKEN>"},
            status_code=401,
            headers={"WWW-Authenticate": 'Bearer realm="ascent"'},
        )  # fmt: skip
        await response(scope, receive, send)

    def _set_cookie(self, send: Send) -> Send:
        value = self.token.decode()

        async def wrapped(message: Message) -> None:
            if message["type"] == "http.response.start":
                MutableHeaders(scope=message).append(
                    "set-cookie", f"{COOKIE}={value}; Path=/; HttpOnly; SameSite=Strict"
                )
            await send(message)

        return wrapped
