"""Verdicts: does each method meet each requirement (worker.analysis.requirements), with what
confidence?

Per requirement and method, every case is a pass, a failure or not run. A run that failed or
timed out is a failure of every requirement (it shows none); a queued, running or cancelled
run is not run, and so is a loss requirement whose paired `optimize` run is not done (there is
nothing to compare with). Over the n = passes + failures judged cases:

* the point estimate passes / n and the one-sided Clopper-Pearson bounds at confidence C
  (exact binomial; scipy.stats.beta): lower = Beta(1 - C; k, n - k + 1), upper =
  Beta(C; k + 1, n - k), k = passes;
* the verdict: `met` when the lower bound reaches the required probability p, `not met` when
  the upper bound is below p (the requirement is then shown false with confidence C), otherwise
  `undecided`;
* further cases to decide it if the failure rate stays as observed: with 0 failures the total
  is n = ln(1 - C) / ln(p) (500 cases with 0 failures give a lower bound of only 0.9954 at 90%;
  852 reach 0.9973); otherwise the smallest total N at which the bounds at the observed rate
  (failures grown in proportion, N q of them) decide it; none when the observed rate equals p.

Tolerance values (Wilks; Hanson & Beard, NASA/TP-2010-216447): per result column, the value
that at least a share p of cases meet with confidence C, read off the order statistics of the
sample: the r-th smallest value is an upper bound of the p-quantile with confidence
P(Binom(n, p) <= r - 1) (scipy.stats.binom), so r = binom.ppf(C, n, p) + 1; it exists only
when r <= n, i.e. n >= ln(1 - C) / ln(p) (59 cases for 95/95). Failed runs enter as the worst
value (they show nothing), so a bound that lands on one is not available. The statistics
themselves are in worker.analysis.confidence.
"""

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sqlalchemy as sa
from pydantic import BaseModel, Field
from sqlalchemy.engine import Engine

from worker.analysis.confidence import (
    VerdictName,
    clopper_pearson,
    decide,
    more_cases_to_decide,
    tolerance_rank,
    zero_failure_cases,
)
from worker.analysis.requirements import CONFIDENCE, OPS, ColumnTest, Requirement
from worker.campaign import CampaignDefinition
from worker.definitions import judging
from worker.store.db import Campaign, Run
from worker.store.states import FAILED_RUN_STATUSES, PENDING_RUN_STATUSES, RunStatus

TOLERANCE_PROBABILITIES = (0.90, 0.99, 0.9973)
TOLERANCE_COLUMNS = (
    "injected_weight_lb",
    "loss_vs_optimum_lb",
    "perigee_error_nmi",
    "apogee_error_nmi",
    "meco_time_s",
)
_NOT_RUN = (*PENDING_RUN_STATUSES, RunStatus.CANCELLED)
_FAILED = FAILED_RUN_STATUSES


# --- the campaign's runs -------------------------------------------------------------------------
@dataclass(frozen=True)
class RunRecord:
    """What verdicts, sensitivity and attribution read of one run (units in names)."""

    case_index: int
    method: str
    status: str
    end_reason: str | None
    failure_reason: str | None
    mcap_path: str | None
    in_target_box: bool | None
    values: dict[str, float | None]  # STORED_COLUMNS and DERIVED_COLUMNS; None: not available

    @property
    def reached_orbit(self) -> bool:
        per = self.values.get("perigee_altitude_nmi")
        return (
            self.status == RunStatus.DONE
            and self.end_reason == "meco"
            and per is not None
            and per > 0
        )


def load_runs(engine: Engine, campaign_id: int) -> list[RunRecord]:
    """Every run of a campaign with its derived values (loss against the paired optimum,
    apsis errors from the middles of its target's apsides ranges: `definitions.judging`),
    ordered by method and case."""
    from worker.analysis.requirements import STORED_COLUMNS

    cols = [
        Run.case_index,
        Run.method,
        Run.status,
        Run.end_reason,
        Run.failure_reason,
        Run.mcap_path,
        Run.in_target_box,
    ] + [getattr(Run, c) for c in STORED_COLUMNS]
    with engine.connect() as conn:
        raw = conn.execute(
            sa.select(Campaign.definition).where(Campaign.id == campaign_id)
        ).scalar_one_or_none()
        rows = conn.execute(
            sa.select(*cols)
            .where(Run.campaign_id == campaign_id)
            .order_by(Run.method, Run.case_index)
        ).all()
    mids = judging(raw or {})
    optimum = {
        r.case_index: r.injected_weight_lb
        for r in rows
        if r.method == "optimize"
        and r.status == RunStatus.DONE
        and r.injected_weight_lb is not None
    }
    out = []
    for r in rows:
        v: dict[str, float | None] = {c: getattr(r, c) for c in STORED_COLUMNS}
        if r.status != RunStatus.DONE:
            v = dict.fromkeys(STORED_COLUMNS)
        w, per, apo = v["injected_weight_lb"], v["perigee_altitude_nmi"], v["apogee_altitude_nmi"]
        o = optimum.get(r.case_index)
        v["loss_vs_optimum_lb"] = o - w if o is not None and w is not None else None
        v["perigee_error_nmi"] = abs(per - mids.perigee_mid_nmi) if per is not None else None
        v["apogee_error_nmi"] = abs(apo - mids.apogee_mid_nmi) if apo is not None else None
        out.append(
            RunRecord(
                r.case_index,
                r.method,
                r.status,
                r.end_reason,
                r.failure_reason,
                r.mcap_path,
                r.in_target_box,
                v,
            )
        )
    return out


def outcome(req: Requirement, run: RunRecord) -> bool | None:
    """Pass (True), failure (False) or not run (None) of one run against one requirement."""
    if run.status in _NOT_RUN:
        return None
    if run.status in _FAILED:
        return False
    v = run.values
    if req.kind == "reaches_orbit":
        return run.reached_orbit
    if req.kind == "in_target_box":
        return bool(run.in_target_box)
    if req.kind == "apsides_within":
        pe, ae = v["perigee_error_nmi"], v["apogee_error_nmi"]
        return (
            run.reached_orbit
            and pe is not None
            and ae is not None
            and pe <= req.perigee_tolerance_nmi
            and ae <= req.apogee_tolerance_nmi
        )
    if req.kind == "injected_weight":
        w = v["injected_weight_lb"]
        return run.reached_orbit and w is not None and w >= req.min_injected_weight_lb
    if req.kind == "loss_vs_optimum":
        loss = v["loss_vs_optimum_lb"]
        if loss is None:
            return None if run.reached_orbit else False  # no done optimum: nothing to compare
        return run.reached_orbit and loss <= req.max_loss_lb
    assert isinstance(req, ColumnTest)
    x = v[req.column]
    if x is None:
        return None if req.column == "loss_vs_optimum_lb" else False
    return OPS[req.op](float(x), req.value)


# --- the response models -------------------------------------------------------------------------
class Verdict(BaseModel):
    """One requirement of one method: counts, estimate, bounds, verdict (probabilities in
    [0, 1], not percent)."""

    requirement: str
    requirement_index: int
    kind: str
    method: str
    required_probability: float
    confidence: float
    passes: int
    failures: int
    not_run: int
    success_estimate: float | None = Field(description="passes / (passes + failures)")
    lower_bound: float | None = Field(
        description="one-sided Clopper-Pearson lower bound at `confidence`"
    )
    upper_bound: float | None = Field(description="one-sided Clopper-Pearson upper bound")
    verdict: VerdictName
    more_cases_to_decide: int | None = Field(
        description="further cases that decide it if the failure rate stays as observed "
        "(0: decided; null: never, the observed rate equals the requirement)"
    )
    total_cases_zero_failures: int = Field(
        description="cases without a failure that would show the requirement: ln(1-C)/ln(p)"
    )


class ToleranceValue(BaseModel):
    """Order-statistic tolerance values of one result column of one method (the column's
    unit): at least `probability` of cases are >= `lower_value` (<= `upper_value`) with
    `confidence`."""

    method: str
    column: str
    probability: float
    confidence: float
    cases: int
    order_rank: int | None = Field(description="r: the r-th smallest (largest) value")
    lower_value: float | None
    upper_value: float | None
    min_cases: int = Field(description="the smallest sample that gives a value")
    note: str


class VerdictsOut(BaseModel):
    campaign_id: int
    n_cases: int
    complete: bool = Field(description="no run queued or running")
    verdicts: list[Verdict]
    tolerance_values: list[ToleranceValue]
    method_notes: list[str]


def _needs_optimum(req: Requirement) -> bool:
    return req.kind == "loss_vs_optimum" or (
        isinstance(req, ColumnTest) and req.column == "loss_vs_optimum_lb"
    )


def method_verdicts(runs: list[RunRecord], d: CampaignDefinition) -> list[Verdict]:
    """Every (requirement, method) of the definition, in requirement then method order."""
    out = []
    for i, req in enumerate(d.requirements):
        if _needs_optimum(req) and "optimize" not in d.methods:
            continue  # nothing to pair with: see the note of campaign_verdicts
        for m in d.methods:
            if not req.applies_to(m):
                continue
            res = [outcome(req, r) for r in runs if r.method == m]
            passes, fails = sum(x is True for x in res), sum(x is False for x in res)
            n = passes + fails
            lower, upper = clopper_pearson(passes, n, req.confidence)
            out.append(
                Verdict(
                    requirement=req.label,
                    requirement_index=i,
                    kind=req.kind,
                    method=m,
                    required_probability=req.probability,
                    confidence=req.confidence,
                    passes=passes,
                    failures=fails,
                    not_run=sum(x is None for x in res),
                    success_estimate=passes / n if n else None,
                    lower_bound=lower if n else None,
                    upper_bound=upper if n else None,
                    verdict=decide(passes, n, req.probability, req.confidence),
                    more_cases_to_decide=more_cases_to_decide(
                        passes, fails, req.probability, req.confidence
                    ),
                    total_cases_zero_failures=zero_failure_cases(req.probability, req.confidence),
                )
            )
    return out


_WORSE_HIGH = {"loss_vs_optimum_lb", "perigee_error_nmi", "apogee_error_nmi", "meco_time_s"}


def tolerance_values(
    runs: list[RunRecord], methods: list[str], confidence: float = CONFIDENCE
) -> list[ToleranceValue]:
    """Order-statistic tolerance values per method, column and TOLERANCE_PROBABILITIES."""
    out = []
    for m in methods:
        mine = [r for r in runs if r.method == m and r.status not in _NOT_RUN]
        for col in TOLERANCE_COLUMNS:
            if col == "loss_vs_optimum_lb" and (m == "optimize" or "optimize" not in methods):
                continue
            vals = []
            for r in mine:
                x = r.values[col]
                if r.status in _FAILED:  # shows nothing: the worst value on either side
                    vals.append(math.nan)
                elif x is not None:
                    vals.append(float(x))
            out += [
                _tolerance(m, col, np.array(vals), p, confidence) for p in TOLERANCE_PROBABILITIES
            ]
    return out


def _tolerance(method: str, col: str, vals: np.ndarray, p: float, conf: float) -> ToleranceValue:
    n = len(vals)
    need = zero_failure_cases(p, conf)
    r = tolerance_rank(n, p, conf)
    base: dict[str, Any] = {
        "method": method,
        "column": col,
        "probability": p,
        "confidence": conf,
        "cases": n,
        "order_rank": r,
        "min_cases": need,
    }
    if r is None:
        return ToleranceValue(
            **base,
            lower_value=None,
            upper_value=None,
            note=f"sample too small: {n} cases, needs at least {need}",
        )
    failed = np.isnan(vals)
    lo_sorted = np.sort(np.where(failed, -np.inf, vals))  # failed: worst for a lower bound
    hi_sorted = np.sort(np.where(failed, np.inf, vals))
    lower, upper = float(lo_sorted[n - r]), float(hi_sorted[r - 1])
    note = f"{'' if r == 1 else f'{r}-th '}extreme of {n}"
    if not math.isfinite(lower) or not math.isfinite(upper):
        note += "; set by failed runs where not given"
    return ToleranceValue(
        **base,
        lower_value=lower if math.isfinite(lower) else None,
        upper_value=upper if math.isfinite(upper) else None,
        note=note,
    )


def campaign_verdicts(engine: Engine, campaign_id: int) -> VerdictsOut:
    """The verdict table and tolerance values of a stored campaign (LookupError: unknown)."""
    with engine.connect() as conn:
        row = conn.execute(
            sa.select(Campaign.definition, Campaign.n_cases).where(Campaign.id == campaign_id)
        ).first()
    if row is None:
        raise LookupError(f"no campaign {campaign_id}")
    d = CampaignDefinition.model_validate(row.definition)
    runs = load_runs(engine, campaign_id)
    notes = [
        "failed and timed-out runs count as failures of every requirement; queued, "
        "running and cancelled runs as not run",
        "not met: the one-sided upper bound is below the required probability",
    ]
    if any(_needs_optimum(r) for r in d.requirements) and "optimize" not in d.methods:
        notes.append("loss vs optimum: not judged, the campaign has no optimize method")
    return VerdictsOut(
        campaign_id=campaign_id,
        n_cases=row.n_cases,
        complete=not any(r.status in PENDING_RUN_STATUSES for r in runs),
        verdicts=method_verdicts(runs, d),
        tolerance_values=tolerance_values(runs, d.methods),
        method_notes=notes,
    )


def pending_verdicts(v: VerdictsOut) -> list[Verdict]:
    """The undecided verdicts (what `--until-decided` waits for)."""
    return [x for x in v.verdicts if x.verdict == "undecided"]
