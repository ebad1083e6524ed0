"""The browser machinery of the dashboard test and screenshot: Debian's Chromium via Playwright.

Playwright drives the system `chromium` (`CHROMIUM`; `.ci/run` installs the Debian package),
never a browser it downloads. `campaign_from_form` submits a campaign from the dashboard's own
form, as a user does, and `wait_finished` waits on the campaign page until the page itself
shows a final status.
"""

import json
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from playwright.sync_api import Browser, Page, sync_playwright

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
FINAL = ("done", "failed", "cancelled")


@contextmanager
def chromium() -> Iterator[Browser]:
    """A headless Chromium, closed on exit."""
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        try:
            yield browser
        finally:
            browser.close()


def campaign_from_form(
    page: Page,
    base_url: str,
    definition: dict[str, Any] | None = None,
    fields: dict[str, object] | None = None,
    methods: list[str] | None = None,
) -> int:
    """Submit a campaign from the form of `/`: `fields` (name, cases, seed) and the `methods`
    boxes over the thesis preset, or the whole `definition` in the advanced JSON box; returns
    the id of the campaign page it lands on."""
    page.goto(f"{base_url}/")
    page.wait_for_selector("#f-methods input")  # the preset has been loaded
    for name, value in (fields or {}).items():
        page.fill(f"#f-{name}", str(value))
    if methods is not None:
        for box in page.query_selector_all("#f-methods input"):
            box.set_checked(box.get_attribute("value") in methods)
    if definition is not None:
        page.click("#advanced summary")
        page.fill("#f-json", json.dumps(definition))
    page.click("#f-submit")
    page.wait_for_url(f"{base_url}/campaigns/*")
    return int(page.url.rstrip("/").split("/")[-1])


def wait_finished(page: Page, timeout_s: float) -> str:
    """Wait until the campaign page shows a final status (polling by itself); returns it."""
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        status = page.evaluate("document.body.dataset.status || ''")
        if status in FINAL:
            return str(status)
        page.wait_for_timeout(500)
    raise AssertionError(f"campaign page still not finished after {timeout_s} s")


def wait_plots_loaded(page: Page, timeout_s: float = 60.0) -> list[dict[str, Any]]:
    """Wait until every plot of the campaign page shows its image for the latest number of
    finished runs; returns their sizes."""
    page.wait_for_function(  # each figure shows the image drawn for the last finished count
        """() => [...document.querySelectorAll('#plots figure')].every((f) => {
             const i = f.querySelector('img');
             return f.dataset.finished === document.body.dataset.finished
               && !i.hidden && i.complete && i.naturalWidth > 0; })""",
        timeout=timeout_s * 1000,
    )
    return list(
        page.evaluate(
            """() => [...document.querySelectorAll('#plots figure')].map((f) => ({
             name: f.dataset.plot, src: f.querySelector('img').src,
             width: f.querySelector('img').naturalWidth,
             height: f.querySelector('img').naturalHeight}))"""
        )
    )


def wait_verdict_panels(page: Page, timeout_s: float = 120.0) -> list[dict[str, Any]]:
    """Wait until the verdict table is filled and the sensitivity and convergence images drawn
    for the latest number of finished runs are shown; returns the images' sizes."""
    page.wait_for_selector("#v-table tbody tr[data-verdict]", timeout=timeout_s * 1000)
    page.wait_for_function(
        """() => [...document.querySelectorAll('figure[data-vplot]')].every((f) => {
             const i = f.querySelector('img');
             return f.dataset.finished === document.body.dataset.finished
               && !i.hidden && i.complete && i.naturalWidth > 0; })""",
        timeout=timeout_s * 1000,
    )
    return list(
        page.evaluate(
            """() => [...document.querySelectorAll('figure[data-vplot]')].map((f) => ({
             name: f.dataset.vplot, src: f.querySelector('img').src,
             width: f.querySelector('img').naturalWidth}))"""
        )
    )
