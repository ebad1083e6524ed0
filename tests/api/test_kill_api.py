"""SIGKILL the API process again and again while clients retry submits that carry an
`Idempotency-Key`: no duplicate campaign, and every acknowledged campaign runs to the end.

A submit is one transaction (campaign, cases and runs together) keyed by a unique column, so a
kill either loses the whole submit (the client's retry creates it) or none of it (the retry
finds it: a 200 with the same id). The killer waits for a submit in flight and kills within
30 ms of it, so kills land inside requests (about 50 ms each: a submit only enqueues). The
default variant kills 4 times; the slow one 15 times with more clients; each client has
enough submits to outlast the kills (a server restart takes about a second).
"""

import random
import threading
import time
from dataclasses import dataclass, field

import httpx
import pytest
from apilib import fast_body, wait_final
from servers import AscentServer

CASES = 5  # per campaign: what is checked is the submits (a kill never cuts a campaign's runs)


@dataclass
class Submits:
    acked: dict[str, int] = field(default_factory=dict)  # key -> campaign id
    replays: int = 0  # acknowledged with 200: an earlier, cut attempt had committed
    cut: int = 0  # requests whose connection died in flight (a kill)
    refused: int = 0  # attempts while the server was down
    errors: list[str] = field(default_factory=list)
    in_flight: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)


def _submitter(url: str, keys: list[str], s: Submits) -> None:
    for key in keys:
        body = fast_body(
            cases=CASES,
            seed=int(key.rsplit("-", 1)[1]),
            name=key,
            settings=fast_body()["settings"] | {"step_s": 5.0},
        )
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            with s.lock:
                s.in_flight += 1
            try:
                r = httpx.post(
                    url + "/api/v1/campaigns",
                    json=body,
                    timeout=10.0,
                    headers={"Idempotency-Key": key},
                )
            except httpx.ConnectError:
                s.refused += 1
                time.sleep(0.02)
                continue
            except httpx.HTTPError:
                s.cut += 1
                continue
            finally:
                with s.lock:
                    s.in_flight -= 1
            if r.status_code in (200, 201):
                s.acked[key] = r.json()["id"]
                s.replays += r.status_code == 200
            else:
                s.errors.append(f"{key}: {r.status_code} {r.text[:200]}")
            break
        else:
            s.errors.append(f"{key}: never acknowledged")


def _submit_under_kills(srv: AscentServer, kills: int, clients: int, per_client: int) -> Submits:
    rng = random.Random(3)
    s = Submits()
    keys = [[f"c{i}-{i * per_client + j}" for j in range(per_client)] for i in range(clients)]
    threads = [threading.Thread(target=_submitter, args=(srv.url, ks, s)) for ks in keys]
    for t in threads:
        t.start()
    done_kills = 0
    while any(t.is_alive() for t in threads) and done_kills < kills:
        while s.in_flight == 0 and any(t.is_alive() for t in threads):
            time.sleep(0.001)
        time.sleep(rng.uniform(0.0, 0.03))
        srv.kill()
        done_kills += 1
        srv.start()
    for t in threads:
        t.join(timeout=180)
    print(
        f"API kills: {done_kills} kills; {len(s.acked)} campaigns acknowledged ({s.replays} on a "
        f"retry that found the cut attempt's campaign); {s.cut} requests cut, {s.refused} "
        "refused while down"
    )
    assert not s.errors, s.errors
    assert done_kills == kills, f"the submits ended after {done_kills} kills"
    assert set(s.acked) == {k for ks in keys for k in ks}
    assert s.cut > 0, "no kill landed while a submit was in flight"
    return s


def _run_all(tmp_path, acked: dict[str, int]) -> None:
    with AscentServer(tmp_path, with_worker=True, workers=2) as runner, runner.client() as c:
        listed = c.get("/api/v1/campaigns", params={"limit": 100}).json()
        assert listed["total"] == len(acked), "a duplicate (or a lost) campaign"
        assert {x["name"]: x["id"] for x in listed["items"]} == acked
        for cid in acked.values():
            camp = wait_final(c, cid, timeout_s=300)
            assert camp["status"] == "done" and camp["counts"]["openloop"]["done"] == CASES, camp


def _kill_while_submitting(tmp_path, kills: int, clients: int, per_client: int) -> None:
    srv = AscentServer(tmp_path).start()
    try:
        s = _submit_under_kills(srv, kills, clients, per_client)
    finally:
        srv.kill()
    _run_all(tmp_path, s.acked)


def test_kill_api_while_clients_retry_idempotent_submits(tmp_path):
    _kill_while_submitting(tmp_path, kills=4, clients=2, per_client=8)


@pytest.mark.slow
def test_kill_api_many_times(tmp_path):
    _kill_while_submitting(tmp_path, kills=15, clients=3, per_client=16)
