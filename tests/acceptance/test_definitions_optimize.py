"""The shipped definitions other than the thesis' optimized as a user runs it (real
subprocesses, a real SQLite file): each nominal case inside its own target box with the load it
enforces kept, and a dispersed campaign on the Centaur-class stage (optimize and open loop)
finishes every run, the optimum inside the box on every case, with verdicts and
sensitivity."""

import json

import pytest
from cli import ascent
from test_cli_campaign import run, store_args

from worker.definitions import resolve

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_the_nominal_case_optimizes_into_its_own_box(name):
    out = ascent("fly", "--json", "--vehicle", name, "--method", "optimize")
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["end_reason"] == "meco" and s["in_target_box"], s
    vehicle = resolve(name).definition.vehicle
    assert vehicle.propellant_limit_enforced
    assert s["injected_weight_lb"] > vehicle.mass_final_lb  # propellant left at MECO


def test_a_centaur_campaign_flies_every_run_with_verdicts_and_sensitivity(tmp_path):
    sa = store_args(tmp_path)
    args = "campaign run --vehicle centaur-gto --methods optimize,openloop --cases 8 --workers 2"
    rc, out, err = run(*args.split(), *sa, tmp_path=tmp_path)
    assert rc == 0, err
    assert "campaign 1: done" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.strip()}
    assert rows["optimize"][1:3] == ["8", "0"] and rows["openloop"][1:3] == ["8", "0"], out
    assert float(rows["optimize"][5]) == 100.0  # in-box share [%]
    rc, out, err = run("campaign", "verdict", "1", "--json", "--drivers", *sa, tmp_path=tmp_path)
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["n_cases"] == 8 and doc["verdicts"], doc
    assert all(v["not_run"] == 0 for v in doc["verdicts"])
    assert doc["sensitivity"], doc
