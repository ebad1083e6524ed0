"""PEG flies the shipped definitions other than the thesis' as a user runs it (`ascent fly
--vehicle NAME --method peg|peg-delayed`, a real subprocess): each nominal case ends at MECO
with its state inside its own target box (every eq. 4.9 quantity within its range, no
tolerance, but for a range of zero width), the load it enforces kept, no command held; both
stages start above 100 km, below peg-delayed's dynamic pressure threshold, so it flies PEG
from the first interval."""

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
    # a range of zero width (the circular orbit's flight path angle, [0, 0] deg) no flight
    # meets exactly: there the residual is held to the mission's own tolerance
    # (simple-vacuum's PEG flight: 3.6e-5 deg above 0), every other one must be 0
    point = {k for k, lo, hi in zip(residuals, box.lower, box.upper, strict=True) if lo == hi}
    tolerance = definition.mission.target.flight_path_tolerance_deg
    assert point <= {"flight_path_i_deg"}, point
    for k, v in residuals.items():
        assert v <= tolerance if k in point else v == 0.0, (residuals, s)
    assert s["in_target_box"], s
    assert s["injected_weight_lb"] > definition.vehicle.mass_final_lb  # propellant left
    assert s["held_cycles"] == 0, s
