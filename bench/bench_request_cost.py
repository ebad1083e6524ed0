"""The server's cost of one poll of a campaign's status, cases and stats, with no other load.

    python -m bench.bench_request_cost [--cases 200] [--requests 300] [--rounds 5]
        [--store DIR] [--pollers-s S] [--profile S]

Flies a campaign of `--cases` cases by pc and openloop (bench_latency's explicit open-loop
table) with `ascent campaign run` into a store (with `--store DIR`, once: a later run reuses
DIR), then starts a real `ascent serve` with no worker on a copy of it and sends `--requests`
sequential requests to each route from one keep-alive client:

* `GET /api/v1/campaigns/{id}` (status),
* `GET /api/v1/campaigns/{id}/cases?limit=100` (cases),
* `GET /api/v1/campaigns/{id}/stats` (stats: the cached table, as between two finishes),

and prints per route the server's CPU time per request [ms] (user + system of the server's
processes over the route's requests: what bounds the requests/s of closed-loop pollers on
busy cores, and what load on the machine does not change much) and the median and p90 of a
request's round trip [ms] (one client, no worker: the server's cost plus the loopback's and
the client's, the more so on a loaded machine). The requests go in `--rounds` rounds of
`--requests / --rounds` per route, the routes taking turns. It also prints the
uncached statistics' cost (worker.analysis.stats.method_stats, what the first stats poll
after a run finishes pays) and the load average before and after. With `--pollers-s S`, it
then runs bench_latency's closed-loop pollers on the quiet server for S seconds (p50, p99 per
route: the cost of concurrency without the pool's). With `--profile S`, it then
polls each route for S seconds while py-spy (if installed) samples the server, and prints the
functions with the largest shares of its busy samples (threads waiting for work left out; a
thread in SQLite or in a socket write counts).
"""

import argparse
import asyncio
import json
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import psutil

from bench import bench_latency as latency
from sim_core.models import constants as C

REPO = Path(__file__).resolve().parents[1]
SITE = str(Path(httpx.__file__).parents[1]) + "/"  # shortened away in the profile's lines
IDLE = ("Condition.wait", "Runner.run", "EpollSelector.select", "select ")
PROFILE_LINES = 45
FAST_SETTINGS = {
    "alpha_table_deg": list(C.ALPHA_TABLE_NOMINAL_DEG),
    "meco_velocity_fps": C.MECO_VELOCITY_NOMINAL_FPS,
}


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ASCENT_API_TOKEN")}
    env["PYTHONPATH"] = str(REPO)
    return env


def _fly(store: Path, cases: int) -> None:
    """A campaign of `cases` cases x (pc, openloop) flown into `store`/data."""
    body = {"cases": cases, "seed": 1, "methods": ["pc", "openloop"], "settings": FAST_SETTINGS}
    store.mkdir(parents=True, exist_ok=True)
    definition = store / "campaign.json"
    definition.write_text(json.dumps(body))
    cmd = [sys.executable, "-m", "service.cli", "campaign", "run", "--definition"]
    cmd += [str(definition), "--data-dir", str(store / "data")]
    print(f"bench_request_cost: flying {cases} cases x 2 methods into {store}", file=sys.stderr)
    with open(store / "run.log", "wb") as log:
        subprocess.run(cmd, env=_env(), stdout=log, stderr=log, check=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _serve(data: Path, port: int) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", "service.cli", "serve", "--port", str(port)]
    cmd += ["--data-dir", str(data), "--log-level", "warning"]
    log = open(data.parent / "serve.log", "wb")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(cmd, env=_env(), stdout=log, stderr=log, start_new_session=True)


def _up(base: str, timeout_s: float = 120.0) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        try:
            if httpx.get(base + "/healthz").status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    raise SystemExit(f"bench_request_cost: server not up within {timeout_s:g} s")


def _paths(campaign_id: int) -> dict[str, str]:
    camp = f"/api/v1/campaigns/{campaign_id}"
    return {"status": camp, "cases": f"{camp}/cases?limit=100", "stats": f"{camp}/stats"}


def _cpu_s(server: psutil.Process) -> float:
    """User + system CPU time of the server and its children so far [s]."""
    procs = [server, *server.children(recursive=True)]
    return sum(t.user + t.system for t in (p.cpu_times() for p in procs))


def _time(
    http: httpx.Client, server: psutil.Process, paths: dict[str, str], requests: int, rounds: int
) -> tuple[dict[str, list[float]], dict[str, float]]:
    """({route: round trips [s]}, {route: server CPU time per request [s]}), in `rounds`
    rounds of the routes in turn (a change of the machine's load hits them alike)."""
    trips: dict[str, list[float]] = {name: [] for name in paths}
    cpu: dict[str, float] = dict.fromkeys(paths, 0.0)
    for path in paths.values():  # warm: connections, caches
        for _ in range(5):
            http.get(path).raise_for_status()
    per_round = max(1, requests // rounds)
    for _ in range(rounds):
        for name, path in paths.items():
            c0 = _cpu_s(server)
            for _ in range(per_round):
                t0 = time.perf_counter()
                r = http.get(path)
                trips[name].append(time.perf_counter() - t0)
                r.raise_for_status()
            cpu[name] += _cpu_s(server) - c0
    return trips, {name: c / len(trips[name]) for name, c in cpu.items()}


def _uncached_stats_s(data: Path, campaign_id: int, repeats: int = 20) -> float:
    """The median time of worker.analysis.stats.method_stats on the campaign [s]."""
    from worker.analysis.stats import method_stats
    from worker.store.db import make_engine

    eng = make_engine(f"sqlite:///{data / 'ascent.db'}", for_reads=True)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        method_stats(eng, campaign_id)
        times.append(time.perf_counter() - t0)
    eng.dispose()
    return statistics.median(times)


def _busy_stacks(raw: str) -> Counter[tuple[str, ...]]:
    """py-spy's raw (collapsed) stacks, line numbers dropped, without the idle ones (a
    threadpool thread waiting for work, the event loop in its select)."""
    stacks: Counter[tuple[str, ...]] = Counter()
    for line in raw.splitlines():
        stack, _, n = line.rpartition(" ")
        frames = tuple(re.sub(r":\d+\)$", ")", f) for f in stack.split(";"))
        if not frames[-1].startswith(IDLE):
            stacks[frames] += int(n)
    return stacks


def _profile(base: str, server: psutil.Process, paths: dict[str, str], seconds: float) -> None:
    """Each route polled for `seconds` while py-spy samples the server: the functions with
    the largest shares of its busy samples (inclusive)."""
    spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(spy).is_file():
        raise SystemExit("bench_request_cost: --profile needs py-spy (pip install py-spy)")
    for name, path in paths.items():
        out = Path(tempfile.mkdtemp()) / "stacks.txt"
        cmd = [spy, "record", "--idle", "-r", "200", "-d", str(int(seconds)), "-f", "raw"]
        cmd += ["-o", str(out)]
        sampler = subprocess.Popen([*cmd, "-p", str(server.pid)], stdout=subprocess.DEVNULL)
        with httpx.Client(base_url=base, timeout=60.0) as http:
            while sampler.poll() is None:
                http.get(path).raise_for_status()
        stacks = _busy_stacks(out.read_text())
        total = sum(stacks.values())
        inclusive: Counter[str] = Counter()
        for frames, n in stacks.items():
            for f in set(frames):
                inclusive[f] += n
        print(f"\n## {name}: {total} busy samples; inclusive share")
        for f, n in inclusive.most_common(PROFILE_LINES):
            print(f"{100 * n / total:5.1f}% {f.replace(SITE, '')[:150]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--requests", type=int, default=300, help="per route")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--store", type=Path, help="the flown store, kept and reused")
    ap.add_argument(
        "--pollers-s",
        type=float,
        default=0.0,
        metavar="S",
        help="then bench_latency's pollers for S seconds",
    )
    ap.add_argument(
        "--profile", type=float, default=0.0, metavar="S", help="py-spy each route for S seconds"
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="ascent-bench-request-cost-") as d:
        tmp = Path(d)
        store = args.store or tmp / "store"
        if not (store / "data" / "ascent.db").is_file():
            _fly(store, args.cases)
        data = tmp / "serve" / "data"
        data.mkdir(parents=True)
        shutil.copy(store / "data" / "ascent.db", data / "ascent.db")
        port = _free_port()
        base = f"http://127.0.0.1:{port}"
        proc = _serve(data, port)
        try:
            _up(base)
            server = psutil.Process(proc.pid)
            with httpx.Client(base_url=base, timeout=60.0) as http:
                camp = http.get("/api/v1/campaigns", params={"limit": 1}).json()["items"][0]
                paths = _paths(int(camp["id"]))
                load_before = os.getloadavg()
                trips, cpu_s = _time(http, server, paths, args.requests, args.rounds)
                load_after = os.getloadavg()
            _report(camp, trips, cpu_s, data, (load_before, load_after))
            if args.pollers_s:
                _pollers(base, server, paths, args.pollers_s)
            if args.profile:
                _profile(base, server, paths, args.profile)
        finally:
            latency.stop(proc)


def _pollers(base: str, server: psutil.Process, paths: dict[str, str], seconds: float) -> None:
    """bench_latency's closed-loop pollers (16 status, 8 cases, 8 stats) for `seconds`, on
    this server with no worker: p50 and p99 per route, and the CPU share [%] the server and
    the pollers' process took."""
    routes = [
        latency.Route("status", paths["status"], 16),
        latency.Route("cases", paths["cases"], 8),
        latency.Route("stats", paths["stats"], 8),
    ]
    me = psutil.Process()  # (the server is its child: its own times, not _cpu_s)
    c0, m0, t0 = _cpu_s(server), sum(me.cpu_times()[:2]), time.perf_counter()
    asyncio.run(latency.poll(base, routes, seconds))
    wall_s = time.perf_counter() - t0
    server_pct = 100 * (_cpu_s(server) - c0) / wall_s
    pollers_pct = 100 * (sum(me.cpu_times()[:2]) - m0) / wall_s
    print(
        f"\n{seconds:g} s of closed-loop pollers, no worker: server CPU {server_pct:.0f} %, "
        f"pollers' process {pollers_pct:.0f} % (of one core)"
    )
    print("| route | clients | requests/s | errors | p50 | p99 | max |")
    print("|---|---|---|---|---|---|---|")
    for r in routes:
        print("| " + " | ".join(str(x) for x in latency.table_row(r, seconds)) + " |")


def _report(
    camp: dict[str, Any],
    trips: dict[str, list[float]],
    cpu_s: dict[str, float],
    data: Path,
    loads: tuple[tuple[float, ...], ...],
) -> None:
    progress = camp["progress"]
    print(
        f"campaign {camp['id']}: {camp['n_cases']} cases x {len(camp['methods'])} methods, "
        f"{progress['runs_finished']} of {progress['runs_total']} runs finished"
    )
    print("| route | requests | server CPU per request | round trip median | p90 |")
    print("|---|---|---|---|---|")
    for name, lat in trips.items():
        ms = 1000 * np.array(lat)
        print(
            f"| {name} | {len(ms)} | {1000 * cpu_s[name]:.2f} ms | {np.median(ms):.2f} ms "
            f"| {np.percentile(ms, 90):.2f} ms |"
        )
    uncached_ms = 1000 * _uncached_stats_s(data, int(camp["id"]))
    print(f"stats uncached (method_stats): {uncached_ms:.2f} ms")
    before, after = (", ".join(f"{x:.2f}" for x in load) for load in loads)
    print(f"load average (1, 5, 15 min): before {before}; after {after}")


if __name__ == "__main__":
    main()
