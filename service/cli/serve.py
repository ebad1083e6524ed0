"""`ascent serve`: the API and dashboard (uvicorn), optionally with a supervised worker.

Binding to anything but a loopback address without a token is refused (exit 2, with how to
set one), unless `--insecure-no-token` says so, which is then logged loudly.

`--with-worker` starts `ascent worker` as a child process on the same database and data
directory (given in its environment, so no password shows in `ps`), so that the worker's pool
runs in that process's main thread (worker.execution.loop: the pool's fork server dies with the
thread
that started it). `WorkerSupervisor` restarts a child that dies (any exit but a clean stop),
after a backoff of 1, 2, 4 ... 60 s (back to 1 s once a child has lived 60 s), and logs each
death and restart. The child dies with the server (PR_SET_PDEATHSIG, even on SIGKILL; the
supervisor thread that started it lives as long as the server), and Ctrl-C stops both: the
terminal's SIGINT reaches both, and the server sends SIGTERM to the worker when it stops and
waits for it to hand its runs in flight back to the queue.

Stopping takes seconds, not minutes, even with a dashboard open on a busy machine: on the
first SIGINT/SIGTERM the worker child is told to stop at once (in parallel with the server's
own shutdown), plot requests still waiting to be drawn give up with a 503
(service.dashboard.plot_cache), and uvicorn cancels what is still running after
`GRACEFUL_S` (`timeout_graceful_shutdown`).

`--api-workers N` (ASCENT_API_WORKERS) serves the API from N uvicorn worker processes on one
socket (uvicorn's multiprocess supervisor, each process building its app with `api_app`, the
settings passed in the environment); the worker child, if any, is still one, started and
stopped by this (the supervising) process. A stop signal reaches every API process: each
then gives up its waiting plot renders, and the supervisor stops the worker child at once.
Each API process keeps its own submit rate buckets (ASCENT_SUBMIT_RATE_PER_MIN is per
process) and its own caches of plots and statistics, and freezes the objects of its loaded
app out of the garbage collector's scans (`frozen`) before it serves. An address that cannot
be bound (a port in use) ends `serve` with one line naming it and the system's reason (exit
code 2); an API process that fails to start stops the others, and `serve` ends with one line
naming it (exit code 1).
"""

import argparse
import gc
import ipaddress
import logging
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from typing import Any

from service.cli import store
from service.cli.arg_types import positive_int
from service.cli.errors import UserError

WORKER_STOP_S = 30.0
GRACEFUL_S = 3  # uvicorn's timeout_graceful_shutdown: requests still running are cancelled [s]
BACKOFF_S = (1.0, 60.0)  # first and largest wait before a restart
HEALTHY_RUN_S = 60.0  # a child that lived this long resets the backoff
LOOPBACK_NAMES = frozenset({"localhost", "ip6-localhost"})
TOKEN_HOWTO = (
    "set a token first: export ASCENT_API_TOKEN=$(python3 -c 'import secrets; "
    "print(secrets.token_urlsafe(32))') (several, comma-separated, or a file in "
    "ASCENT_API_TOKEN_FILE), or pass --insecure-no-token to serve the API unauthenticated"
)


def _log(msg: str) -> None:
    print(f"ascent serve: {msg}", file=sys.stderr, flush=True)


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and localhost; False for anything else (0.0.0.0, names)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _worker_child(settings: Any, workers: int | None) -> subprocess.Popen[bytes]:
    from worker.execution.executors import die_with_parent

    cmd = [sys.executable, "-m", "service.cli", "worker"]
    if workers:
        cmd += ["--workers", str(workers)]
    secret = ("ASCENT_API_TOKEN", "ASCENT_API_TOKEN_FILE")  # not the worker's
    env = {k: v for k, v in os.environ.items() if k not in secret}
    env |= {"ASCENT_DATABASE_URL": settings.url, "ASCENT_DATA_DIR": str(settings.data_dir)}
    return subprocess.Popen(cmd, env=env, preexec_fn=die_with_parent)  # noqa: PLW1509 - before threads


def _how(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class WorkerSupervisor:
    """A thread that keeps one `ascent worker` child alive until `stop()`."""

    def __init__(self, settings: Any, workers: int | None) -> None:
        self.settings, self.workers = settings, workers
        self.child: subprocess.Popen[bytes] | None = None
        self.restarts = 0
        self._stopping = threading.Event()
        self._started = threading.Event()
        self._thread = threading.Thread(
            target=self._supervise, name="worker-supervisor", daemon=True
        )

    def start(self) -> subprocess.Popen[bytes]:
        self._thread.start()
        self._started.wait()
        assert self.child is not None
        return self.child

    def _supervise(self) -> None:
        # the child is started (and stopped) from this thread: PR_SET_PDEATHSIG fires when the
        # thread that forked it ends, so this thread outlives every child it starts
        backoff = BACKOFF_S[0]
        while True:
            self.child = _worker_child(self.settings, self.workers)
            born = time.monotonic()
            self._started.set()
            while self.child.poll() is None and not self._stopping.wait(0.2):
                pass
            if self._stopping.is_set():
                _stop(self.child)
                return
            code = self.child.returncode
            if code == 0:  # a clean stop (SIGINT/SIGTERM from the terminal): not restarted
                _log(f"worker pid {self.child.pid} stopped")
                self._stopping.wait()
                return
            if time.monotonic() - born >= HEALTHY_RUN_S:
                backoff = BACKOFF_S[0]
            self.restarts += 1
            _log(
                f"worker pid {self.child.pid} died ({_how(code)}); restarting it in "
                f"{backoff:g} s (restart {self.restarts})"
            )
            if self._stopping.wait(backoff):
                return
            backoff = min(backoff * 2.0, BACKOFF_S[1])

    def stop_soon(self) -> None:
        """Start stopping the child (from a signal handler: returns at once)."""
        self._stopping.set()

    def stop(self) -> None:
        self._stopping.set()
        self._thread.join(timeout=WORKER_STOP_S + 10.0)


def _stop(child: subprocess.Popen[bytes]) -> None:
    if child.poll() is None:
        child.terminate()
    try:
        child.wait(timeout=WORKER_STOP_S)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()


def _insecure_banner(host: str) -> None:
    line = "!" * 78
    for msg in (
        line,
        f"INSECURE: serving on {host} WITHOUT A TOKEN (--insecure-no-token):",
        "anyone who reaches this address can submit, read and cancel campaigns.",
        TOKEN_HOWTO.split(", or pass")[0] + ".",
        line,
    ):
        logging.getLogger("ascent.api").warning(msg)
        _log(msg)


def _check_exposure(host: str, tokens: tuple[str, ...], insecure: bool) -> None:
    if tokens or is_loopback(host):
        return
    if not insecure:
        raise UserError(
            f"refusing to serve on {host} (not a loopback address) without an "
            f"API token: {TOKEN_HOWTO}"
        )
    _insecure_banner(host)


def cmd_serve(args: argparse.Namespace) -> int:
    """Serve the API (and the worker with --with-worker) until interrupted."""
    import sqlalchemy as sa
    import uvicorn

    from service.api.app import create_app
    from service.api.auth import RedactTokens
    from worker.store.db import upgrade_schema

    settings = store.settings(args)
    try:
        tokens = settings.api_tokens
    except ValueError as exc:
        raise UserError(str(exc)) from None
    _check_exposure(args.host, tokens, args.insecure_no_token)
    try:
        # the schema upgraded here, before the worker (and any API process) opens the database
        if settings.api_workers == 1:
            app: Any = frozen(create_app(settings))
        else:  # each API process builds its own (api_app)
            upgrade_schema(settings.url)
            app = f"{__name__}:api_app"
    except sa.exc.SQLAlchemyError as exc:
        raise store.database_error(settings.url, exc) from None
    supervisor = WorkerSupervisor(settings, args.workers) if args.with_worker else None
    child = supervisor.start() if supervisor else None
    auth = f"{len(tokens)} token(s) accepted" if tokens else "no token (ASCENT_API_TOKEN unset)"
    worker = f"; worker pid {child.pid} (restarted if it dies)" if child else ""
    api = f"; {settings.api_workers} API processes" if settings.api_workers > 1 else ""
    print(
        f"ascent: serving http://{args.host}:{args.port}/ ({auth}); database "
        f"{store.shown(settings.url)}{worker}{api}",
        file=sys.stderr,
    )
    common = {
        "host": args.host,
        "port": args.port,
        "log_level": args.log_level,
        "timeout_graceful_shutdown": GRACEFUL_S,
    }
    if settings.api_workers > 1:
        # the API processes read their settings from the environment, as given here
        os.environ |= {
            "ASCENT_DATABASE_URL": settings.url,
            "ASCENT_DATA_DIR": str(settings.data_dir),
        }
        config = uvicorn.Config(app, factory=True, workers=settings.api_workers, **common)
        try:
            api = _supervisor(config, supervisor)
            api.run()
        finally:
            if supervisor is not None:
                supervisor.stop()
        return 0 if api.signalled else _failed_to_start(api)
    config = uvicorn.Config(app, **common)
    for name in ("uvicorn.access", "uvicorn.error"):  # after uvicorn configured its logging
        logging.getLogger(name).addFilter(RedactTokens())
    # uvicorn re-raises the signal it handled once it has shut down: SIGTERM then ends up
    # here as Ctrl-C does, so that the worker child is stopped (its runs handed back), not
    # killed with the server by the default action
    old_term = signal.signal(signal.SIGTERM, _as_interrupt)
    try:
        _server(config, supervisor).run()
    except KeyboardInterrupt:  # uvicorn re-raises the Ctrl-C it handled (as uvicorn.run does)
        pass
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if supervisor is not None:
            supervisor.stop()
    return 0


def api_app() -> Any:
    """The app of one API process of `--api-workers` (uvicorn's factory, called in that
    process once uvicorn handles its signals): settings from the environment, the log's
    tokens redacted, waiting plot renders given up on the stop signal, and the process
    killed if the supervising `ascent serve` dies."""
    from service.api.app import create_app
    from service.api.auth import RedactTokens
    from service.dashboard.routes import plot_cache
    from worker.execution.executors import die_with_parent

    die_with_parent()
    for name in ("uvicorn.access", "uvicorn.error"):
        logging.getLogger(name).addFilter(RedactTokens())
    for sig in (signal.SIGINT, signal.SIGTERM):
        uvicorns = signal.getsignal(sig)
        if callable(uvicorns):

            def close_plots(signum: int, frame: Any, then: Any = uvicorns) -> None:
                plot_cache.closing.set()
                then(signum, frame)

            signal.signal(sig, close_plots)
    return frozen(create_app())


def frozen(app: Any) -> Any:
    """`app`, with every object alive now (the loaded app: modules, CasADi functions, tables,
    some 220 000 objects) moved out of the garbage collector's reach (`gc.freeze`): a full
    collection, which the requests' garbage sets off every few seconds, then scans only what
    came after. Scanning all of them stopped every request in flight for 100-160 ms each
    time."""
    gc.collect()
    gc.freeze()
    return app


def _as_interrupt(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def _server(config: Any, supervisor: WorkerSupervisor | None) -> Any:
    """uvicorn's server that, on the stop signal, also stops the worker child and the waiting
    plot renders at once (module docstring); uvicorn imported only by `serve`."""
    import uvicorn

    from service.dashboard.routes import plot_cache

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: Any) -> None:
            plot_cache.closing.set()
            if supervisor is not None:
                supervisor.stop_soon()
            super().handle_exit(sig, frame)

    return Server(config)


def _bind(host: str, port: int) -> socket.socket:
    """The API processes' socket on host:port, bound as uvicorn binds one (SO_REUSEADDR,
    inherited by the processes); UserError naming the address and the system's reason when
    it cannot be (a port in use)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host.strip("[]"), port))
    except OSError as exc:
        sock.close()
        raise UserError(f"cannot serve on {host}:{port}: {exc.strerror}") from None
    sock.set_inheritable(True)
    return sock


def _failed_to_start(api: Any) -> int:
    """Exit code 1 and one line when uvicorn's supervisor stopped by itself: an API process
    failed to start (its error is logged above), and the others were stopped."""
    from uvicorn.config import STARTUP_FAILURE

    pids = [p.pid for p in api.processes if p.exitcode == STARTUP_FAILURE]
    which = f"pid {', '.join(map(str, pids))}" if pids else "an API process"
    print(f"ascent: error: {which} failed to start (its error is above)", file=sys.stderr)
    return 1


def _supervisor(config: Any, supervisor: WorkerSupervisor | None) -> Any:
    """uvicorn's supervisor of the API processes that, on the stop signal, also stops the
    worker child at once (it then stops the API processes itself); `signalled` once a stop
    signal came (else it stopped because an API process failed to start)."""
    from uvicorn.supervisors import Multiprocess

    class Supervisor(Multiprocess):
        signalled = False

        def handle_int(self) -> None:
            self.signalled = True
            if supervisor is not None:
                supervisor.stop_soon()
            super().handle_int()

        def handle_term(self) -> None:
            self.signalled = True
            if supervisor is not None:
                supervisor.stop_soon()
            super().handle_term()

    return Supervisor(config, sockets=[_bind(config.host, config.port)])


def add_serve_command(subparsers: Any) -> None:
    """Add `serve` to the `ascent` parser."""
    p = subparsers.add_parser(
        "serve",
        help="serve the HTTP API and the dashboard",
        description="Serve the HTTP API (/api/v1, docs at /api/v1/docs) and the dashboard (/). "
        "Settings from ASCENT_* variables (README); the options below override them.",
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default: %(default)s; another than loopback needs "
        "ASCENT_API_TOKEN or --insecure-no-token)",
    )
    p.add_argument("--port", type=int, default=8000, help="TCP port (default: %(default)s)")
    p.add_argument(
        "--insecure-no-token",
        action="store_true",
        help="serve a non-loopback address without a token (logged loudly)",
    )
    p.add_argument(
        "--with-worker",
        action="store_true",
        help="also run a worker (a child process, restarted if it dies) for the queued campaigns",
    )
    p.add_argument(
        "--workers", type=positive_int, help="with --with-worker: pool processes (default: CPUs)"
    )
    p.add_argument(
        "--api-workers",
        type=positive_int,
        metavar="N",
        help="API server processes on the one port (default: ASCENT_API_WORKERS or 1); the "
        "worker of --with-worker is one whatever N",
    )
    store.add_options(p)
    p.add_argument(
        "--log-level",
        default="info",
        choices=("critical", "error", "warning", "info", "debug"),
        help="uvicorn log level (default: %(default)s)",
    )
    p.set_defaults(func=cmd_serve)
