"""Verdict routes: the requirements' verdicts, the sensitivity and failure attribution, and
extending a campaign by more cases (the statistics live in worker.verdicts and
worker.sensitivity)."""

from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ConfigDict, Field

from service.api import deps
from service.api.routes_campaigns import NOT_FOUND, campaign_view
from service.api.schemas import CampaignOut, ErrorOut
from service.verdict_plots import cached_sensitivity
from worker.prepare import ExtendRefused, extend_campaign
from worker.sensitivity import SensitivityOut
from worker.verdicts import VerdictsOut, campaign_verdicts

router = APIRouter(tags=["verdicts"])


class ExtendIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    cases: int = Field(ge=1, le=deps.MAX_ID, description="cases to add: k = n .. n + cases - 1")


@router.get("/campaigns/{campaign_id}/verdicts", response_model=VerdictsOut, responses=NOT_FOUND)
def verdicts(campaign_id: deps.CampaignId, eng: deps.EngineDep) -> VerdictsOut:
    """Per requirement and method: passes, failures, not run, the estimate, the one-sided
    Clopper-Pearson bounds, the verdict (met / not met / undecided) and the further cases that
    would decide it; order-statistic tolerance values per result column."""
    deps.campaign_or_404(eng, campaign_id)
    return campaign_verdicts(eng, campaign_id)


@router.get(
    "/campaigns/{campaign_id}/sensitivity", response_model=SensitivityOut, responses=NOT_FOUND
)
def sensitivity(campaign_id: deps.CampaignId, eng: deps.EngineDep) -> SensitivityOut:
    """Per method and outcome, SALib's delta (with its interval) and PAWN indices and the
    Spearman correlation of each dispersed variable; the failure attribution and worst runs.
    Computed from the campaign's own samples (given data), once per state of its runs."""
    deps.campaign_or_404(eng, campaign_id)
    return cached_sensitivity(eng, campaign_id)


@router.post(
    "/campaigns/{campaign_id}/extend",
    response_model=CampaignOut,
    responses=NOT_FOUND | {422: {"model": ErrorOut, "description": "cannot be extended"}},
)
def extend(
    campaign_id: deps.CampaignId, body: ExtendIn, eng: deps.EngineDep, st: deps.SettingsDep
) -> Any:
    """Add `cases` cases (the draws a campaign created that large would have) and queue their
    runs. Refused (422) for surveys, Latin hypercube sampling, cancelled campaigns and past
    ASCENT_MAX_CASES."""
    deps.campaign_or_404(eng, campaign_id)
    try:
        extend_campaign(eng, campaign_id, body.cases, st.max_cases, sample=False)
    except ExtendRefused as exc:
        raise RequestValidationError(
            [{"loc": ("body", exc.field), "msg": str(exc), "type": "value_error"}]
        ) from None
    except ValueError as exc:
        raise HTTPException(422, f"field cases: draws give an invalid case: {exc}") from None
    return campaign_view(eng, campaign_id)
