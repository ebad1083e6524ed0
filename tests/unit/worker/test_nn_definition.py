"""An NN model flies only the definition it was trained on (its digest, recorded by `ascent nn
train`): another is refused before any flight, naming the command that trains one for it; the
shipped models record the thesis definition's and keep working across releases."""

import json
from pathlib import Path

import pytest
from cli import ascent

from sim_core.methods.nn.guidance import MODELS
from sim_core.methods.nn.model import (
    check_definition,
    content_digest,
    definition_digest,
    load_model,
)
from sim_core.sim.case import Case
from worker import definitions
from worker.execution.methods import MethodSettings, RunFailed, run_method

RETRAIN = "ascent nn train --vehicle ... --mission ..."


def _model_file(tmp_path: Path, **changes: object) -> Path:
    """The shipped default model with `changes` (None: key removed), its hash made good."""
    raw = json.loads(MODELS["default"].read_text())
    del raw["content_sha256"]
    for k, v in changes.items():
        if v is None:
            raw.pop(k)
        else:
            raw[k] = v
    path = tmp_path / "model.json"
    path.write_text(json.dumps(raw | {"content_sha256": content_digest(raw)}))
    return path


def _thesis_digest() -> str:
    return definition_digest(definitions.thesis().definition)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_the_shipped_models_fly_the_thesis_definition(name):
    model = load_model(MODELS[name])
    assert model.definition_sha256 == _thesis_digest()
    check_definition(model, _thesis_digest(), MODELS[name])  # no error


def test_peg_numbers_do_not_touch_a_models_digest():
    # PEG's own section is neither trained on nor flown by the NN: the models keep working
    # when it changes (the thesis' file gained it after the shipped models were trained)
    d = definitions.thesis().definition
    steering = d.mission.steering
    other = steering.model_copy(
        update={"peg": steering.peg.model_copy(update={"first_guess_burn_s": 300.0})}
    )
    moved = d.model_copy(update={"mission": d.mission.model_copy(update={"steering": other})})
    assert definition_digest(moved) == definition_digest(d)


def test_a_model_of_another_definition_is_refused_naming_the_training_command(tmp_path):
    other = _model_file(tmp_path, definition_sha256="a" * 64)
    settings = MethodSettings(nn_model_path=str(other))
    for method in ("nn", "nn-thesis"):
        with pytest.raises(RunFailed, match="trained on definition aaaaaaaaaaaa") as exc:
            run_method(method, Case(), settings)
        assert RETRAIN in exc.value.reason
    r = ascent("fly", "--method", "nn", "--model", str(other))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and RETRAIN in r.stderr


def test_a_model_without_a_definition_digest_is_refused(tmp_path):
    old = _model_file(tmp_path, definition_sha256=None)
    with pytest.raises(RunFailed, match="records no definition digest"):
        run_method("nn", Case(), MethodSettings(nn_model_path=str(old)))


def test_the_sim_core_version_no_longer_matters(tmp_path):
    other_release = _model_file(tmp_path, sim_core_version="0.0.0")
    assert load_model(other_release).definition_sha256 == _thesis_digest()
