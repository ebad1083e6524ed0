"""R3: SIGKILL the API process again and again while clients retry submits that carry an
`Idempotency-Key`: no duplicate campaign, and every acknowledged campaign runs to the end.

A submit is one transaction (campaign, cases and runs together) keyed by a unique column, so a
kill either loses the whole submit (the client's retry creates it) or none of it (the retry
finds it). The default variant kills 4 times; the slow one 15 times with more clients.
"""

import random
import threading
import time

import httpx
import pytest
from apilib import fast_body, wait_final
from servers import AscentServer

CASES = 20  # per campaign: sampling them makes a submit last long enough to be killed


def _submitter(url: str, keys: list[str], acked: dict[str, int], errors: list[str],
               retries: list[str], cases: int) -> None:  # fmt: skip
    for key in keys:
        body = fast_body(cases=cases, seed=int(key.rsplit("-", 1)[1]), name=key,
                         settings=fast_body()["settings"] | {"step_s": 5.0})  # fmt: skip
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                r = httpx.post(url + "/api/v1/campaigns", json=body, timeout=10.0,
                               headers={"Idempotency-Key": key})  # fmt: skip
            except httpx.HTTPError as exc:
                retries.append(f"{key}: {type(exc).__name__}")
                time.sleep(0.05)
                continue
            if r.status_code in (200, 201):
                acked[key] = r.json()["id"]
                break
            errors.append(f"{key}: {r.status_code} {r.text[:200]}")
            break
        else:
            errors.append(f"{key}: never acknowledged")


def _kill_while_submitting(tmp_path, kills: int, clients: int, per_client: int) -> None:
    srv = AscentServer(tmp_path).start()
    try:
        acked = _submit_under_kills(srv, kills, clients, per_client)
    finally:
        srv.kill()
    _run_all(tmp_path, acked)


def _submit_under_kills(srv: AscentServer, kills: int, clients: int, per_client: int
                        ) -> dict[str, int]:  # fmt: skip
    rng = random.Random(3)
    acked: dict[str, int] = {}
    errors: list[str] = []
    retries: list[str] = []
    keys = [[f"c{i}-{i * per_client + j}" for j in range(per_client)] for i in range(clients)]
    threads = [
        threading.Thread(target=_submitter, args=(srv.url, ks, acked, errors, retries, CASES))
        for ks in keys
    ]
    for t in threads:
        t.start()
    done_kills = 0
    while any(t.is_alive() for t in threads) and done_kills < kills:
        time.sleep(rng.uniform(0.05, 0.4))
        srv.kill()
        done_kills += 1
        srv.start()
    for t in threads:
        t.join(timeout=180)
    assert not errors, errors
    assert done_kills == kills, f"submits ended after {done_kills} kills: make them slower"
    assert set(acked) == {k for ks in keys for k in ks}
    assert retries, "no submit was interrupted by a kill"
    return acked


def _run_all(tmp_path, acked: dict[str, int]) -> None:
    with AscentServer(tmp_path, with_worker=True, workers=2) as runner, runner.client() as c:
        listed = c.get("/api/v1/campaigns", params={"limit": 100}).json()
        assert listed["total"] == len(acked), "a duplicate (or a lost) campaign"
        assert sorted(x["name"] for x in listed["items"]) == sorted(acked)
        assert {x["name"]: x["id"] for x in listed["items"]} == acked
        for cid in acked.values():
            camp = wait_final(c, cid, timeout_s=300)
            assert camp["status"] == "done" and camp["counts"]["openloop"]["done"] == CASES, camp


def test_kill_api_while_clients_retry_idempotent_submits(tmp_path):
    _kill_while_submitting(tmp_path, kills=4, clients=2, per_client=3)


@pytest.mark.slow
def test_kill_api_many_times(tmp_path):
    _kill_while_submitting(tmp_path, kills=15, clients=3, per_client=6)
