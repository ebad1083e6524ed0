"""API latency while a campaign flies: pollers on a campaign's status,
cases and stats while the worker's pool keeps every core busy.

    python -m bench.bench_latency [--cases 200] [--workers 2] [--api-workers 1[,2,...]]
        [--seconds 30] [--status-clients 16] [--cases-clients 8] [--stats-clients 8]
        [--write-docs]

Starts a real `ascent serve --with-worker --workers N --api-workers M` on a temporary SQLite
store, submits a campaign of `--cases` cases flown by pc and openloop (an explicit open-loop
table: no nominal optimization), waits until its first runs are done (so every route has
data), then runs concurrent httpx clients for `--seconds`, each in a loop on its route:

* `GET /api/v1/campaigns/{id}`,
* `GET /api/v1/campaigns/{id}/cases?limit=100`,
* `GET /api/v1/campaigns/{id}/stats`,

and prints per route: clients, requests/s, errors, p50, p99, max. Several `--api-workers`
(comma-separated) measure one server after the other, each with its own campaign;
`--write-docs` writes their table as docs/results/bench_latency.md. The load generator is one
asyncio process at normal priority, each client a bare HTTP/1.1 keep-alive connection of its
own (asyncio streams: httpx's shared pool cost more CPU per request than the server did); it
still competes for the CPU as the users' browsers would not: the figures are an upper bound.
It warns if the campaign ran out of runs before the end (then the cores were not busy
throughout: give more `--cases`).
"""

import argparse
import asyncio
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np

from bench import docs_table
from sim_core.models import constants as C

REPO = Path(__file__).resolve().parents[1]
FAST_SETTINGS = {
    "alpha_table_deg": list(C.ALPHA_TABLE_NOMINAL_DEG),
    "meco_velocity_fps": C.MECO_VELOCITY_NOMINAL_FPS,
}


@dataclass
class Route:
    name: str
    path: str
    clients: int
    latencies_s: list[float] = field(default_factory=list)
    errors: int = 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _serve(tmp: Path, port: int, workers: int, api_workers: int) -> subprocess.Popen[bytes]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ASCENT_API_TOKEN")}
    env["PYTHONPATH"] = str(REPO)
    cmd = [sys.executable, "-m", "service.cli", "serve", "--port", str(port), "--with-worker"]
    cmd += ["--workers", str(workers), "--api-workers", str(api_workers)]
    cmd += ["--data-dir", str(tmp / "data"), "--log-level", "warning"]
    log = open(tmp / "serve.log", "wb")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=log, start_new_session=True)


def stop(proc: subprocess.Popen[bytes]) -> None:
    """Stop a server started by `_serve` (SIGINT to its group, SIGKILL after 30 s)."""
    os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)


def _wait(pred, timeout_s: float, what: str) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        try:
            if pred():
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise SystemExit(f"bench_latency: {what} not within {timeout_s:g} s")


async def _get(conn: tuple[asyncio.StreamReader, asyncio.StreamWriter], request: bytes) -> int:
    """One keep-alive HTTP/1.1 GET on `conn`: its status code (the body read and dropped)."""
    reader, writer = conn
    writer.write(request)
    status = await reader.readline()
    length = 0
    while (line := await reader.readline()) not in (b"\r\n", b""):
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            length = int(value)
    await reader.readexactly(length)
    return int(status.split()[1])


async def _client(host: str, port: int, route: Route, t_end: float) -> None:
    """A poller: its route in a loop on one keep-alive connection (a new one after an error)."""
    request = f"GET {route.path} HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n".encode()
    conn = None
    while time.monotonic() < t_end:
        t0 = time.perf_counter()
        try:
            conn = conn or await asyncio.open_connection(host, port)
            ok = await asyncio.wait_for(_get(conn, request), 60.0) == 200
        except (OSError, ValueError, IndexError, asyncio.IncompleteReadError, TimeoutError):
            ok = False
            if conn is not None:
                conn[1].close()
            conn = None
        route.latencies_s.append(time.perf_counter() - t0)
        route.errors += not ok
    if conn is not None:
        conn[1].close()


async def poll(base: str, routes: list[Route], seconds: float) -> None:
    """Every route's clients polling it for `seconds`, each on its own connection."""
    url = httpx.URL(base)
    host, port = url.host, url.port or 80
    t_end = time.monotonic() + seconds
    await asyncio.gather(*(_client(host, port, r, t_end) for r in routes for _ in range(r.clients)))


def _ms(x: float) -> str:
    return f"{1000 * x:,.0f} ms"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--api-workers",
        default="1",
        help="the API's server processes; several, comma-separated, one server after the other",
    )
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--status-clients", type=int, default=16)
    ap.add_argument("--cases-clients", type=int, default=8)
    ap.add_argument("--stats-clients", type=int, default=8)
    docs_table.add_flag(ap)
    args = ap.parse_args()
    stamp = docs_table.Stamp.now() if args.write_docs else None
    rows: list[list[object]] = []
    notes: list[str] = []
    for api_workers in (int(n) for n in args.api_workers.split(",")):
        routes, note = _measure(args, api_workers)
        notes.append(note)
        print("| route | clients | requests/s | errors | p50 | p99 | max |")
        print("|---|---|---|---|---|---|---|")
        for r in routes:
            row = table_row(r, args.seconds)
            print("| " + " | ".join(str(x) for x in row) + " |")
            rows.append([api_workers, *row])
    if stamp is not None:
        path = docs_table.write(
            "bench_latency",
            "API latency while a campaign flies",
            stamp,
            header=[
                "API processes",
                "route",
                "clients",
                "requests/s",
                "errors",
                "p50",
                "p99",
                "max",
            ],
            rows=rows,
            notes=[
                *notes,
                "each client polls its route in a loop (one asyncio load generator at normal "
                "priority, on the same machine: an upper bound)",
                "the goal: p99 under 250 ms on every route with both cores flying runs",
            ],
        )
        print(f"bench_latency: wrote {path}")


def table_row(r: Route, seconds: float) -> list[object]:
    lat = np.array(r.latencies_s)
    return [
        r.name,
        r.clients,
        f"{len(lat) / seconds:.0f}",
        r.errors,
        _ms(float(np.percentile(lat, 50))),
        _ms(float(np.percentile(lat, 99))),
        _ms(float(lat.max())),
    ]


def _measure(args: argparse.Namespace, api_workers: int) -> tuple[list[Route], str]:
    """One server with `api_workers` API processes: its routes' latencies, and a line of what
    the pool did meanwhile."""
    with tempfile.TemporaryDirectory(prefix="ascent-bench-latency-") as d:
        tmp = Path(d)
        port = _free_port()
        base = f"http://127.0.0.1:{port}"
        proc = _serve(tmp, port, args.workers, api_workers)
        try:
            _wait(
                lambda: httpx.get(base + "/healthz").json()["worker"]["alive"] > 0,
                120,
                "server and worker up",
            )
            body = {
                "cases": args.cases,
                "seed": 1,
                "methods": ["pc", "openloop"],
                "settings": FAST_SETTINGS,
            }
            cid = httpx.post(base + "/api/v1/campaigns", json=body).raise_for_status().json()["id"]
            camp = f"/api/v1/campaigns/{cid}"

            def done() -> int:
                counts = httpx.get(base + camp).json()["counts"]
                return sum(c.get("done", 0) for c in counts.values())

            _wait(lambda: done() >= 2 * args.workers, 300, "the first runs done")
            routes = [
                Route("status", camp, args.status_clients),
                Route("cases", f"{camp}/cases?limit=100", args.cases_clients),
                Route("stats", f"{camp}/stats", args.stats_clients),
            ]
            before = done()
            load = os.getloadavg()[0]
            asyncio.run(poll(base, routes, args.seconds))
            after = done()
        finally:
            stop(proc)

    total = 2 * args.cases
    note = (
        f"{api_workers} API process(es), {args.workers} pool processes, {os.cpu_count()} CPUs: "
        f"load {load:.1f} when the pollers started; runs done {before} -> {after} of {total} "
        f"during the {args.seconds:g} s"
    )
    print(f"bench_latency: {note}")
    if after >= total:
        print("bench_latency: WARNING: the campaign ended during the measurement (more --cases)")
    return routes, note


if __name__ == "__main__":
    main()
