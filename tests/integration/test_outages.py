"""Reliability figure R14 (guides/reliability.md) and its SQLite sibling: the database goes
away while a campaign runs, and every process rides it out. A PostgreSQL cluster the test
owns (pg_cluster: its own port and temp dir) is stopped and started under a real `ascent
campaign run`; a real SQLite file is write-locked by this process (BEGIN IMMEDIATE) past the
worker's busy timeout."""

import dataclasses
import sqlite3
import time
from datetime import timedelta

import pytest
from campaign_testlib import Store, cli, reaped, subprocess_env, wait_for, worker_proc
from pg_cluster import Cluster, pg_bin
from servers import AscentServer

from worker.store import queue
from worker.store.db import make_engine, utcnow
from worker.store.outage import DatabaseGaveUp, Retrier


@pytest.fixture(scope="module")
def cluster():
    bin_dir = pg_bin()
    if bin_dir is None:
        pytest.skip("no PostgreSQL server binaries (initdb, pg_ctl) on this machine")
    c = Cluster(bin_dir)
    try:
        c.start()
        yield c
    finally:
        c.destroy()


def test_campaign_run_rides_out_a_postgresql_restart(cluster, tmp_path):
    """R14: `ascent campaign run` (pc, 2 pool processes) on PostgreSQL; the server is stopped
    (fast shutdown: connections cut) for 4 s mid-campaign and started again. The campaign
    finishes without a resume, every run done once with its file, at most the runs in flight
    at the stop flown again, results computed during the outage committed after it, and the
    log says so once per change."""
    url = cluster.new_database()
    p = cli(
        *("campaign", "run", "--cases", "16", "--methods", "pc", "--workers", "2", "--seed", "4"),
        *("--db", url, "--data-dir", str(tmp_path / "data")),
        env=subprocess_env(ASCENT_DB_RETRY_MAX_S="1"),
        logdir=tmp_path,
    )
    with reaped(p):
        wait_for(lambda: (tmp_path / "data" / "campaigns").exists(), 120)
        store = Store(tmp_path, url)
        wait_for(lambda: store.count(1, "done") >= 3, 240, every_s=0.2)
        store.engine.dispose()
        cluster.stop()  # -w: returns once the server is down and every connection cut
        down_at = utcnow()
        time.sleep(4.0)
        cluster.start()
        restarted_at = utcnow()
        out, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    assert "campaign 1: done" in out
    assert "Traceback" not in err
    assert "database unavailable, retrying in" in err and "(attempt 1)" in err
    assert "database reachable again" in err
    assert err.count("database unavailable") <= 3, err  # per outage seen, never per retry
    runs = store.check_all_once(1, 16)
    assert sum(r.attempt > 1 for r in runs) <= 2, [(r.case_index, r.attempt) for r in runs]
    # A run claimed before the server was down and committed after it was back. (Claimed
    # before the stop was asked for would miss the runs claimed while the server shut down,
    # and pc's 0.2 s runs may all end in that window on a loaded machine.)
    kept = [
        r
        for r in runs
        if r.attempt == 1 and r.started_at < down_at and r.finished_at > restarted_at
    ]
    assert kept, "no run in flight when the server went down was committed after the restart"
    store.engine.dispose()


def test_worker_gives_up_after_the_outage_limit_with_status_3(cluster, tmp_path):
    """A worker whose database stays down past ASCENT_DB_OUTAGE_GIVE_UP_S exits with one
    line naming the database and how to continue, status 3, no traceback."""
    url = cluster.new_database()
    store = Store(tmp_path, url)
    store.engine.dispose()
    p = worker_proc(
        store, workers=1, once=False, ASCENT_DB_OUTAGE_GIVE_UP_S="3", ASCENT_DB_RETRY_MAX_S="1"
    )
    with reaped(p):
        wait_for(lambda: "status: idle" in p.err_path.read_text(), 120)
        cluster.stop()
        try:
            _, err = p.communicate(timeout=60)
        finally:
            cluster.start()
    assert p.returncode == 3, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("ascent: error: database unreachable for "), last
    assert "ASCENT_DB_OUTAGE_GIVE_UP_S" in last and "campaign resume" in last


def test_worker_waits_for_a_sqlite_write_lock_past_its_busy_timeout(store):
    """Another process holds SQLite's write lock (BEGIN IMMEDIATE) for 4 s, eight times the
    worker's busy timeout: the worker logs the outage once, waits, and finishes every run once."""
    cid = store.create(cases=6, methods=["pc"])
    p = worker_proc(store, workers=2, ASCENT_SQLITE_BUSY_TIMEOUT_S="0.5", ASCENT_DB_RETRY_MAX_S="1")
    with reaped(p):
        wait_for(lambda: store.count(cid, "done") >= 2, 240, every_s=0.2)
        db = sqlite3.connect(store.data_dir / "ascent.db", isolation_level=None, timeout=30)
        db.execute("BEGIN IMMEDIATE")
        locked_at = utcnow()
        time.sleep(4.0)
        db.execute("ROLLBACK")
        db.close()
        _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert "database unavailable, retrying in" in err and "database is locked" in err
    assert "database reachable again" in err
    store.check_all_once(cid, 6)
    late = store.rows(
        "SELECT count(*) FROM runs WHERE campaign_id = :c AND finished_at > :t",
        c=cid,
        t=locked_at + timedelta(seconds=4),
    )[0][0]
    assert late > 0  # the campaign went on after the lock, not before it


def test_retrier_gives_up_on_an_unreachable_server_and_logs_once():
    """Nothing listens on port 1: the retries wait with growing, bounded waits, log the
    outage once, and give up after give_up_s."""
    engine = make_engine("postgresql+psycopg://nobody@127.0.0.1:1/none")
    lines: list[str] = []
    r = Retrier(lines.append, give_up_s=1.5, max_wait_s=0.4, first_wait_s=0.1)
    t0 = time.monotonic()
    with pytest.raises(DatabaseGaveUp, match=r"database unreachable for \d+ s"):
        r.call(lambda: engine.connect().close())
    assert 1.4 < time.monotonic() - t0 < 10.0
    assert len(lines) == 1 and lines[0].startswith("database unavailable, retrying in 0.")
    assert r.down


@pytest.mark.slow
def test_api_answers_503_with_a_problem_body_while_postgresql_is_down(cluster, tmp_path):
    """R14, the API: while the server is stopped every database route answers 503 with a
    problem body and Retry-After, /healthz names the database; once it is back the routes
    answer again (no restart of the API), and its log says so once each way."""
    url = cluster.new_database()
    with AscentServer(tmp_path, db_url=url) as srv, srv.client() as http:
        assert http.get("/api/v1/campaigns").status_code == 200
        cluster.stop()
        try:
            for _ in range(3):
                r = http.get("/api/v1/campaigns")
                assert r.status_code == 503, r.text
                assert r.headers["content-type"] == "application/problem+json"
                assert r.headers["retry-after"] == "5"
                body = r.json()
                assert body["detail"].startswith("database unavailable") and body["status"] == 503
                assert "Traceback" not in r.text
            h = http.get("/healthz")
            assert h.status_code == 503 and h.headers["content-type"] == "application/problem+json"
            assert h.json()["detail"].startswith("database unreachable: OperationalError")
        finally:
            cluster.start()
        assert wait_for(lambda: http.get("/api/v1/campaigns").status_code == 200, 30)
        assert http.get("/healthz").json()["database"] == "ok"
        log = srv.log()
    assert log.count("ascent api: database unavailable, answering 503 until it is back") == 1, log
    assert log.count("database reachable again") == 1, log
    assert "Traceback" not in log


def test_a_result_committed_whose_answer_was_lost_is_recognised_not_refused(store):
    """A COMMIT cut off by an outage may have gone through: storing the same result again
    (the retry) answers True and keeps its file's row; a stale attempt is still refused."""
    cid = store.create(cases=1, methods=["pc"])
    (c,) = queue.claim_runs(store.engine, "me", 1, 60.0, cid)
    values = {"wall_time_s": 1.0, "mcap_path": "campaigns/1/runs/0_pc_1.mcap", "details": {}}
    assert queue.finish_done(store.engine, c, "me", values)
    assert queue.finish_done(store.engine, c, "me", values)  # the retry of the lost answer
    stale = dataclasses.replace(c, attempt=c.attempt - 1)
    assert not queue.finish_done(store.engine, stale, "me", values | {"mcap_path": "other"})
    (row,) = store.runs(cid)
    assert (row.status, row.attempt, row.mcap_path) == ("done", 1, values["mcap_path"])
