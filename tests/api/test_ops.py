"""Issue 16 against real `ascent serve` processes on 127.0.0.1: a non-loopback bind without a
token is refused; a token in a URL is exchanged for the cookie and never printed in the log;
several tokens (rotation); the Idempotency-Key contract (same body: the first campaign, 200;
another body: 422 naming the key); the submit rate limit (429 + Retry-After under a burst); a
SIGKILLed worker child is restarted, the campaign finishes with nothing run twice, and
/healthz is 503 while no worker lives and 200 again after."""

import os
import signal
import subprocess
import sys
import time

import httpx
from apilib import fast_body, problem, wait_final
from servers import REPO, AscentServer, children, free_port, server_env

TOKEN = "tok-in-url-5f1c2e9a7b"


def test_non_loopback_bind_without_token_is_refused(tmp_path):
    args = [
        sys.executable,
        "-m",
        "service.cli",
        "serve",
        "--host",
        "0.0.0.0",
        "--port",
        str(free_port()),
        "--data-dir",
        str(tmp_path / "data"),
    ]
    p = subprocess.run(args, cwd=REPO, env=server_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert "refusing to serve on 0.0.0.0" in p.stderr and "ASCENT_API_TOKEN" in p.stderr
    assert "--insecure-no-token" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "data" / "ascent.db").exists()  # refused before anything was opened


def test_insecure_no_token_serves_and_says_so_loudly(tmp_path):
    port = free_port()
    args = [
        sys.executable,
        "-m",
        "service.cli",
        "serve",
        "--host",
        "0.0.0.0",
        "--port",
        str(port),
        "--data-dir",
        str(tmp_path / "data"),
        "--insecure-no-token",
    ]
    err = tmp_path / "err"
    with open(err, "w") as f:
        proc = subprocess.Popen(
            args,
            cwd=REPO,
            env=server_env(),
            stderr=f,
            stdout=subprocess.DEVNULL,
            start_new_session=True,
        )
    try:
        t_end = time.monotonic() + 90
        while True:
            assert proc.poll() is None, err.read_text()
            try:
                if httpx.get(f"http://127.0.0.1:{port}/api/v1/campaigns").status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < t_end, err.read_text()
            time.sleep(0.2)
        assert "INSECURE: serving on 0.0.0.0 WITHOUT A TOKEN" in err.read_text()
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=60)


def test_token_in_url_becomes_the_cookie_and_never_reaches_the_log(tmp_path):
    with AscentServer(tmp_path, token=f"old-token,{TOKEN}", log_level="info") as srv:
        url = f"{srv.url}/api/v1/campaigns?limit=2&token={TOKEN}"
        r = httpx.get(url, follow_redirects=False)
        assert r.status_code == 303 and r.headers["location"] == "/api/v1/campaigns?limit=2"
        assert f"ascent_token={TOKEN}" in r.headers["set-cookie"]
        assert "httponly" in r.headers["set-cookie"].lower()
        with httpx.Client(base_url=srv.url, follow_redirects=True) as browser_like:
            page = browser_like.get(f"/?token={TOKEN}")  # follows the redirect, keeps the cookie
            assert page.status_code == 200 and "token" not in str(page.url)
            assert browser_like.get("/api/v1/campaigns").status_code == 200  # by the cookie
        assert httpx.get(f"{srv.url}/api/v1/campaigns?token=wrong").status_code == 401
        for tok in ("old-token", TOKEN):  # rotation: both tokens are accepted
            auth = {"Authorization": f"Bearer {tok}"}
            ok = httpx.get(f"{srv.url}/api/v1/campaigns", headers=auth)
            assert ok.status_code == 200, tok
        time.sleep(0.5)  # the access log lines are written
        log = srv.log()
        assert "GET /api/v1/campaigns?limit=2&token=[redacted]" in log, log  # logged, redacted
        assert TOKEN not in log


def test_idempotency_key_same_body_replays_other_body_is_422(tmp_path):
    with AscentServer(tmp_path) as srv, srv.client() as c:
        key = {"Idempotency-Key": "reuse-me"}
        first = c.post("/api/v1/campaigns", json=fast_body(cases=3, seed=4), headers=key)
        assert first.status_code == 201
        same = c.post("/api/v1/campaigns", json=fast_body(cases=3, seed=4), headers=key)
        assert same.status_code == 200 and same.json()["id"] == first.json()["id"]
        other = c.post("/api/v1/campaigns", json=fast_body(cases=3, seed=5), headers=key)
        (err,) = problem(other, 422)["errors"]
        assert err["loc"] == ["header", "idempotency-key"] and "'reuse-me'" in err["msg"]
        assert c.get("/api/v1/campaigns").json()["total"] == 1  # nothing else stored
        # the same definition spelled otherwise (keys reordered, a default given) is the same
        reordered = {"seed": 4, **fast_body(cases=3, seed=4), "max_attempts": 3}
        again = c.post("/api/v1/campaigns", json=reordered, headers=key)
        assert again.status_code == 200 and again.json()["id"] == first.json()["id"]


def test_submit_burst_is_rate_limited_with_retry_after(tmp_path):
    with AscentServer(tmp_path, ASCENT_SUBMIT_RATE_PER_MIN="5") as srv, srv.client() as c:
        codes = [c.post("/api/v1/campaigns", json=fast_body()) for _ in range(8)]
        assert [r.status_code for r in codes[:5]] == [201] * 5
        limited = [r for r in codes[5:] if r.status_code == 429]
        assert len(limited) >= 2, [r.status_code for r in codes]
        assert int(limited[0].headers["retry-after"]) >= 1
        assert "ASCENT_SUBMIT_RATE_PER_MIN" in problem(limited[0], 429)["detail"]
        assert c.get("/api/v1/campaigns").json()["total"] == 5
        assert c.get("/api/v1/campaigns/1").status_code == 200  # reads are not limited


def _children(pid: int) -> list[int]:
    return children(pid)  # the worker child is started by the server's supervisor thread


def _health(srv: AscentServer) -> tuple[int, dict]:
    r = httpx.get(srv.url + "/healthz", timeout=10)
    return r.status_code, r.json()


def test_killed_worker_child_is_restarted_and_the_campaign_finishes_once(tmp_path):
    srv = AscentServer(tmp_path, with_worker=True, workers=1).start()
    try:
        assert srv.proc is not None
        with srv.client() as c:
            cases = 15  # enough that the kill after 3 lands mid-campaign
            cid = c.post("/api/v1/campaigns", json=fast_body(cases=cases)).json()["id"]
            t_end = time.monotonic() + 180
            while c.get(f"/api/v1/campaigns/{cid}").json()["counts"]["openloop"]["done"] < 3:
                assert time.monotonic() < t_end, srv.log()
                time.sleep(0.1)
            code, h = _health(srv)
            assert code == 200 and h["worker"]["alive"] == 1, h
            (worker,) = _children(srv.proc.pid)
            os.kill(worker, signal.SIGKILL)
            seen_503 = None
            while seen_503 is None:  # nothing lives now, and runs wait
                code, h = _health(srv)
                if code == 503:
                    seen_503 = h
                assert time.monotonic() < t_end, (code, h)
                time.sleep(0.05)
            assert seen_503["work_waiting"] and seen_503["worker"]["alive"] == 0
            assert "no worker running" in seen_503["detail"]
            while _health(srv)[0] != 200:  # the restarted worker heart-beats
                assert time.monotonic() < t_end, srv.log()
                time.sleep(0.1)
            (new_worker,) = _children(srv.proc.pid)
            assert new_worker != worker
            camp = wait_final(c, cid, timeout_s=180)
            assert camp["status"] == "done" and camp["counts"]["openloop"]["done"] == cases
            runs = [
                i["runs"]["openloop"]
                for i in c.get(f"/api/v1/campaigns/{cid}/cases", params={"limit": 100}).json()[
                    "items"
                ]
            ]
            again = [r for r in runs if r["attempt"] != 1]
            assert len(runs) == cases and len(again) <= 1, runs  # only the one in flight
        mcaps = list((srv.data_dir / f"campaigns/{cid}/runs").glob("*.mcap"))
        assert len(mcaps) == cases  # one result per run: none flown twice to the end
        assert f"worker pid {worker} died (killed by SIGKILL); restarting it" in srv.log()
        code, clean = srv.stop()
        assert code == 0 and clean, srv.log()
    finally:
        srv.kill()
