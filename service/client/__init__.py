"""The Python client of ascent: campaigns from a notebook or a script, against a server or in
this process.

    from service.client import Client

    with Client("http://127.0.0.1:8000", token=None) as c:
        camp = c.submit(cases=20, seed=1, methods=["openloop", "pc"])
        c.wait(camp.id)                      # a progress line per method on stderr
        df = c.results(camp.id)              # pandas: one row per run (units in column names)
        print(c.verdict_table(camp.id))      # requirement x method: bound and verdict
        c.download_mcap(camp.id, 0, "pc", "case0_pc.mcap")

`LocalClient(data_dir=..., workers=...)` has the same calls without a server: a SQLite store
in `data_dir` (or `db_url`), and `wait` flies the runs here with the local worker, as
`ascent campaign run` does.

The calls (both clients):

| call | returns |
| --- | --- |
| `submit(definition=None, *, preset=None, idempotency_key=None, **fields)` | `Campaign` |
| `get(id)`, `cancel(id)`, `extend(id, cases)` | `Campaign` |
| `list(status=None)` | `list[Campaign]`, newest first |
| `wait(id, progress=True)` (`Client`: also `poll_s=1.0`, `timeout_s=None`) | the final `Campaign` |
| `results(id)` | `DataFrame`: the export (`GET .../export?format=parquet`); `attrs`: its metadata |
| `stats(id)` | `Stats`: the per-method table with the thesis' figures |
| `verdicts(id)`, `verdict_table(id)` | `Verdicts`; its verdicts as a DataFrame |
| `sensitivity(id)` | `Sensitivity`: SALib indices and failure attribution |
| `download_mcap(id, case_index, method, path)` | the `Path` written (Foxglove opens it) |
| `vehicles()` | `list[Vehicle]`: the shipped definitions and the methods that fly them |

A definition is a `worker.campaign.CampaignDefinition`, a dict of its fields, or nothing; the
keyword `fields` go over it (`submit(cases=4, methods=["openloop", "pc"])`), and over the
`preset` if one is named; what is given neither way keeps the defaults (thesis chapter 5).

The typed results are the API's own response models (`service.api.schemas`,
`worker.analysis`), so they cannot drift from what the server sends. Every error is one
exception, `ApiError`, carrying the RFC 9457 problem the server answered with (`status`,
`title`, `detail`, `type`, and for a 422 `errors`, each with the refused value's `loc`); the
in-process client raises the same problems.
"""

from service.client.http import Client
from service.client.local import LocalClient
from service.client.models import (
    ApiError,
    Campaign,
    FieldError,
    Sensitivity,
    Stats,
    Vehicle,
    Verdicts,
    verdicts_frame,
)

__all__ = [
    "ApiError",
    "Campaign",
    "Client",
    "FieldError",
    "LocalClient",
    "Sensitivity",
    "Stats",
    "Vehicle",
    "Verdicts",
    "verdicts_frame",
]
