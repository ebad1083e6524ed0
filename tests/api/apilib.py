"""Helpers of the API tests: small fast campaign bodies, polling a campaign to its end."""

import time
from typing import Any

import httpx
from integration.campaign_testlib import FAST_SETTINGS

FINAL = ("done", "failed", "cancelled")


def fast_body(cases: int = 3, seed: int = 11, **kw: Any) -> dict[str, Any]:
    """A campaign body that flies in seconds: openloop with an explicit table (no optimizer)."""
    return {"cases": cases, "seed": seed, "methods": ["openloop"], "settings": FAST_SETTINGS} | kw


def wait_final(client: httpx.Client, campaign_id: int, timeout_s: float = 120.0) -> dict[str, Any]:
    """Poll GET /campaigns/{id} until its status is final; the last campaign JSON."""
    t_end = time.monotonic() + timeout_s
    while True:
        c = client.get(f"/api/v1/campaigns/{campaign_id}").raise_for_status().json()
        if c["status"] in FINAL:
            return dict(c)
        assert time.monotonic() < t_end, f"campaign {campaign_id} still {c['status']}: {c}"
        time.sleep(0.2)


def prepare(client: Any) -> None:
    """Sample the cases of every queued campaign of an in-process app, as its worker would
    (worker.prepare): submits leave that to the worker, and these tests run none."""
    from worker.prepare import prepare_step, unprepared_campaigns

    eng = client.app.state.engine
    for cid in unprepared_campaigns(eng):
        while prepare_step(eng, cid) is not None:
            pass
