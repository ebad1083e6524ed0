"""The dashboard's vehicle and mission pickers in headless Chromium against a real `ascent
serve` (no worker: nothing is flown): they list the shipped definitions and go into the
submitted definition, a method that cannot fly the one named is refused naming it, and a
campaign shows its definition on its page."""

import json

import pytest
from browserlib import chromium
from campaign_testlib import FAST_SETTINGS
from servers import AscentServer

from sim_core.definition import shipped_names
from worker import definitions


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with AscentServer(tmp_path_factory.mktemp("pick")) as srv:
        yield srv


@pytest.fixture
def page(server):
    with chromium() as browser:
        p = browser.new_page()
        p.errors = []
        p.on("pageerror", lambda e: p.errors.append(str(e)))
        p.goto(f"{server.url}/")
        p.wait_for_selector("#f-vehicle option", state="attached")
        yield p


def _submit_json(page, body: dict) -> None:
    page.fill("#f-json", json.dumps(body))
    page.click("#f-submit")


def test_the_pickers_name_the_definition_and_refusals_name_the_method(page, server):
    names = page.eval_on_selector_all("#f-vehicle option", "os => os.map(o => o.value)")
    assert names == shipped_names()
    assert page.input_value("#f-vehicle") == "thesis-tsto"
    page.select_option("#f-vehicle", "centaur-gto")
    page.select_option("#f-mission", "thesis-tsto")
    page.click("#advanced summary")  # copies the fields into the JSON
    copied = json.loads(page.input_value("#f-json"))
    assert (copied["vehicle"], copied["mission"]) == ("centaur-gto", "thesis-tsto")
    # no NN model is trained on the thesis vehicle flying the GTO mission
    body = {"cases": 2, "methods": ["nn"], "vehicle": "thesis-tsto", "mission": "centaur-gto"}
    _submit_json(page, body)
    page.wait_for_function("document.getElementById('err-json').textContent.length > 0")
    assert "nn cannot fly thesis-tsto + centaur-gto" in page.text_content("#err-json")
    _submit_json(page, {"cases": 2, "methods": ["openloop"], "settings": FAST_SETTINGS})
    page.wait_for_url(f"{server.url}/campaigns/*")
    page.wait_for_selector("#c-meta b")
    meta = page.text_content("#c-meta")
    assert f"thesis-tsto ({definitions.thesis().digest[:12]})" in meta, meta
    assert page.errors == []
