"""The dashboard (pages at /, plots under /api/v1/campaigns/{id}/plots/): filled in later."""

from fastapi import APIRouter

router = APIRouter()
