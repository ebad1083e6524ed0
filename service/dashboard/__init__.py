"""The dashboard: pages at `/` and `/campaigns/{id}`, plots under `/api/v1/campaigns/{id}/plots/`.

`router` (from `service.dashboard.routes`) is included by `service.api.app.create_app`.
"""

from service.dashboard.routes import router

__all__ = ["router"]
