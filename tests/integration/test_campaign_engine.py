"""The engine in this process on real SQLite files and a real process pool: a campaign end to
end, bad definitions, the MCAP files, poison cases, hangs, determinism. The
storage tests (`ON_BOTH_DATABASES`, `db_url`) also run on PostgreSQL."""

import pytest
from campaign_testlib import (
    FAST_SETTINGS,
    ON_BOTH_DATABASES,
    Store,
    kill_group,
    wait_for,
    worker_proc,
)
from pydantic import ValidationError

from worker.campaign import CampaignDefinition, definition_error, make_definition
from worker.execution.loop import Worker
from worker.execution.trajectory_log import read_mcap_summary


def run_all(store: Store, cid: int | None = None, workers: int = 2) -> None:
    Worker(store.engine, store.data_dir, workers=workers, lease_s=30).run(cid)


@ON_BOTH_DATABASES
def test_openloop_campaign_end_to_end(store):
    cid = store.create(cases=12, methods=["openloop"])
    run_all(store, cid)
    store.check_invariants(cid, all_done=True)
    runs = store.runs(cid)
    assert len(runs) == 12 and all(r.attempt == 1 for r in runs)
    assert store.rows("SELECT status FROM campaigns WHERE id = :c", c=cid)[0][0] == "done"
    # draws are typed columns and the stored case carries them
    d = store.draws(cid)
    assert all(row[1] is not None and row[-1]["altitude_gd_ft"] == row[1] for row in d)


@ON_BOTH_DATABASES
def test_mcap_of_a_run_is_readable(store):
    cid = store.create(cases=1, methods=["openloop"])
    run_all(store, cid, workers=1)
    r = store.runs(cid)[0]
    assert r.mcap_path == f"campaigns/{cid}/runs/0_openloop_1.mcap"
    summary = read_mcap_summary(store.data_dir / r.mcap_path)
    text = repr(summary)
    assert "openloop" in text and str(cid) in text


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"cases": 0}, "cases"),
        ({"methods": ["warp_drive"]}, "methods"),
        ({"methods": []}, "methods"),
        ({"methods": ["openloop", "openloop"]}, "methods"),
        ({"seed": -1}, "seed"),
        ({"task_timeout_s": float("nan")}, "task_timeout_s"),
        (
            {"dispersions": {"cd_multiplier": {"mean": 1.0, "sigma": -0.1}}},
            "dispersions.cd_multiplier.sigma",
        ),
        ({"bogus": 1}, "bogus"),
    ],
)
def test_bad_definitions_refused_with_the_field_named(fields, field):
    with pytest.raises(ValidationError) as exc:
        CampaignDefinition.model_validate(fields)
    assert definition_error(exc.value).startswith(f"field {field}:")


def test_case_limit_from_settings(monkeypatch):
    monkeypatch.setenv("ASCENT_MAX_CASES", "50")
    with pytest.raises(ValidationError) as exc:
        make_definition(cases=51)
    assert "field cases:" in definition_error(exc.value)
    assert make_definition(cases=50).cases == 50


def test_thesis_preset():
    d = make_definition("thesis")
    assert d.cases == 500 and d.max_attempts == 3
    assert d.methods == [
        "optimize",
        "pc",
        "pc-optimal",
        "openloop",
        "nn",
        "nn-thesis",
        "peg-delayed",
    ]


def test_r4_poison_cases_fail_with_reason_others_finish(store):
    """Raising, segfaulting and memory-exhausting methods are failed after max_attempts
    with their reason; the open-loop runs of the same cases all finish."""
    cid = store.create(
        cases=2,
        methods=["openloop", "fault_raise", "fault_segfault", "fault_memory"],
        max_attempts=3,
    )
    run_all(store, cid)
    store.check_invariants(cid)
    for r in store.runs(cid):
        if r.method == "openloop":
            assert r.status == "done", r.failure_reason
        else:
            assert r.status == "failed", r
            assert r.attempt >= 3 if r.method != "fault_segfault" else r.deaths == 3
        if r.method == "fault_raise":
            assert "RuntimeError: injected fault" in r.failure_reason
            assert "3 of 3 allowed" in r.failure_reason
        if r.method == "fault_segfault":
            assert r.failure_reason.startswith("worker died 3 times")
        if r.method == "fault_memory":
            assert r.failure_reason.startswith("MemoryError")
    assert store.rows("SELECT status FROM campaigns WHERE id = :c", c=cid)[0][0] == "done"


def test_a_failing_guidance_law_fails_only_its_own_runs(store):
    """A plug-in guidance law (`fault_law`) whose command turns NaN at its own setting's time:
    its runs fail with the driver's reason, open loop's finish."""
    cid = store.create(
        cases=2,
        methods=["openloop", "fault_law"],
        max_attempts=1,
        method_settings={"fault_law": {"nan_after_s": 5.0}},
    )
    run_all(store, cid)
    store.check_invariants(cid)
    for r in store.runs(cid):
        if r.method == "fault_law":
            assert r.status == "failed", r
            assert "fault_law: the law's command at t = 5.0 s is not finite" in r.failure_reason
        else:
            assert r.status == "done", r.failure_reason


def test_r5_hung_solve_stopped_at_its_timeout(store):
    cid = store.create(cases=2, methods=["openloop", "fault_hang"], task_timeout_s=2.0)
    run_all(store, cid)
    store.check_invariants(cid)
    for r in store.runs(cid):
        if r.method == "fault_hang":
            assert r.status == "timeout"
            assert "timeout" in r.failure_reason and "task_timeout_s" in r.failure_reason
            assert r.wall_time_s >= 2.0
        else:
            assert r.status == "done"


def test_r8_same_seed_same_draws_and_results(tmp_path, db_url):
    """One worker, two workers, and a worker killed mid-campaign then resumed (on the
    database under test: SQLite, PostgreSQL) give identical stored draws and results."""
    stores = [
        Store(tmp_path / n, url) for n, url in (("one", None), ("two", None), ("killed", db_url))
    ]
    cids = [s.create(cases=16, methods=["openloop"], seed=42) for s in stores]
    run_all(stores[0], cids[0], workers=1)
    run_all(stores[1], cids[1], workers=2)
    s = stores[2]
    p = worker_proc(s, workers=2)
    wait_for(lambda: s.rows("SELECT count(*) FROM runs WHERE status = 'done'")[0][0] >= 3, 120)
    kill_group(p)
    assert s.rows("SELECT count(*) FROM runs WHERE status = 'done'")[0][0] < 16
    run_all(s, cids[2], workers=2)  # resume: the dead worker's runs are re-queued at once
    for st, cid in zip(stores, cids, strict=True):
        st.check_invariants(cid, all_done=True)
    assert stores[0].draws(cids[0]) == stores[1].draws(cids[1]) == stores[2].draws(cids[2])
    r0, r1, r2 = (st.results(c) for st, c in zip(stores, cids, strict=True))
    assert r0 == r1 == r2
    assert len(r0) == 16
    stores[2].engine.dispose()


@ON_BOTH_DATABASES
def test_survey_campaign_has_the_27_cases(store):
    from worker.execution.prepare import create_campaign

    cid = create_campaign(
        store.engine, make_definition(kind="survey", methods=["openloop"], settings=FAST_SETTINGS)
    )
    assert store.rows("SELECT n_cases FROM campaigns WHERE id = :c", c=cid)[0][0] == 27
    assert len(store.runs(cid)) == 27


@ON_BOTH_DATABASES
def test_idempotency_key_gives_one_campaign(store):
    from worker.execution.prepare import create_campaign

    d = make_definition(cases=2, methods=["openloop"], settings=FAST_SETTINGS)
    a = create_campaign(store.engine, d, idempotency_key="abc")
    b = create_campaign(store.engine, d, idempotency_key="abc")
    assert a == b and store.rows("SELECT count(*) FROM campaigns")[0][0] == 1


def test_ten_case_campaign_all_methods(store):
    """Every landed method on the same 10 dispersed cases (paired), then the stats table."""
    from worker.analysis.stats import method_stats
    from worker.execution.methods import METHODS

    methods = [m for m in ("openloop", "optimize", "pc", "pc-optimal") if m in METHODS]
    cid = store.create(cases=10, methods=methods, seed=11)
    run_all(store, cid)
    store.check_invariants(cid)
    runs = store.runs(cid)
    assert len(runs) == 10 * len(methods)
    assert all(r.status in ("done", "failed") for r in runs)
    for r in runs:
        if r.status == "failed":
            assert r.failure_reason  # a failure always says why
    stats = {s.method: s for s in method_stats(store.engine, cid)}
    assert stats["optimize"].done >= 9
    for m in ("pc", "pc-optimal"):
        assert stats[m].done >= 9 and stats[m].in_box_pct >= 80.0
        assert stats[m].paired_cases >= 8
    # the optimum is the upper bound of the guided flights on the same case (paired)
    assert stats["pc"].paired_gap_mean_lb > 0.0
    assert stats["pc-optimal"].paired_gap_mean_lb < stats["pc"].paired_gap_mean_lb
