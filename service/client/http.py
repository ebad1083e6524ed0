"""`Client(url, token=None)`: the ascent API over HTTP (httpx), the calls of service.client.

Every non-2xx answer raises `ApiError` with the server's problem (`application/problem+json`);
an answer that is no problem (a proxy's error page, say) becomes one of its status, with the
start of its text as `detail`.
"""

import io
import time
from pathlib import Path
from typing import Any

import httpx
import pandas as pd
import pyarrow.parquet as pq

from service.api.problems import Problem, make
from service.client.models import (
    FINAL,
    ApiError,
    Calls,
    Campaign,
    ProgressLines,
    Sensitivity,
    Stats,
    Vehicle,
    Verdicts,
    with_definition,
)

API = "/api/v1"


def _problem(r: httpx.Response) -> Problem:
    try:
        return Problem.model_validate(r.json())
    except ValueError:  # not JSON, or not a problem
        return make(r.status_code, r.text[:200].strip() or r.reason_phrase)


class Client(Calls):
    """The ascent API at `url` (e.g. http://127.0.0.1:8000), with a bearer `token` if the
    server asks for one (ASCENT_API_TOKEN); `timeout_s` per request. A context manager (or
    `close()` it)."""

    def __init__(self, url: str, token: str | None = None, timeout_s: float = 60.0) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.url = url.rstrip("/")
        self.http = httpx.Client(base_url=self.url + API, headers=headers, timeout=timeout_s)

    def close(self) -> None:
        self.http.close()

    def _call(self, method: str, path: str, **kw: Any) -> httpx.Response:
        r = self.http.request(method, path, **kw)
        if r.is_error:
            raise ApiError(_problem(r))
        return r

    def _submit(self, body: dict[str, Any], idempotency_key: str | None) -> Campaign:
        headers = {"Idempotency-Key": idempotency_key} if idempotency_key else {}
        created = self._call("POST", "/campaigns", json=body, headers=headers).json()
        return self.get(int(created["id"]))

    def get(self, campaign_id: int) -> Campaign:
        """The campaign: status, counts per method, progress and ETA, its definition."""
        return Campaign.model_validate(self._call("GET", f"/campaigns/{campaign_id}").json())

    def vehicles(self) -> list[Vehicle]:
        """The shipped definitions a campaign's `vehicle` and `mission` may name, with their
        digest, headline numbers and the methods that fly them."""
        return [Vehicle.model_validate(v) for v in self._call("GET", "/vehicles").json()]

    def list(self, status: str | None = None) -> list[Campaign]:
        """Every campaign (of `status`, if given), newest first."""
        out: list[Campaign] = []
        while True:
            params: dict[str, Any] = {"limit": 100, "offset": len(out)}
            if status:
                params["status"] = status
            page = self._call("GET", "/campaigns", params=params).json()
            out += [Campaign.model_validate(c) for c in page["items"]]
            if not page["items"] or len(out) >= page["total"]:
                return out

    def cancel(self, campaign_id: int) -> Campaign:
        """Cancel: queued runs are never flown (409: it had already finished)."""
        return Campaign.model_validate(
            self._call("POST", f"/campaigns/{campaign_id}/cancel").json()
        )

    def extend(self, campaign_id: int, cases: int) -> Campaign:
        """Add `cases` cases (n .. n + cases - 1) and queue their runs."""
        r = self._call("POST", f"/campaigns/{campaign_id}/extend", json={"cases": cases})
        return Campaign.model_validate(r.json())

    def wait(
        self,
        campaign_id: int,
        progress: bool = True,
        poll_s: float = 1.0,
        timeout_s: float | None = None,
    ) -> Campaign:
        """Poll until the campaign is done, failed or cancelled (TimeoutError past
        `timeout_s`); with `progress`, a line per method on stderr every 2 s."""
        lines = ProgressLines() if progress else None
        t_end = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            camp = self.get(campaign_id)
            final = camp.status in FINAL
            if lines is not None:
                lines(camp, force=final)
            if final:
                return camp
            if t_end is not None and time.monotonic() > t_end:
                raise TimeoutError(f"campaign {campaign_id} still {camp.status}")
            time.sleep(poll_s)

    def results(self, campaign_id: int) -> pd.DataFrame:
        """One row per run: ids, status, the draws (`draw_*`) and the MECO summary (units in
        the column names), from the Parquet export; its `attrs` the file's metadata (the
        definition flown: `ascent.definition_name`, `ascent.definition_sha256`,
        `ascent.definition`)."""
        r = self._call("GET", f"/campaigns/{campaign_id}/export", params={"format": "parquet"})
        metadata = pq.read_schema(io.BytesIO(r.content)).metadata
        return with_definition(pd.read_parquet(io.BytesIO(r.content)), metadata)

    def stats(self, campaign_id: int) -> Stats:
        """The per-method table, next to the thesis' figures."""
        return Stats.model_validate(self._call("GET", f"/campaigns/{campaign_id}/stats").json())

    def verdicts(self, campaign_id: int) -> Verdicts:
        """Per requirement and method: passes, failures, bounds, the verdict; tolerance
        values."""
        r = self._call("GET", f"/campaigns/{campaign_id}/verdicts")
        return Verdicts.model_validate(r.json())

    def sensitivity(self, campaign_id: int) -> Sensitivity:
        """SALib delta and PAWN indices, Spearman correlations, the failure attribution."""
        r = self._call("GET", f"/campaigns/{campaign_id}/sensitivity")
        return Sensitivity.model_validate(r.json())

    def download_mcap(
        self, campaign_id: int, case_index: int, method: str, path: str | Path
    ) -> Path:
        """The run's MCAP trajectory log, written to `path` (streamed); the path."""
        url = f"/campaigns/{campaign_id}/cases/{case_index}/runs/{method}/trajectory.mcap"
        out = Path(path)
        with self.http.stream("GET", url) as r:
            if r.is_error:
                r.read()
                raise ApiError(_problem(r))
            with out.open("wb") as f:
                for chunk in r.iter_bytes():
                    f.write(chunk)
        return out
