"""The NN pipeline end to end, as a user runs it: `ascent nn train` on a few cases (real
campaign engine, real SQLite file, real pool), then the model file: reload, flights, errors."""

import contextlib
import io
import json

import numpy as np
import pytest

from service.cli import main
from sim_core.methods.nn import guidance as nn_guidance
from sim_core.methods.nn.model import content_digest, definition_digest, load_model, save_model
from sim_core.sim.case import Case
from worker import definitions
from worker.campaign import CampaignDefinition
from worker.execution.loop import Worker
from worker.execution.prepare import create_campaign
from worker.store.db import Run, make_engine, upgrade_schema

CASES = 8
EPOCHS = 15


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    d = tmp_path_factory.mktemp("nn")
    out = d / "model.json"
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(
            [
                "nn",
                "train",
                "--cases",
                str(CASES),
                "--epochs",
                str(EPOCHS),
                "--seed",
                "3",
                "--workers",
                "2",
                "--work-dir",
                str(d / "work"),
                "--out",
                str(out),
            ]
        )
    assert rc == 0, err.getvalue()
    return out, err.getvalue()


def test_training_lowers_every_networks_error(trained):
    path, log = trained
    model = load_model(path)
    assert model.meta["cases_attempted"] == CASES and model.meta["cases_converged"] >= CASES - 2
    assert model.meta["seed"] == 3 and model.meta["validation_cases"]
    # trained on thesis-tsto
    assert model.definition_sha256 == definition_digest(definitions.thesis().definition)
    for name, net in model.nets.items():
        info = net.info
        assert 1 <= info["epochs"] <= EPOCHS, name
        assert info["final_train_mse"] < 0.1 * info["initial_train_mse"], name
        assert info["validation_pairs"] > 0 and all(np.isfinite(net.validation_rms)), name
    # net 1's pitch is within a couple of degrees of the optimum's after 15 epochs
    assert model.nets["net1"].train_rms[0] < 3.0
    assert f"optimized {CASES + 1}/{CASES + 1}" in log
    assert "net1 epoch 1:" in log and "model written to" in log


def test_saved_model_reloads_to_bit_identical_outputs(trained, tmp_path):
    path, _ = trained
    a = load_model(path)
    again = tmp_path / "again.json"
    digest = save_model(a, again)
    b = load_model(again)
    assert digest == a.content_sha256 == b.content_sha256
    x = np.array([[6000.0, 135000.0, 7.5, 304863.0], [20000.0, 360000.0, 1.2, 90000.0]])
    for name in ("net1", "closing"):
        assert np.array_equal(a.nets[name](x), b.nets[name](x))
    assert np.array_equal(
        a.nets["net2"](np.array([[-300.0, 70.0]])), b.nets["net2"](np.array([[-300.0, 70.0]]))
    )


def test_nominal_flight_with_the_small_model_reaches_orbit(trained):
    model = load_model(trained[0])
    r = nn_guidance.fly_nn(Case(), model, options=nn_guidance.THESIS)
    assert r.summary.end_reason == "meco" and r.summary.perigee_altitude_nmi > 0.0
    phases = [e["phase"] for e in r.details["guidance"]]
    assert phases[0] == "net1" and "net2" in phases and phases[-1] == "closing"
    full = nn_guidance.fly_nn(Case(), model)
    assert full.summary.in_target_box
    assert "retarget" in [e["phase"] for e in full.details["guidance"]]


def test_cli_fly_nn_json(trained, capsys):
    assert main(["fly", "--method", "nn", "--model", str(trained[0]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "nn" and out["end_reason"] == "meco" and out["in_target_box"]


def _cli_error(capsys, *argv):
    rc = main(list(argv))
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    return err


def test_bad_model_files_are_refused_with_one_line(trained, tmp_path, capsys):
    fly = ("fly", "--method", "nn", "--model")
    err = _cli_error(capsys, *fly, str(tmp_path / "missing.json"))
    assert "no such model file" in err
    junk = tmp_path / "junk.json"
    junk.write_bytes(b"\x00\xffnot json")
    assert "not a readable model file" in _cli_error(capsys, *fly, str(junk))
    raw = json.loads(trained[0].read_text())
    altered = tmp_path / "altered.json"
    raw["nets"]["net1"]["chi"][0] += 1e-9
    altered.write_text(json.dumps(raw))
    assert "content hash mismatch" in _cli_error(capsys, *fly, str(altered))
    raw = json.loads(trained[0].read_text())
    del raw["content_sha256"]
    raw["definition_sha256"] = "0" * 64
    other = tmp_path / "other.json"
    other.write_text(json.dumps(raw | {"content_sha256": content_digest(raw)}))
    err = _cli_error(capsys, *fly, str(other))
    assert "trained on definition 000000000000" in err and "ascent nn train --vehicle" in err
    err = _cli_error(capsys, "nn", "train", "--cases", "2", "--out", str(trained[0]))
    assert "exists" in err
    err = _cli_error(capsys, "nn", "train", "--out", str(tmp_path / "no" / "m.json"))
    assert "does not exist" in err


def test_a_campaign_flies_nn_with_the_model_file(trained, tmp_path):
    url = f"sqlite:///{tmp_path / 'c.db'}"
    upgrade_schema(url)
    engine = make_engine(url)
    d = CampaignDefinition(
        cases=2, seed=4, methods=["nn", "nn-thesis"], settings={"nn_model_path": str(trained[0])}
    )
    cid = create_campaign(engine, d)
    Worker(engine, tmp_path, 2, log=lambda _m: None).run(cid)
    with engine.connect() as c:
        rows = c.execute(Run.__table__.select().where(Run.campaign_id == cid)).all()
    assert len(rows) == 4
    assert all(r.status == "done" and r.end_reason == "meco" for r in rows), [
        (r.method, r.status, r.failure_reason) for r in rows
    ]
    digest = load_model(trained[0]).content_sha256
    assert all(r.details["nn_model_sha256"] == digest for r in rows)
    engine.dispose()


@pytest.mark.slow
def test_full_thesis_training_run_flies_the_nominal_within_a_tenth_of_a_percent(tmp_path):
    """The NN's acceptance run: `ascent nn train` with the thesis' 125 cases and 500 epochs,
    then the nominal flown within 0.1% of the optimized injected weight, inside the box."""
    out = tmp_path / "model.json"
    assert main(["nn", "train", "--out", str(out), "--work-dir", str(tmp_path / "w")]) == 0
    model = load_model(out)
    assert model.meta["cases_converged"] >= 100
    assert model.nets["net1"].validation_rms[0] < 0.2  # pitch [deg]
    assert model.nets["net1"].validation_rms[1] < 0.2  # time-to-go [s]
    optimum = model.meta["nominal_optimum_weight_lb"]
    for options in (nn_guidance.THESIS, nn_guidance.NNOptions()):
        s = nn_guidance.fly_nn(Case(), model, options=options).summary
        assert s.end_reason == "meco"
        assert abs(s.injected_weight_lb - optimum) < 1e-3 * optimum
    assert s.in_target_box
