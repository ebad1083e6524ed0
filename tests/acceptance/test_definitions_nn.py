"""The NN methods fly the shipped definitions other than the thesis' as a user runs them (a
real subprocess): with no model given, the model shipped for the definition (found by its
digest), the nominal case to MECO, judged in the definition's own target box. `nn` (its
closing re-target on pc's inner loop, on the definition's own aim) lands in the box; the
thesis' networks alone (`nn-thesis`) are far coarser than the box (thesis 5.4), so landing in
it is not asserted for them (docs: each model's miss on its nominal)."""

import json

import pytest
from cli import ascent

from sim_core.methods.nn.guidance import MODELS
from sim_core.methods.nn.model import load_model

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("method", ["nn", "nn-thesis"])
@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_the_nominal_case_flies_to_meco_with_the_shipped_model(name, method):
    out = ascent("fly", "--json", "--vehicle", name, "--method", method)
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["end_reason"] == "meco", s
    assert s["model_sha256"] == load_model(MODELS[name]).content_sha256
    assert s["guidance_intervals"] > 0
    if method == "nn":
        assert s["in_target_box"], s
