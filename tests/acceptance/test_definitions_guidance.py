"""The guidance methods fly the shipped definitions other than the thesis' as a user runs them
(`ascent fly --vehicle NAME --method M`, a real subprocess): the nominal case ends at MECO
inside its own target box, with the propellant load it enforces kept."""

import json

import pytest
from cli import ascent

from worker.definitions import resolve

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("method", ["pc", "pc-optimal"])
@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_the_nominal_case_flies_into_its_own_box(name, method):
    out = ascent("fly", "--json", "--vehicle", name, "--method", method)
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["end_reason"] == "meco" and s["in_target_box"], s
    assert s["injected_weight_lb"] > resolve(name).definition.vehicle.mass_final_lb
