"""The campaign commands as a user runs them: real subprocesses, a real SQLite file."""

import json

from campaign_testlib import REPO, Store, cli, subprocess_env


def run(*args, tmp_path, timeout=900):
    p = cli(*args, env=subprocess_env(), logdir=tmp_path)
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def store_args(tmp_path):
    return [
        "--db",
        f"sqlite:///{tmp_path / 'data' / 'ascent.db'}",
        "--data-dir",
        str(tmp_path / "data"),
    ]


def test_ten_case_campaign_openloop_and_optimize(tmp_path):
    """`campaign run` with openloop + optimize on 10 cases, then list, export-case (read back
    by `ascent fly --case`), rerun of one case, resume of a finished campaign."""
    sa = store_args(tmp_path)
    rc, out, err = run(
        "campaign",
        "run",
        "--cases",
        "10",
        "--seed",
        "3",
        "--methods",
        "openloop,optimize",
        "--workers",
        "2",
        *sa,
        tmp_path=tmp_path,
    )
    assert rc == 0, err
    assert "campaign 1: done" in out
    assert "ETA" in err and "optimize:" in err and "openloop:" in err
    lines = {
        ln.split()[0]: ln
        for ln in out.splitlines()
        if ln.strip().startswith(("openloop", "optimize"))
    }
    assert "458/500" in lines["optimize"]
    store = Store(tmp_path)
    runs = store.runs(1)
    assert len(runs) == 20
    assert all(r.status in ("done", "failed") for r in runs)
    assert sum(r.status == "done" for r in runs if r.method == "openloop") == 10
    assert sum(r.status == "done" for r in runs if r.method == "optimize") >= 7
    for r in runs:
        if r.status == "failed":
            assert r.failure_reason.startswith("optimization")
    store.check_invariants(1)

    rc, out, err = run("campaign", "list", *sa, tmp_path=tmp_path)
    assert rc == 0 and "done" in out and "openloop,optimize" in out

    case_file = tmp_path / "case3.json"
    rc, out, err = run(
        "campaign",
        "export-case",
        "1",
        "--case",
        "3",
        "--out",
        str(case_file),
        *sa,
        tmp_path=tmp_path,
    )
    assert rc == 0, err
    stored = json.loads(store.rows('SELECT "case" FROM cases WHERE case_index = 3')[0][0])
    assert json.loads(case_file.read_text()) == stored
    p = cli(
        "fly",
        "--case",
        str(case_file),
        "--json",
        env=subprocess_env(),
        module="service.cli",
        logdir=tmp_path,
    )
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert json.loads(out)["end_reason"]

    rc, out, err = run(
        "campaign", "rerun", "1", "--case", "3", "--method", "openloop", *sa, tmp_path=tmp_path
    )
    assert rc == 0, err
    stored_w = store.rows(
        "SELECT injected_weight_lb FROM runs WHERE case_index = 3 AND method = 'openloop'"
    )[0][0]
    assert f"injected {stored_w:.1f} lb" in out  # the re-run reproduces the stored result

    rc, out, err = run("campaign", "resume", "1", *sa, tmp_path=tmp_path)
    assert rc == 0 and "campaign 1: done" in out

    report = tmp_path / "report"
    rc, out, err = run("campaign", "report", "1", "--out", str(report), *sa, tmp_path=tmp_path)
    assert rc == 0, err
    page = (report / "index.html").read_text()
    for png in ("profiles.png", "weights.png", "apsides.png", "dispersions.png"):
        assert (report / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png in page
    assert "optimize" in page and "openloop" in page

    rc, out, err = run("campaign", "compare", "1", "1", *sa, tmp_path=tmp_path)
    assert rc == 0, err
    assert "10 paired cases, injected weight difference mean +0.0 lb" in out
    rc, out, err = run("campaign", "report", "99", "--out", str(report), *sa, tmp_path=tmp_path)
    assert rc == 2 and "99" in err and "Traceback" not in err


def test_user_errors_one_line_exit_2(tmp_path):
    sa = store_args(tmp_path)
    cases = [
        (["campaign", "run", "--cases", "0", *sa], "field cases"),
        (["campaign", "run", "--methods", "openloop,warp", *sa], "field methods"),
        (["campaign", "run", "--seed", "-4", *sa], "field seed"),
        (["campaign", "resume", "99", *sa], "no campaign 99"),
        (
            ["campaign", "export-case", "99", "--case", "0", "--out", "x.json", *sa],
            "no campaign 99",
        ),
    ]
    for args, text in cases:
        rc, out, err = run(*args, tmp_path=tmp_path, timeout=120)
        assert rc == 2, (args, err)
        assert text in err and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1, err
    assert REPO.exists()


def test_worker_runs_until_sigterm(tmp_path):
    """`ascent worker` (no --once) processes queued runs, then keeps polling until a SIGTERM,
    after which it exits cleanly."""
    import os
    import signal

    from campaign_testlib import wait_for

    store = Store(tmp_path)
    cid = store.create(cases=4, methods=["openloop"])
    p = cli(
        "worker", "--workers", "2", *store_args(tmp_path), env=subprocess_env(), logdir=tmp_path
    )
    try:
        wait_for(lambda: all(r.status == "done" for r in store.runs(cid)), 180, every_s=0.5)
        assert p.poll() is None  # still waiting for work
        os.kill(p.pid, signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    assert "stopping" in err and "4 done" in err
    store.check_invariants(cid, all_done=True)
    assert store.rows("SELECT status FROM campaigns")[0][0] == "done"
