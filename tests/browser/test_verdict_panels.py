"""The campaign page's verdict panels in headless Chromium against a real `ascent serve
--with-worker`: the verdict table (colours, bounds, "n more cases would decide it"), the
sensitivity heat map and convergence plot, and the failure attribution with MCAP links and
rerun commands."""

import httpx
import pytest
from browserlib import campaign_from_form, chromium, wait_finished, wait_verdict_panels
from campaign_testlib import FAST_SETTINGS
from servers import AscentServer

CASES = 30  # the fewest that give SALib's delta
REQUIREMENTS = [
    {"kind": "in_target_box"},  # open loop never lands in the 0.01 nmi box: not met
    {
        "kind": "column",
        "column": "wall_time_s",
        "op": ">=",
        "value": 0.0,
        "probability": 0.9,
        "confidence": 0.95,
        "name": "any wall time",
    },  # 30 of 30 pass: 29 show it: met
    {
        "kind": "column",
        "column": "wall_time_s",
        "op": ">=",
        "value": 0.0,
        "probability": 0.99,
        "confidence": 0.9,
        "name": "any wall time, 99%",
    },  # needs 230 clean cases: undecided
]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with AscentServer(tmp_path_factory.mktemp("verdicts"), with_worker=True, workers=2) as srv:
        yield srv


def test_verdict_panels(server, tmp_path):
    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        definition = {
            "name": "verdicts",
            "cases": CASES,
            "seed": 3,
            "methods": ["openloop"],
            "settings": FAST_SETTINGS,
            "requirements": REQUIREMENTS,
        }
        cid = campaign_from_form(page, server.url, definition=definition)
        assert wait_finished(page, timeout_s=600) == "done"
        plots = wait_verdict_panels(page)
        assert {p["name"] for p in plots} == {"sensitivity", "convergence"}
        assert all(f"/api/v1/campaigns/{cid}/plots/" in p["src"] for p in plots)

        rows = page.eval_on_selector_all(
            "#v-table tbody tr", "rows => rows.map(r => [...r.cells].map(c => c.textContent))"
        )
        api = httpx.get(f"{server.url}/api/v1/campaigns/{cid}/verdicts").json()["verdicts"]
        assert [r[0] for r in rows] == [v["requirement"] for v in api]
        box, anytime, strict = rows
        assert strict[8] == "undecided" and strict[9] == "200 more cases would decide it"
        assert box[8] == "not met" and anytime[8] == "met"
        assert anytime[3] == str(CASES) and anytime[9] == "decided"
        assert anytime[7] == f"{100 * api[1]['lower_bound']:.3f} % @ 95 %"
        colours = page.eval_on_selector_all(
            "#v-table tbody td .badge", "bs => bs.map(b => getComputedStyle(b).backgroundColor)"
        )
        assert len(set(colours)) == 3  # red not met, green met, grey undecided

        deltas = page.eval_on_selector_all(
            "#d-table tbody td:nth-child(4) div", "ds => ds.map(d => d.textContent)"
        )
        assert deltas and all("δ 0." in d for d in deltas), deltas  # numbers, with intervals

        drivers = page.inner_text("#d-table")
        assert "δ" in drivers and "±" in drivers
        assert "independent" in page.inner_text("#d-assumptions")
        block = page.locator(".attribution[data-method=openloop]")
        assert "outside the box" in block.inner_text()
        worst = block.locator("ul.worst li")
        assert worst.count() >= 1
        first = worst.first
        assert f"ascent campaign rerun {cid} --case" in first.inner_text()
        href = first.locator("a.mcap").get_attribute("href")
        assert href and href.endswith("/runs/openloop/trajectory.mcap")
        r = httpx.get(f"{server.url}{href}")
        assert r.status_code == 200 and r.content[:5] == b"\x89MCAP"
        page.screenshot(path=str(tmp_path / "verdicts.png"), full_page=True)
        assert errors == []
