"""Campaigns name their vehicle and mission: a variant of the thesis inline flies openloop and
optimize through a real server and worker and is stored and exported with its digest; what
cannot fly is a 422 naming the method and why; GET /api/v1/vehicles lists the shipped
definitions; a campaign stored before definitions were named loads as the thesis'."""

import io
import json
import tomllib
from typing import Any

import pyarrow.parquet as pq
import sqlalchemy as sa
from apilib import fast_body, prepare, problem, wait_final
from servers import AscentServer

from service.api.export import DEFINITION_HEADER
from sim_core.definition import shipped_names
from sim_core.definition.loading import shipped_dir
from worker import definitions
from worker.campaign import CampaignDefinition
from worker.definitions import DEFINITION_METHODS
from worker.execution.methods import METHODS
from worker.store.db import Campaign, CaseRow, make_engine

LIGHTER_LB = 300_000.0  # the thesis' 304,863 lb less some: a runtime number of the vehicle


def _lighter() -> dict[str, Any]:
    """thesis-tsto's tables with a lighter vehicle, as a client would send them inline."""
    tables = tomllib.loads((shipped_dir() / "thesis-tsto.toml").read_text())
    tables["vehicle"]["mass_initial_lb"] = LIGHTER_LB
    tables["name"] = "lighter"
    return tables


def _cases(db: str | sa.Engine, cid: int) -> list[dict[str, Any]]:
    """The stored cases (the Case each run flies) of a campaign, read from its database."""
    eng = make_engine(db) if isinstance(db, str) else db
    with eng.connect() as conn:
        q = sa.select(CaseRow.case).where(CaseRow.campaign_id == cid).order_by(CaseRow.case_index)
        return [dict(c) for c in conn.execute(q).scalars()]


def test_a_variant_flies_openloop_and_optimize_and_is_stored_and_exported(tmp_path):
    lighter = definitions.resolve(_lighter())
    assert not definitions.is_thesis(lighter.digest)
    body = {"cases": 2, "seed": 5, "methods": ["openloop", "optimize"], "vehicle": _lighter()}
    with AscentServer(tmp_path, with_worker=True, workers=1) as srv, srv.client() as c:
        r = c.post("/api/v1/campaigns", json=body)
        assert r.status_code == 201, r.text
        cid = r.json()["id"]
        camp = wait_final(c, cid, timeout_s=600.0)
        assert camp["status"] == "done", camp
        assert all(camp["counts"][m]["done"] == 2 for m in body["methods"]), camp["counts"]
        assert (camp["definition_name"], camp["definition_sha256"]) == ("lighter", lighter.digest)
        stored = camp["definition"]
        assert stored["definition_sha256"] == lighter.digest
        assert stored["definition"]["vehicle"]["mass_initial_lb"] == LIGHTER_LB
        # the cases fly the definition: its nominal mass (Table 5.1 does not disperse it)
        for case in _cases(srv.db_url, cid):
            assert case["weight_lb"] == LIGHTER_LB
            assert case["definition"]["vehicle"]["mass_initial_lb"] == LIGHTER_LB
        # thesis comparisons are not shown beside another definition
        assert c.get(f"/api/v1/campaigns/{cid}/stats").json()["thesis"] == {}
        base = f"/api/v1/campaigns/{cid}/export"
        csv = c.get(base, params={"format": "csv"})
        assert csv.headers[DEFINITION_HEADER] == lighter.digest
        parquet = c.get(base, params={"format": "parquet"})
        meta = pq.read_table(io.BytesIO(parquet.content)).schema.metadata
        assert meta[b"ascent.definition_sha256"].decode() == lighter.digest
        flown = json.loads(meta[b"ascent.definition"])
        assert flown["vehicle"]["mass_initial_lb"] == LIGHTER_LB
        runs = {
            k: c.get(f"/api/v1/campaigns/{cid}/cases/{k}/runs/optimize").json() for k in range(2)
        }
        assert all(r["summary"]["in_target_box"] for r in runs.values()), runs


def test_what_cannot_fly_is_a_422_naming_the_method_and_why(client):
    url = "/api/v1/campaigns"
    body = {"cases": 2, "methods": ["optimize", "nn"], "vehicle": _lighter()}
    nn = problem(client.post(url, json=body), 422)
    first = nn["errors"][0]  # optimize flies the variant; nn has no model trained on it
    assert first["loc"] == ["body", "methods", 1], nn
    assert first["msg"].startswith("nn cannot fly lighter")
    assert "ascent nn train --vehicle" in first["msg"] and "nn cannot" in nn["detail"]
    bad = _lighter()
    bad["vehicle"]["mass_initial_lb"] = -3.0
    neg = problem(client.post(url, json={"cases": 2, "methods": ["optimize"], "vehicle": bad}), 422)
    assert neg["errors"][0]["loc"] == ["body", "vehicle", "vehicle", "mass_initial_lb"], neg
    path = problem(client.post(url, json={"cases": 2, "vehicle": "/etc/hosts.toml"}), 422)
    assert path["errors"][0]["loc"] == ["body", "vehicle"]
    assert "not a shipped definition" in path["detail"]
    assert client.get("/api/v1/campaigns").json()["total"] == 0  # nothing was queued


def test_vehicles_lists_the_shipped_definitions(client):
    listed = client.get("/api/v1/vehicles").json()
    assert [v["name"] for v in listed] == shipped_names()
    by = {v["name"]: v for v in listed}
    thesis = by["thesis-tsto"]
    assert thesis["definition_sha256"] == definitions.thesis().digest
    assert thesis["mass_initial_lb"] == 304863.0 and "pc" in thesis["methods"]
    assert by["centaur-gto"]["methods"] == [m for m in METHODS if m in DEFINITION_METHODS]


def test_a_campaign_stored_without_a_definition_loads_as_the_thesis(client):
    r = client.post("/api/v1/campaigns", json=fast_body(cases=2))
    cid = r.json()["id"]
    eng = client.app.state.engine
    with eng.begin() as conn:  # as a campaign stored before campaigns named their definition
        raw = conn.execute(sa.select(Campaign.definition).where(Campaign.id == cid)).scalar_one()
        old = {
            k: v
            for k, v in raw.items()
            if k not in ("vehicle", "mission", "definition", "definition_sha256")
        }
        conn.execute(sa.update(Campaign).where(Campaign.id == cid).values(definition=old))
    d = CampaignDefinition.model_validate(old)
    assert d.definition_sha256 == definitions.thesis().digest and d.vehicle == "thesis-tsto"
    prepare(client)
    camp = client.get(f"/api/v1/campaigns/{cid}").json()
    assert (camp["definition_name"], camp["definition_sha256"]) == (
        "thesis-tsto",
        definitions.thesis().digest,
    )
    assert all("definition" not in case for case in _cases(eng, cid))  # as they were
    assert client.get(f"/api/v1/campaigns/{cid}/stats").json()["thesis"]  # thesis figures
