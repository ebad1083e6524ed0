"""`campaign run --vehicle V [--mission M]` as a user runs it (real subprocesses, a real
SQLite file): a variant of the thesis from a file flies openloop and optimize and its report
carries the definition; a method that cannot fly a definition (an NN method without a model
trained on it) is one line naming it (exit 2)."""

import json
from pathlib import Path

from test_cli_campaign import run, store_args

from sim_core.definition.loading import shipped_dir
from worker import definitions

HIGHER_FT = 137_000.0  # the staging altitude, 2,000 ft above the thesis': a runtime number


def _higher(tmp_path: Path) -> Path:
    """thesis-tsto staged higher, as a file of the user's (the aero table named absolutely)."""
    text = (shipped_dir() / "thesis-tsto.toml").read_text()
    text = text.replace("altitude_gd_ft = 135000.0", f"altitude_gd_ft = {HIGHER_FT!r}")
    aero = (shipped_dir().parent / "aero_tsto_standin.csv").resolve()
    text = text.replace('table_file = "../aero_tsto_standin.csv"', f'table_file = "{aero}"')
    path = tmp_path / "higher.toml"
    path.write_text(text.replace('name = "thesis-tsto"', 'name = "higher"'))
    return path


def test_a_file_variant_flies_and_its_report_carries_the_definition(tmp_path):
    path = _higher(tmp_path)
    digest = definitions.resolve(str(path), files=True).digest
    sa = store_args(tmp_path)
    methods = ("--methods", "openloop,optimize", "--cases", "2", "--workers", "1")
    rc, out, err = run("campaign", "run", "--vehicle", str(path), *methods, *sa, tmp_path=tmp_path)
    assert rc == 0, err
    assert f"definition higher ({digest[:12]})" in err and "campaign 1: done" in out
    rc, show, err = run("campaign", "show", "1", "--format", "json", *sa, tmp_path=tmp_path)
    stored = json.loads(show)
    assert rc == 0 and stored["definition_sha256"] == digest
    assert stored["definition"]["mission"]["initial_state"]["altitude_gd_ft"] == HIGHER_FT
    # Table 5.1 about the mission's initial state
    altitude = stored["dispersions"]["variables"][0]
    assert altitude["path"] == "mission.initial_state.altitude_gd_ft"
    assert altitude["parameters"]["mean"] == HIGHER_FT
    rc, _, err = run(
        "campaign", "report", "1", "--out", str(tmp_path / "r"), *sa, tmp_path=tmp_path
    )
    assert rc == 0, err
    sidecar = json.loads((tmp_path / "r" / "definition.json").read_text())
    assert sidecar["definition_sha256"] == digest and sidecar["definition_name"] == "higher"
    page = (tmp_path / "r" / "index.html").read_text()
    assert digest in page and "<th>thesis</th>" not in page


def test_a_method_that_cannot_fly_is_one_line_naming_it(tmp_path):
    sa = store_args(tmp_path)
    rc, _, err = run(
        "campaign",
        "run",
        "--vehicle",
        str(_higher(tmp_path)),
        "--methods",
        "nn",
        *sa,
        tmp_path=tmp_path,
    )
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "field methods.0: nn cannot fly higher" in err
    assert "ascent nn train --vehicle" in err  # no model is trained on the variant
    rc, _, err = run(
        "campaign",
        "run",
        "--vehicle",
        "thesis-tsto",
        "--mission",
        str(tmp_path / "none.toml"),
        *sa,
        tmp_path=tmp_path,
    )
    assert rc == 2 and "field mission" in err and "no such file" in err, err
