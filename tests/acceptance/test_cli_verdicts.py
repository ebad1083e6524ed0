"""`ascent campaign verdict` / `extend` and `--requirements` / `--until-decided` as a user runs
them: real subprocesses, a real SQLite file (no flight: the errors come first)."""

import json

from campaign_testlib import Store, cli, subprocess_env


def run(*args, tmp_path, timeout=300):
    p = cli(*args, env=subprocess_env(), logdir=tmp_path)
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def test_verdict_of_a_queued_campaign_and_user_errors(tmp_path):
    store = Store(tmp_path)
    cid = store.create(3, ["openloop"])
    lhs = store.create(3, ["openloop"], dispersions={"sampling": "lhs"})
    sa = ["--db", store.url, "--data-dir", str(store.data_dir)]
    rc, out, err = run("campaign", "verdict", str(cid), *sa, tmp_path=tmp_path)
    assert rc == 0, err
    assert "reaches orbit" in out and "undecided" in out and "+852 cases" in out
    rc, out, err = run("campaign", "verdict", str(cid), "--json", *sa, tmp_path=tmp_path)
    doc = json.loads(out)
    assert doc["n_cases"] == 3 and all(v["not_run"] == 3 for v in doc["verdicts"])
    rc, out, err = run(
        "campaign", "extend", str(cid), "--cases", "2", "--no-run", *sa, tmp_path=tmp_path
    )
    assert rc == 0 and "extended to 5 cases" in err
    assert store.rows("SELECT n_cases FROM campaigns WHERE id = :c", c=cid)[0][0] == 5

    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([{"kind": "column", "column": "weight", "op": ">", "value": 1}]))
    errors = [
        (["campaign", "verdict", "99", *sa], "no campaign 99"),
        (["campaign", "extend", str(lhs), "--cases", "2", *sa], "--cases: campaign 2 uses Latin"),
        (["campaign", "extend", "99", "--cases", "2", *sa], "no campaign 99"),
        (
            ["campaign", "extend", str(cid), "--cases", "2", "--until-decided", *sa],
            "--until-decided needs --max-cases",
        ),
        (
            ["campaign", "run", "--cases", "2", "--requirements", str(bad), *sa],
            "field 0.column.column",
        ),
        (
            ["campaign", "run", "--cases", "5", "--until-decided", "--max-cases", "3", *sa],
            "--max-cases 3: below",
        ),
    ]
    for args, text in errors:
        rc, out, err = run(*args, tmp_path=tmp_path, timeout=120)
        assert rc == 2, (args, err)
        assert text in err and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1, err
    assert store.rows("SELECT n_cases FROM campaigns WHERE id = :c", c=lhs)[0][0] == 3
