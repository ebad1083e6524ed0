"""`ascent serve`: the API and dashboard (uvicorn), optionally with a worker beside it.

`--with-worker` starts `ascent worker` as a child process on the same database and data
directory (given in its environment, so no password shows in `ps`), so that the worker's pool
runs in that process's main thread (worker.engine: the pool's fork server dies with the thread
that started it). The child dies with the server (PR_SET_PDEATHSIG, even on SIGKILL), and
Ctrl-C stops both: the terminal's SIGINT reaches both, and the server sends SIGTERM to the
worker when it stops and waits for it to hand its runs in flight back to the queue.
"""

import argparse
import os
import subprocess
import sys
from typing import Any

from service.cli_types import positive_int
from service.errors import UserError

WORKER_STOP_S = 30.0


def _worker_child(settings: Any, workers: int | None) -> subprocess.Popen[bytes]:
    from worker.executors import die_with_parent

    cmd = [sys.executable, "-m", "service.cli", "worker"]
    if workers:
        cmd += ["--workers", str(workers)]
    env = {k: v for k, v in os.environ.items() if k != "ASCENT_API_TOKEN"}  # not the worker's
    env |= {"ASCENT_DATABASE_URL": settings.url, "ASCENT_DATA_DIR": str(settings.data_dir)}
    return subprocess.Popen(cmd, env=env, preexec_fn=die_with_parent)  # noqa: PLW1509 - before threads


def _shown(url: str) -> str:
    """A database URL fit for a log line (no password)."""
    import sqlalchemy as sa

    return sa.make_url(url).render_as_string(hide_password=True)


def _stop(child: subprocess.Popen[bytes]) -> None:
    if child.poll() is None:
        child.terminate()
    try:
        child.wait(timeout=WORKER_STOP_S)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()


def cmd_serve(args: argparse.Namespace) -> int:
    """Serve the API (and the worker with --with-worker) until interrupted."""
    import sqlalchemy as sa
    import uvicorn

    from service.api.app import create_app
    from service.cli_campaign import _settings

    settings = _settings(args)
    try:
        app = create_app(settings)  # schema upgraded here, before the worker opens the database
    except sa.exc.SQLAlchemyError as exc:
        raise UserError(f"database {_shown(settings.url)}: {type(exc).__name__}: "
                        f"{str(exc).splitlines()[0]}") from None  # fmt: skip
    child = _worker_child(settings, args.workers) if args.with_worker else None
    auth = "token required" if settings.api_token else "no token (ASCENT_API_TOKEN unset)"
    worker = f"; worker pid {child.pid}" if child else ""
    print(f"ascent: serving http://{args.host}:{args.port}/ ({auth}); database "
          f"{_shown(settings.url)}{worker}", file=sys.stderr)  # fmt: skip
    try:
        uvicorn.run(app, host=args.host, port=args.port, log_level=args.log_level)
    finally:
        if child is not None:
            _stop(child)
    return 0


def add_serve_command(subparsers: Any) -> None:
    """Add `serve` to the `ascent` parser."""
    p = subparsers.add_parser(
        "serve",
        help="serve the HTTP API and the dashboard",
        description="Serve the HTTP API (/api/v1, docs at /api/v1/docs) and the dashboard (/). "
        "Settings from ASCENT_* variables (README); the options below override them.",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: %(default)s)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default: %(default)s)")
    p.add_argument("--with-worker", action="store_true",
                   help="also run a worker (a child process) for the queued campaigns")  # fmt: skip
    p.add_argument("--workers", type=positive_int,
                   help="with --with-worker: pool processes (default: CPUs)")  # fmt: skip
    p.add_argument("--database-url", "--db", dest="db", metavar="URL",
                   help="database URL (default: ASCENT_DATABASE_URL or "
                   "sqlite:///<data dir>/ascent.db)")  # fmt: skip
    p.add_argument("--data-dir", metavar="DIR",
                   help="data directory (default: ASCENT_DATA_DIR or ./data)")  # fmt: skip
    p.add_argument("--log-level", default="info",
                   choices=("critical", "error", "warning", "info", "debug"),
                   help="uvicorn log level (default: %(default)s)")  # fmt: skip
    p.set_defaults(func=cmd_serve)
