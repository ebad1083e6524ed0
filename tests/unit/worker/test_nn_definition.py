"""An NN model flies only the definition it was trained on (its digest, recorded by `ascent nn
train`): another is refused before any flight, naming the command that trains one for it, and
at submit when it is the default or given by name or file; without a model given, a run flies
the shipped model trained on its definition (found by digest), and a definition no shipped
model is trained on is refused at submit; the shipped models keep working across releases."""

import json
import tomllib
from pathlib import Path
from typing import Any

import pytest
from cli import ascent
from pydantic import ValidationError

from sim_core.definition import shipped_names
from sim_core.definition.loading import shipped_dir
from sim_core.methods.nn.guidance import DEFAULT_MODEL_PATH, MODELS, model_path, shipped_model_for
from sim_core.methods.nn.model import check_definition, content_digest, load_model
from sim_core.sim.case import Case
from worker import definitions
from worker.campaign import CampaignDefinition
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


@pytest.mark.parametrize("name", sorted(MODELS))
def test_each_shipped_model_flies_the_definition_it_is_named_for(name):
    """default and thesis-1sigma the thesis', the others the shipped definition of their
    name."""
    model = load_model(MODELS[name])
    flown = definitions.resolve(name if name in shipped_names() else definitions.THESIS).digest
    assert model.definition_sha256 == flown
    check_definition(model, flown, MODELS[name])  # no error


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
    assert load_model(other_release).definition_sha256 == definitions.thesis().digest


def _lighter() -> dict[str, Any]:
    """thesis-tsto's tables with a lighter vehicle: a definition no shipped model is trained
    on, as a client would send it inline."""
    tables = tomllib.loads((shipped_dir() / "thesis-tsto.toml").read_text())
    tables["vehicle"]["mass_initial_lb"] = 300_000.0
    return tables | {"name": "lighter"}


@pytest.mark.parametrize("name", ["thesis-tsto", "centaur-gto", "simple-vacuum"])
def test_the_default_model_is_the_shipped_one_trained_on_the_definition(name):
    loaded = definitions.resolve(name)
    path = model_path(None, loaded.digest)
    assert path == (DEFAULT_MODEL_PATH if name == "thesis-tsto" else MODELS[name])
    assert load_model(path).definition_sha256 == loaded.digest
    assert definitions.refusal("nn-thesis", loaded.definition, loaded.digest) is None


def test_a_definition_without_a_model_is_refused_at_submit_naming_the_training_command():
    lighter = definitions.resolve(_lighter())
    assert shipped_model_for(lighter.digest) is None
    reason = definitions.refusal("nn-thesis", lighter.definition, lighter.digest)
    assert reason is not None and "no shipped model is trained on" in reason
    assert RETRAIN in reason
    nn = definitions.refusal("nn", lighter.definition, lighter.digest)
    assert nn is not None and RETRAIN in nn
    with pytest.raises(ValidationError, match="nn-thesis cannot fly lighter") as exc:
        CampaignDefinition.model_validate(
            {"cases": 2, "methods": ["optimize", "nn-thesis"], "vehicle": _lighter()}
        )
    assert RETRAIN in str(exc.value)


def test_both_nn_methods_fly_every_definition_with_a_model():
    for name in ("centaur-gto", "simple-vacuum"):
        loaded = definitions.resolve(name)
        for method in ("nn", "nn-thesis"):
            assert definitions.refusal(method, loaded.definition, loaded.digest) is None
            assert method in definitions.summary(name)["methods"]


def test_a_given_model_of_another_definition_is_refused_at_submit():
    gto = definitions.resolve("centaur-gto")
    thesis = definitions.thesis()
    reason = definitions.refusal(
        "nn-thesis", gto.definition, gto.digest, {"nn_model_path": "default"}
    )
    assert reason is not None and f"trained on definition {thesis.digest[:12]}" in reason
    assert RETRAIN in reason
    for settings in (
        {"nn_model_path": "centaur-gto"},
        {"nn_model_path": str(MODELS["centaur-gto"])},
    ):
        reason = definitions.refusal("nn", thesis.definition, thesis.digest, settings)
        assert reason is not None and f"trained on definition {gto.digest[:12]}" in reason
    with pytest.raises(ValidationError, match="nn-thesis cannot fly centaur-gto"):
        CampaignDefinition.model_validate(
            {"cases": 2, "methods": ["nn-thesis"], "vehicle": "centaur-gto"}
            | {"settings": {"nn_model_path": "thesis-1sigma"}}
        )
    ok = CampaignDefinition.model_validate(
        {"cases": 2, "methods": ["optimize", "nn-thesis"], "vehicle": "centaur-gto"}
    )
    assert ok.definition_sha256 == gto.digest
