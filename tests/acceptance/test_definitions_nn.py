"""nn-thesis flies the shipped definitions other than the thesis' as a user runs it (a real
subprocess): with no model given, the model shipped for the definition (found by its digest),
the nominal case to MECO, judged in the definition's own target box. The thesis' networks are
far coarser than the box (thesis 5.4), so landing in it is not asserted (docs: each model's
miss on its nominal)."""

import json

import pytest
from cli import ascent

from sim_core.methods.nn.guidance import MODELS
from sim_core.methods.nn.model import load_model

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_nn_thesis_flies_the_nominal_case_to_meco_with_the_shipped_model(name):
    out = ascent("fly", "--json", "--vehicle", name, "--method", "nn-thesis")
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["end_reason"] == "meco", s
    assert s["model_sha256"] == load_model(MODELS[name]).content_sha256
    assert s["guidance_intervals"] > 0


def test_nn_is_refused_for_another_definition_naming_why():
    out = ascent("fly", "--vehicle", "centaur-gto", "--method", "nn")
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert "only the thesis definition" in out.stderr
