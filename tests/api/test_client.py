"""The Python client (service.client) against a real `ascent serve` on 127.0.0.1 with its
worker, and in process (LocalClient) on a tiny campaign: the same calls, the same answers."""

import io
import json

import httpx
import pandas as pd
import pyarrow.parquet as pq
import pytest
from apilib import fast_body
from mcap.reader import make_reader
from servers import AscentServer

from service.api.export import columns
from service.client import ApiError, Client, LocalClient, Sensitivity, Vehicle, Verdicts
from sim_core.uncertainty.dispersions import TABLE_5_1
from worker.analysis.requirements import default_requirements

TOKEN = "client-token"


def _check_results(df: pd.DataFrame, cases: int, methods: list[str]) -> None:
    assert list(df.columns) == columns([f"draw_{v.path}" for v in TABLE_5_1])
    assert len(df) == cases * len(methods)
    assert sorted(set(df["case_index"])) == list(range(cases))
    assert set(df["method"]) == set(methods) and set(df["status"]) == {"done"}
    assert df["injected_weight_lb"].between(30_000.0, 60_000.0).all()
    assert df["in_target_box"].dtype == bool
    assert df.attrs["ascent.definition_name"] == "thesis-tsto"  # the export's metadata
    assert len(df.attrs["ascent.definition_sha256"]) == 64
    assert json.loads(df.attrs["ascent.definition"])["name"] == "thesis-tsto"


def _check_verdicts(c: Client | LocalClient, cid: int, methods: list[str]) -> None:
    v = c.verdicts(cid)
    assert isinstance(v, Verdicts) and v.complete and v.campaign_id == cid
    table = c.verdict_table(cid)
    applicable = [r for r in default_requirements() if r.kind != "loss_vs_optimum"]
    assert len(table) == len(applicable) * len(methods)  # (no optimize: no loss to pair)
    assert {"requirement", "method", "passes", "failures", "lower_bound", "verdict"} <= set(
        table.columns
    )
    assert set(table["verdict"]) <= {"met", "not met", "undecided"}


def _check_errors(c: Client | LocalClient, cid: int) -> None:
    with pytest.raises(ApiError) as exc:
        c.submit(fast_body(cases=3, dispersions={"thrust_multiplier": {"sigma": -1.0}}))
    err = exc.value
    assert err.status == 422 and err.title == "Unprocessable Entity"
    assert err.errors[0].loc[:3] == ["body", "dispersions", "thrust_multiplier"]
    assert err.detail.startswith("field dispersions.thrust_multiplier")
    with pytest.raises(ApiError) as exc:
        c.get(999)
    assert (exc.value.status, exc.value.detail) == (404, "no campaign 999")
    with pytest.raises(ApiError) as exc:
        c.cancel(cid)
    assert exc.value.status == 409 and "nothing to cancel" in exc.value.detail


def test_client_against_a_real_server(tmp_path, capsys):
    with AscentServer(tmp_path, with_worker=True, token=TOKEN) as srv:
        with Client(srv.url) as anonymous, pytest.raises(ApiError) as exc:
            anonymous.list()
        assert exc.value.status == 401
        with Client(srv.url, token=TOKEN) as c:
            camp = c.submit(fast_body(cases=3, seed=2))
            assert camp.status == "queued" and camp.methods == ["openloop"]
            done = c.wait(camp.id, poll_s=0.2, timeout_s=300)
            assert done.status == "done" and done.progress.fraction == 1.0
            assert "openloop: 3/3 finished (3 done, 0 failed)" in capsys.readouterr().err
            assert camp.id in [x.id for x in c.list()]
            _check_results(c.results(camp.id), 3, ["openloop"])
            _check_verdicts(c, camp.id, ["openloop"])
            assert isinstance(c.sensitivity(camp.id), Sensitivity)
            path = c.download_mcap(camp.id, 1, "openloop", tmp_path / "k1.mcap")
            with path.open("rb") as f:
                summary = make_reader(f).get_summary()
            assert summary is not None and summary.statistics.message_count > 100
            _check_errors(c, camp.id)
            more = c.extend(camp.id, 1)
            assert more.n_cases == 4
            assert c.stats(camp.id).methods[0].method == "openloop"  # type: ignore[attr-defined]


def test_local_client_runs_the_same_calls_in_process(tmp_path, capsys, make_client):
    with LocalClient(data_dir=tmp_path / "data", workers=1) as c:
        camp = c.submit(fast_body(cases=2, seed=2))
        assert (camp.status, camp.n_cases, camp.cases_ready) == ("queued", 2, 0)
        done = c.wait(camp.id)
        assert done.status == "done" and done.cases_ready == 2
        assert "openloop: 2/2 finished (2 done, 0 failed)" in capsys.readouterr().err
        df = c.results(camp.id)
        _check_results(df, 2, ["openloop"])
        api = make_client().get(f"/api/v1/campaigns/{camp.id}/export?format=parquet")
        metadata = pq.read_schema(io.BytesIO(api.content)).metadata
        assert df.attrs == {k.decode(): v.decode() for k, v in metadata.items()}  # the API's
        _check_verdicts(c, camp.id, ["openloop"])
        path = c.download_mcap(camp.id, 0, "openloop", tmp_path / "k0.mcap")
        with path.open("rb") as f:
            assert make_reader(f).get_summary() is not None
        _check_errors(c, camp.id)
        assert [x.id for x in c.list()] == [camp.id]
        assert c.extend(camp.id, 1).n_cases == 3
        assert c.wait(camp.id, progress=False).cases_ready == 3


def test_both_clients_list_the_shipped_vehicles(tmp_path):
    with (
        AscentServer(tmp_path) as srv,
        Client(srv.url) as remote,
        LocalClient(data_dir=tmp_path / "local") as local,
    ):
        answer = httpx.get(srv.url + "/api/v1/vehicles").raise_for_status().json()
        vehicles = remote.vehicles()
        assert all(isinstance(v, Vehicle) for v in vehicles)
        assert [v.model_dump() for v in vehicles] == answer
        # this process may have registered more methods (other tests' plugins) than the
        # server's: compared on the server's methods
        methods = httpx.get(srv.url + "/api/v1/methods").raise_for_status().json()["methods"]
        served = {m["name"] for m in methods}
        mine = [v.model_dump() for v in local.vehicles()]
        for v in mine:
            v["methods"] = [m for m in v["methods"] if m in served]
        assert mine == answer
    names = {v.name: v for v in vehicles}
    assert {"thesis-tsto", "centaur-gto", "simple-vacuum"} <= set(names)
    assert "pc" in names["thesis-tsto"].methods and "pc" in names["centaur-gto"].methods
