"""Settings of the campaign engine: one `Settings` model read from `ASCENT_*` variables.

A plain pydantic model filled from `os.environ` (no pydantic-settings dependency):

* `ASCENT_DATA_DIR`       data directory (MCAP files, default database)   default `./data`
* `ASCENT_DATABASE_URL`   SQLAlchemy URL                 default `sqlite:///<data_dir>/ascent.db`
* `ASCENT_MAX_CASES`      the largest campaign accepted                    default 100000
* `ASCENT_LEASE_S`        how long a claim holds without a heartbeat [s]   default 60
* `ASCENT_POLL_S`         idle wait of a worker between queue polls [s]    default 0.5
* `ASCENT_EXECUTOR`       where runs execute: `local` (process pool) or `dask://HOST:PORT`
                          (a dask.distributed scheduler)                   default `local`
* `ASCENT_API_TOKEN`      bearer token(s) the API requires, comma-separated (several: key
                          rotation; empty: no auth)                        default empty
* `ASCENT_API_TOKEN_FILE` a file of more tokens (one per line or comma-separated)  default none
* `ASCENT_MAX_BODY_BYTES` the largest request body the API reads [bytes]   default 1048576
* `ASCENT_IDEMPOTENCY_TTL_S` how long an Idempotency-Key is remembered [s]  default 86400
* `ASCENT_SUBMIT_RATE_PER_MIN` submits per client and minute (0: no limit) default 60
* `ASCENT_WORKER_STALE_S` a worker heartbeat older than this is no worker [s]  default 30
"""

import os
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator

from worker.executors import parse_executor

ENV_PREFIX = "ASCENT_"


class Settings(BaseModel):
    """Engine settings; `Settings.from_env()` reads them, keyword overrides win."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    data_dir: Path = Path("./data")
    database_url: str = ""
    max_cases: int = Field(100_000, ge=1)
    lease_s: float = Field(60.0, gt=0.0)
    poll_s: float = Field(0.5, gt=0.0)
    executor: str = "local"
    api_token: str = Field("", repr=False)
    api_token_file: Path | None = None
    max_body_bytes: int = Field(1_048_576, ge=1)
    idempotency_ttl_s: float = Field(86_400.0, gt=0.0)
    submit_rate_per_min: float = Field(60.0, ge=0.0)
    worker_stale_s: float = Field(30.0, gt=0.0)

    @field_validator("executor")
    @classmethod
    def _executor_spec(cls, v: str) -> str:
        return parse_executor(v)

    @classmethod
    def from_env(cls, **overrides: object) -> "Settings":
        """Values from `ASCENT_<FIELD>` variables, then `overrides` (None ignored)."""
        values: dict[str, object] = {}
        for name in cls.model_fields:
            env = os.environ.get(ENV_PREFIX + name.upper())
            if env not in (None, ""):
                values[name] = env
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls.model_validate(values)

    @property
    def api_tokens(self) -> tuple[str, ...]:
        """Every accepted token: ASCENT_API_TOKEN (comma-separated), then the token file's.
        Raises ValueError naming the file when it cannot be read."""
        raw = self.api_token
        if self.api_token_file is not None:
            try:
                raw += "," + self.api_token_file.read_text()
            except OSError as exc:
                raise ValueError(
                    f"ASCENT_API_TOKEN_FILE {self.api_token_file}: {exc.strerror}"
                ) from None
        tokens = (t.strip() for t in raw.replace("\n", ",").split(","))
        return tuple(dict.fromkeys(t for t in tokens if t))

    @property
    def url(self) -> str:
        """The database URL: the configured one, else a SQLite file in the data directory."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'ascent.db').resolve()}"
