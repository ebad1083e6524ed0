"""A vehicle that enforces its propellant load ends at its dry mass "propellant_depleted", in
its summary and in a guidance method's failure; the thesis' (its limit off, thesis 3.3.1) and a
case without a definition still end "weight_floor"."""

import numpy as np

from sim_core.definition import load
from sim_core.models import constants as C
from sim_core.sim import flight, results
from sim_core.sim.case import Case
from sim_core.sim.closed_loop import ended_before_meco


def _nominal(name: str) -> Case:
    return Case.nominal(load(name).definition)


def test_the_floor_of_an_enforced_load_is_the_dry_mass_and_is_named_so():
    gto = _nominal("centaur-gto")
    assert gto.propellant_enforced()
    assert gto.guards()[0] == load("centaur-gto").definition.vehicle.mass_final_lb
    assert results.frame_of(gto).propellant_enforced
    for case in (Case(), _nominal("thesis-tsto")):
        assert not case.propellant_enforced() and case.guards()[0] == C.WEIGHT_FLOOR_LB
        assert not results.frame_of(case).propellant_enforced
    assert flight.end_reason("weight_floor", True) == "propellant_depleted"
    assert flight.end_reason("weight_floor", False) == "weight_floor"
    assert flight.end_reason("altitude_floor", True) == "altitude_floor"


def test_a_guidance_failure_says_the_load_is_burned():
    x = np.zeros(8)
    x[7] = 412.34
    failed = ended_before_meco(_nominal("centaur-gto"), "weight_floor", x)
    assert failed.reason == "vehicle ended by propellant_depleted at t = 412.3 s"
    for case in (Case(), _nominal("thesis-tsto")):
        failed = ended_before_meco(case, "weight_floor", x, " (handed over)", {"k": 1.0})
        assert failed.reason == "vehicle ended by weight_floor at t = 412.3 s (handed over)"
        assert failed.details == {"k": 1.0}
