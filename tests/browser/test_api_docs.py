"""The API docs pages (Swagger UI at /api/v1/docs, ReDoc at /api/v1/redoc) in headless Chromium
with the network cut off but for the server itself: every request to another host is aborted
(and recorded), and the pages still render the API's routes from assets the server ships."""

import pytest
from browserlib import chromium
from servers import AscentServer

ROUTES = ["/campaigns", "/campaigns/{campaign_id}/cases", "/campaigns/{campaign_id}/export"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with AscentServer(tmp_path_factory.mktemp("docs")) as srv:
        yield srv


def _offline_page(browser, base_url):
    """A page whose requests reach `base_url` only; the others are aborted and listed."""
    page = browser.new_page()
    blocked: list[str] = []

    def route(r):
        if r.request.url.startswith(base_url + "/"):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    return page, blocked


def test_swagger_ui_lists_the_routes_offline(server):
    with chromium() as browser:
        page, blocked = _offline_page(browser, server.url)
        page.goto(f"{server.url}/api/v1/docs")
        page.wait_for_selector(".opblock-summary-path", timeout=60_000)
        paths = page.eval_on_selector_all(
            ".opblock-summary-path", "els => els.map(e => e.textContent.trim())"
        )
        paths = [p.replace("\u200b", "") for p in paths]
        for p in ROUTES:
            assert f"/api/v1{p}" in paths, (p, paths)
        assert blocked == [], blocked  # nothing wanted from elsewhere


def test_redoc_lists_the_routes_offline(server):
    with chromium() as browser:
        page, blocked = _offline_page(browser, server.url)
        page.goto(f"{server.url}/api/v1/redoc")
        page.wait_for_selector("text=Submit Campaign", timeout=60_000, state="attached")
        text = page.inner_text("body")
        for summary in ("Submit Campaign", "Get Campaign", "Export Campaign", "Healthz"):
            assert summary in text, summary
        for p in ROUTES:  # the rendered endpoint paths
            assert f"/api/v1{p}" in text, p
        assert not [u for u in blocked if u.endswith((".js", ".css"))], blocked
