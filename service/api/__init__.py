"""The HTTP API (FastAPI, under /api/v1): submit, watch, cancel and export campaigns.

`service.api.app.create_app(settings)` builds the app; `ascent serve` runs it with uvicorn.
"""
