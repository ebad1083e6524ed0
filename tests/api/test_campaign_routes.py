"""The campaign routes in-process (no worker: runs stay queued; `prepare` samples the cases as
the worker would): the submitted definition over the thesis preset, the honest state before the
cases exist, paging and filters, polls that follow the runs' moves, cancel of a queued campaign,
presets."""

from apilib import fast_body, prepare

from sim_core.uncertainty.dispersions import TABLE_5_1
from worker.campaign import PRESETS, THESIS_METHODS
from worker.store.db import DRAW_COLUMNS


def test_submit_overrides_the_thesis_preset(client):
    r = client.post("/api/v1/campaigns", json=fast_body(cases=4, seed=5))
    assert r.status_code == 201
    before = client.get(r.json()["links"]["self"]).json()  # the worker has not sampled yet
    assert (before["status"], before["sampling"], before["cases_ready"]) == ("queued", True, 0)
    assert before["n_cases"] == 4 and before["counts"] == {
        "openloop": {
            "queued": 0,
            "running": 0,
            "done": 0,
            "failed": 0,
            "timeout": 0,
            "cancelled": 0,
        }
    }
    assert before["progress"]["runs_total"] == 4 and before["progress"]["runs_finished"] == 0
    prepare(client)
    camp = client.get(r.json()["links"]["self"]).json()
    assert (camp["sampling"], camp["cases_ready"]) == (False, 4)
    d = camp["definition"]
    assert (d["cases"], d["seed"], d["methods"]) == (4, 5, ["openloop"])
    assert d["name"] == "" and d["kind"] == "dispersion"  # a modified preset is not "thesis"
    named = client.post("/api/v1/campaigns", json=fast_body(name="mine")).json()["links"]["self"]
    assert client.get(named).json()["name"] == "mine"
    assert camp["status"] == "queued" and camp["n_cases"] == 4
    assert camp["counts"] == {
        "openloop": {
            "queued": 4,
            "running": 0,
            "done": 0,
            "failed": 0,
            "timeout": 0,
            "cancelled": 0,
        }
    }
    assert camp["progress"]["eta_s"] is None and camp["progress"]["fraction"] == 0.0
    presets = client.get("/api/v1/presets").json()
    assert presets["thesis"]["cases"] == 500
    assert presets["thesis"]["methods"] == list(THESIS_METHODS)  # the defaults


def test_cases_paging_and_filters(client):
    cid = client.post("/api/v1/campaigns", json=fast_body(cases=7)).json()["id"]
    prepare(client)
    page = client.get(f"/api/v1/campaigns/{cid}/cases", params={"limit": 3, "offset": 3}).json()
    assert page["total"] == 7 and [x["case_index"] for x in page["items"]] == [3, 4, 5]
    item = page["items"][0]
    paths = {v.path for v in TABLE_5_1}  # the typed columns, then every dispersed path
    assert set(item["draws"]) == set(DRAW_COLUMNS) | paths and item["draws"]["altitude_gd_ft"] > 0
    assert item["draws"]["mission.initial_state.altitude_gd_ft"] == item["draws"]["altitude_gd_ft"]
    assert item["runs"]["openloop"] == {
        "status": "queued",
        "attempt": 0,
        "failure_reason": None,
        "end_reason": None,
        "injected_weight_lb": None,
        "perigee_altitude_nmi": None,
        "apogee_altitude_nmi": None,
        "in_target_box": None,
        "wall_time_s": None,
    }
    assert client.get(f"/api/v1/campaigns/{cid}/cases", params={"status": "done"}).json() == {
        "items": [],
        "total": 0,
        "limit": 50,
        "offset": 0,
    }
    by_method = client.get(f"/api/v1/campaigns/{cid}/cases", params={"method": "pc"}).json()
    assert by_method["total"] == 0  # a known method this campaign does not fly
    run = client.get(f"/api/v1/campaigns/{cid}/cases/2/runs/openloop").json()
    assert run["status"] == "queued" and run["summary"] is None
    assert run["links"]["trajectory"] is None


def test_cancel_a_queued_campaign(client):
    keep = client.post("/api/v1/campaigns", json=fast_body(cases=2)).json()["id"]
    cid = client.post("/api/v1/campaigns", json=fast_body(cases=5)).json()["id"]
    prepare(client)
    r = client.post(f"/api/v1/campaigns/{cid}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert r.json()["counts"]["openloop"]["cancelled"] == 5
    assert r.json()["progress"]["eta_s"] == 0.0
    assert client.post(f"/api/v1/campaigns/{cid}/cancel").status_code == 200
    other = client.get(f"/api/v1/campaigns/{keep}").json()
    assert other["status"] == "queued" and other["counts"]["openloop"]["queued"] == 2
    listed = client.get("/api/v1/campaigns", params={"status": "queued"}).json()
    assert [x["id"] for x in listed["items"]] == [keep]
    everything = client.get("/api/v1/campaigns", params={"limit": 1}).json()
    assert everything["total"] == 2 and [x["id"] for x in everything["items"]] == [cid]


def test_stress_preset_submit_flies_the_4_sigma_corners(client):
    """The stress preset from the API: its definition in /presets, a submit over it keeps its
    corner sampling and dispersed atmosphere, and the stored cases are the 4-sigma corners."""
    from service.cli.campaign_parser import PRESET_NAMES

    assert set(PRESET_NAMES) == set(PRESETS)  # the CLI offers every preset
    stress = client.get("/api/v1/presets").json()["stress"]
    assert stress["dispersions"]["sampling"] == "corners"
    assert stress["dispersions"]["corner_sigma"] == 4.0
    assert stress["dispersions"]["atmosphere"]["enabled"] is True
    assert stress["cases"] == 256 and "nn" in stress["methods"]
    body = {k: v for k, v in fast_body(cases=3).items() if k != "settings"}
    r = client.post("/api/v1/campaigns", json=body | {"preset": "stress"})
    assert r.status_code == 201
    cid = r.json()["id"]
    prepare(client)
    d = client.get(f"/api/v1/campaigns/{cid}").json()["definition"]
    assert d["dispersions"]["sampling"] == "corners" and d["cases"] == 3
    items = client.get(f"/api/v1/campaigns/{cid}/cases").json()["items"]
    draws = [x["draws"] for x in items]
    assert [x["altitude_gd_ft"] for x in draws] == [95_000.0, 175_000.0, 95_000.0]
    assert [x["velocity_r_fps"] for x in draws] == [5_500.0, 5_500.0, 6_500.0]
    assert all(abs(x["flight_path_r_deg"] - 2.5) < 1e-12 for x in draws)
    assert all(x["wind_speed_max_fps"] > 0.0 for x in draws)  # dispersed atmosphere


def test_cancel_before_the_cases_are_sampled(client):
    """Cancelled while the worker has not sampled it: no case is sampled later, and the runs
    that will never exist count as cancelled."""
    cid = client.post("/api/v1/campaigns", json=fast_body(cases=6)).json()["id"]
    r = client.post(f"/api/v1/campaigns/{cid}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert (r.json()["sampling"], r.json()["cases_ready"]) == (False, 0)
    assert r.json()["counts"]["openloop"]["cancelled"] == 6
    assert r.json()["progress"]["runs_total"] == 6 and r.json()["progress"]["eta_s"] == 0.0
    prepare(client)  # a worker passing by samples nothing
    assert client.get(f"/api/v1/campaigns/{cid}/cases").json()["total"] == 0


def test_each_preset_of_presets_submits_back_as_it_is(client):
    """What the dashboard's form does: a preset from /presets, posted back with fewer cases,
    is accepted (the strict submit takes its JSON arrays, e.g. the atmosphere's sigma tables
    and a dispersion's clip, for the tuples they are)."""
    for name, body in client.get("/api/v1/presets").json().items():
        body["cases"] = 2
        r = client.post("/api/v1/campaigns", json=body)
        assert r.status_code == 201, (name, r.text)
    clipped = fast_body(cases=2) | {
        "dispersions": {
            "variables": [
                {
                    "path": "aero.cd_multiplier",
                    "distribution": "uniform",
                    "parameters": {"low": 0.9, "high": 1.1},
                    "clip": [0.95, 1.05],
                }
            ]
        }
    }
    r = client.post("/api/v1/campaigns", json=clipped)
    assert r.status_code == 201, r.text


def test_polls_follow_the_runs_as_they_move(client):
    """The status, cases and stats polls (whose case draws and statistics are kept between
    polls) answer every claim and finish at the next poll; the draws stay those of the cases."""
    from worker.store import queue

    cid = client.post("/api/v1/campaigns", json=fast_body(cases=3)).json()["id"]
    prepare(client)
    camp, cases = f"/api/v1/campaigns/{cid}", f"/api/v1/campaigns/{cid}/cases"
    first = client.get(cases).json()
    (stats,) = client.get(f"{camp}/stats").json()["methods"]
    assert (stats["method"], stats["runs"], stats["done"]) == ("openloop", 3, 0)
    eng, owner = client.app.state.engine, queue.new_owner()
    (claim,) = queue.claim_runs(eng, owner, 1, 60.0)
    polled = client.get(cases).json()["items"][claim.case_index]
    assert polled["runs"]["openloop"]["status"] == "running"
    assert polled["runs"]["openloop"]["attempt"] == 1
    assert client.get(camp).json()["counts"]["openloop"]["running"] == 1
    done = {"end_reason": "meco", "injected_weight_lb": 1234.5, "wall_time_s": 0.5}
    assert queue.finish_done(eng, claim, owner, done)
    polled = client.get(cases).json()
    run = polled["items"][claim.case_index]["runs"]["openloop"]
    assert (run["status"], run["injected_weight_lb"], run["wall_time_s"]) == ("done", 1234.5, 0.5)
    assert [c["draws"] for c in polled["items"]] == [c["draws"] for c in first["items"]]
    assert client.get(camp).json()["counts"]["openloop"] == {
        "queued": 2,
        "running": 0,
        "done": 1,
        "failed": 0,
        "timeout": 0,
        "cancelled": 0,
    }
    (stats,) = client.get(f"{camp}/stats").json()["methods"]
    assert (stats["method"], stats["runs"], stats["done"]) == ("openloop", 3, 1)
    assert client.get("/api/v1/campaigns/999/cases").status_code == 404
    assert client.get("/api/v1/campaigns/999/stats").status_code == 404
