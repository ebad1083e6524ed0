"""What the client returns and raises: the API's response models under short names, the one
exception `ApiError`, the body of a submit and the progress lines of `wait`."""

import sys
import time
from collections.abc import Mapping
from typing import Any, Self

import pandas as pd

from service.api.problems import FieldError, Problem
from service.api.schemas import CampaignOut, StatsOut, VehicleOut
from worker.analysis.sensitivity import SensitivityOut
from worker.analysis.verdicts import Verdict, VerdictsOut
from worker.campaign import CampaignDefinition
from worker.store.states import ACTIVE_CAMPAIGNS, CampaignStatus

Campaign = CampaignOut
Stats = StatsOut
Verdicts = VerdictsOut
Sensitivity = SensitivityOut
Vehicle = VehicleOut
FINAL = frozenset(s.value for s in CampaignStatus if s not in ACTIVE_CAMPAIGNS)


class ApiError(Exception):
    """An error answered by the API (or by the in-process client): its RFC 9457 problem.

    `status` (e.g. 422), `title` ("Unprocessable Entity"), `detail` (one line naming the
    first refused field for a 422), `type` (`about:blank`), `errors` (a 422's refused values:
    `loc` as ["body", "dispersions", "thrust_multiplier", "sigma"], `msg`, `type`)."""

    def __init__(self, problem: Problem) -> None:
        super().__init__(f"{problem.status} {problem.title}: {problem.detail}")
        self.problem = problem
        self.status = problem.status
        self.title = problem.title
        self.detail = problem.detail
        self.type = problem.type
        self.errors: list[FieldError] = list(problem.errors or [])


def submit_body(
    definition: CampaignDefinition | Mapping[str, Any] | None,
    preset: str | None,
    fields: Mapping[str, Any],
) -> dict[str, Any]:
    """The JSON body of a submit: the definition's fields (all of them, for a
    CampaignDefinition), then `fields`, then `preset` if given."""
    if isinstance(definition, CampaignDefinition):
        body = definition.model_dump(mode="json")
    else:
        body = dict(definition or {})
    body.update(fields)
    if preset is not None:
        body["preset"] = preset
    return body


class Calls:
    """What both clients share: a context manager (`close()` on exit), `submit`'s arguments,
    `verdict_table`; each client brings `close`, `_submit` and `verdicts`."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        raise NotImplementedError

    def submit(
        self,
        definition: CampaignDefinition | Mapping[str, Any] | None = None,
        *,
        preset: str | None = None,
        idempotency_key: str | None = None,
        **fields: Any,
    ) -> Campaign:
        """Queue a campaign: `definition` with `fields` over it (over `preset`, if named); its
        cases are sampled by the worker (`wait` follows it). With an `idempotency_key` used
        before with the same body: that campaign."""
        return self._submit(submit_body(definition, preset, fields), idempotency_key)

    def _submit(self, body: dict[str, Any], idempotency_key: str | None) -> Campaign:
        raise NotImplementedError

    def verdicts(self, campaign_id: int) -> Verdicts:
        raise NotImplementedError

    def verdict_table(self, campaign_id: int) -> pd.DataFrame:
        """The verdicts as a DataFrame: one row per requirement and method."""
        return verdicts_frame(self.verdicts(campaign_id))


def with_definition(df: pd.DataFrame, metadata: Mapping[bytes, bytes] | None) -> pd.DataFrame:
    """`df` (`results`) with the export's `ascent.*` Parquet metadata (the definition flown:
    service.api.export) in its `attrs`, as text."""
    df.attrs = {
        k.decode(): v.decode() for k, v in (metadata or {}).items() if k.startswith(b"ascent.")
    }
    return df


def verdicts_frame(v: Verdicts) -> pd.DataFrame:
    """The verdicts as a table: one row per requirement and method (probabilities in [0, 1])."""
    return pd.DataFrame([x.model_dump() for x in v.verdicts], columns=list(Verdict.model_fields))


class ProgressLines:
    """`wait`'s progress on stderr: one line per method (as `ascent campaign run` prints), at
    most every `every_s`."""

    def __init__(self, every_s: float = 2.0, stream: Any = None) -> None:
        self.every_s = every_s
        self.stream = stream or sys.stderr
        self.last = -float("inf")

    def __call__(self, camp: Campaign, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < self.every_s:
            return
        self.last = now
        from service.cli.tables import progress_line

        if camp.sampling:
            print(f"{'sampling':>10s}: {camp.cases_ready}/{camp.n_cases} cases", file=self.stream)
            return
        eta = camp.progress.eta_s
        for m, c in camp.counts.items():
            print(progress_line(m, c.model_dump(), eta), file=self.stream)
