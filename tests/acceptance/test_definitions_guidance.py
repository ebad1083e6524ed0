"""The guidance methods fly the shipped definitions other than the thesis' as a user runs them
(`ascent fly --vehicle NAME --method M`, a real subprocess): the nominal case ends at MECO
inside its own target box (the mission's tolerances), with the propellant load it enforces
kept. PEG holds no command; both stages start above 100 km, below peg-delayed's dynamic
pressure threshold, so it flies PEG from the first interval. The NN methods fly the model
shipped for the definition (found by its digest); the thesis' networks alone (`nn-thesis`)
are far coarser than the box (thesis 5.4), so landing in it is asserted for `nn` (its closing
re-target on pc's inner loop, on the definition's own aim) only."""

import json

import pytest
from cli import ascent

from sim_core.methods.nn.guidance import MODELS
from sim_core.methods.nn.model import load_model
from worker.definitions import resolve

pytestmark = pytest.mark.slow

METHODS = ("openloop", "optimize", "pc", "pc-optimal", "peg", "peg-delayed", "nn", "nn-thesis")


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_the_nominal_case_flies_into_its_own_box(name, method):
    out = ascent("fly", "--json", "--vehicle", name, "--method", method)
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["method"] == method and s["end_reason"] == "meco", s
    assert s["in_target_box"] or method == "nn-thesis", s
    assert s["injected_weight_lb"] > resolve(name).definition.vehicle.mass_final_lb
    if method.startswith("peg"):
        assert s["held_cycles"] == 0, s
    if method.startswith("nn"):
        assert s["model_sha256"] == load_model(MODELS[name]).content_sha256
