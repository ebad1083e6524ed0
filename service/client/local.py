"""`LocalClient(data_dir=..., workers=...)`: the calls of service.client without a server.

The campaigns live in a store of this process (SQLite in `data_dir` unless `db_url` names
another database; the CLI's store: `ascent campaign list --data-dir DIR` shows them), and
`wait` flies their runs here with the local worker (the pool of `workers` processes; or
`executor="dask://HOST:PORT"`), as `ascent campaign run` does. The calls are the API's route
functions called directly, so the answers and the refusals are the server's: an error raises
`ApiError` with the problem the server would answer.
"""

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import pandas as pd
import pyarrow as pa
from fastapi import Response
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from service.api import deps, export, problems, routes_campaigns, routes_runs, routes_verdicts
from service.api.schemas import strict_submit
from service.client.models import (
    ApiError,
    Calls,
    Campaign,
    Sensitivity,
    Stats,
    Vehicle,
    Verdicts,
    with_definition,
)
from worker.settings import Settings

T = TypeVar("T")


def _answer(call: Callable[[], T]) -> T:
    """`call()`, its HTTP errors raised as the ApiError of their problem."""
    try:
        return call()
    except (HTTPException, RequestValidationError) as exc:
        raise ApiError(problems.of_exception(exc)) from None


def _refused_body(exc: ValidationError) -> ApiError:
    """A body the API would refuse (422), its fields' places under "body"."""
    errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]
    return ApiError(problems.of_exception(RequestValidationError(errors)))


class LocalClient(Calls):
    """The calls of `Client` on a store of this process (see the module docstring). Settings
    not given come from the ASCENT_* environment (e.g. ASCENT_MAX_CASES)."""

    def __init__(
        self,
        data_dir: str | Path = "./data",
        workers: int | None = None,
        db_url: str | None = None,
        executor: str | None = None,
    ) -> None:
        from service.cli import store

        self.settings = Settings.from_env(
            data_dir=str(data_dir), database_url=db_url, executor=executor
        )
        Path(self.settings.data_dir).mkdir(parents=True, exist_ok=True)
        self.engine = store.engine(self.settings)
        self.workers = workers

    def close(self) -> None:
        self.engine.dispose()

    def _submit(self, raw: dict[str, Any], idempotency_key: str | None) -> Campaign:
        try:
            body = strict_submit(json.dumps(raw))
        except ValidationError as exc:
            raise _refused_body(exc) from None
        created = _answer(
            lambda: routes_campaigns.submit_campaign(
                body, Response(), self.engine, self.settings, idempotency_key
            )
        )
        return self.get(created.id)

    def get(self, campaign_id: int) -> Campaign:
        return _answer(lambda: routes_campaigns.campaign_view(self.engine, campaign_id))

    def vehicles(self) -> list[Vehicle]:
        """The shipped definitions (as `Client.vehicles`), from this install's files."""
        return [Vehicle.model_validate(v) for v in routes_campaigns.vehicles()]

    def list(self, status: str | None = None) -> list[Campaign]:
        page = _answer(lambda: routes_campaigns.list_campaigns(self.engine, status, 2**31 - 1, 0))
        return list(page.items)

    def cancel(self, campaign_id: int) -> Campaign:
        return _answer(lambda: routes_campaigns.cancel_campaign(campaign_id, self.engine))

    def extend(self, campaign_id: int, cases: int) -> Campaign:
        try:
            body = routes_verdicts.ExtendIn(cases=cases)
        except ValidationError as exc:
            raise _refused_body(exc) from None
        _answer(lambda: routes_verdicts.extend(campaign_id, body, self.engine, self.settings))
        return self.get(campaign_id)

    def wait(self, campaign_id: int, progress: bool = True) -> Campaign:
        """Sample the campaign's cases and fly its queued runs here, to its end (Ctrl-C: the
        runs in flight go back to the queue); with `progress`, a line per method on stderr."""
        from service.cli.running import run_worker
        from service.cli.tables import Progress

        self.get(campaign_id)  # 404 first
        lines = Progress(self.engine, campaign_id) if progress else None
        run_worker(self.engine, self.settings, self.workers, campaign_id, True, lines)
        if lines is not None:
            lines(force=True)
        return self.get(campaign_id)

    def results(self, campaign_id: int) -> pd.DataFrame:
        """The export's rows and metadata (as `Client.results`), straight from the store."""
        row = _answer(lambda: deps.campaign_or_404(self.engine, campaign_id))
        paths = export.path_columns(self.engine, campaign_id)
        batches = export.rows(self.engine, campaign_id, row.n_cases, paths)
        rows = [r for batch in batches for r in batch]
        schema = export.arrow_schema(export.columns(paths)).with_metadata(
            export.definition_metadata(row.definition)
        )
        return with_definition(
            pa.Table.from_pylist(rows, schema=schema).to_pandas(), schema.metadata
        )

    def stats(self, campaign_id: int) -> Stats:
        out = _answer(lambda: routes_campaigns.stats_view(self.engine, campaign_id))
        return Stats.model_validate(out)

    def verdicts(self, campaign_id: int) -> Verdicts:
        return _answer(lambda: routes_verdicts.verdicts(campaign_id, self.engine))

    def sensitivity(self, campaign_id: int) -> Sensitivity:
        return _answer(lambda: routes_verdicts.sensitivity(campaign_id, self.engine))

    def download_mcap(
        self, campaign_id: int, case_index: int, method: str, path: str | Path
    ) -> Path:
        """The run's MCAP log, copied to `path`; the path."""
        file = _answer(
            lambda: routes_runs.get_trajectory(
                campaign_id, case_index, method, self.engine, self.settings
            )
        )
        out = Path(path)
        out.write_bytes(Path(file.path).read_bytes())
        return out
