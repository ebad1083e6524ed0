"""PEG flies the shipped definitions other than the thesis' as a user runs it (`ascent fly
--vehicle NAME --method peg|peg-delayed`, a real subprocess): each nominal case ends at MECO
with its state inside its own target box (every eq. 4.9 quantity within its range, no
tolerance), the load it enforces kept, every cycle after the first converged; peg-delayed flies
PEG from the first interval where the dynamic pressure is below its threshold from the start
(both stages start above 100 km)."""

import json

import numpy as np
import pytest
from cli import ascent

from sim_core.methods.table_limits import box_of
from sim_core.sim.case import Case
from worker.definitions import resolve

pytestmark = pytest.mark.slow

SUMMARY = ("perigee_altitude_nmi", "apogee_altitude_nmi", "altitude_gd_ft", "flight_path_i_deg")


@pytest.mark.parametrize("method", ["peg", "peg-delayed"])
@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_the_nominal_case_flies_into_its_own_box(name, method):
    out = ascent("fly", "--json", "--vehicle", name, "--method", method)
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["method"] == method and s["end_reason"] == "meco", s
    definition = resolve(name).definition
    box = box_of(Case.nominal(definition))
    residuals = box.residuals(np.array([s[k] for k in SUMMARY]))
    assert all(v == 0.0 for v in residuals.values()), (residuals, s)
    assert s["in_target_box"], s
    assert s["injected_weight_lb"] > definition.vehicle.mass_final_lb  # propellant left
    assert s["held_cycles"] == 0, s
