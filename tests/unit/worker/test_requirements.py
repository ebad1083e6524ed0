"""The default requirements against the thesis (section 5.4: the NN's final apsides within
+-0.25 nmi for apogee and +-0.40 nmi for perigee), and those of another mission's target."""

import pytest

from sim_core.models import constants as C
from worker import definitions
from worker.analysis.requirements import ApsidesWithin, default_requirements
from worker.analysis.verdicts import RunRecord, outcome
from worker.campaign import make_definition

PERIGEE_MID_NMI = 0.5 * sum(C.TARGET_PERIGEE_NMI)
APOGEE_MID_NMI = 0.5 * sum(C.TARGET_APOGEE_NMI)


def run_with_errors(perigee_error_nmi: float, apogee_error_nmi: float) -> RunRecord:
    return RunRecord(
        case_index=0,
        method="nn",
        status="done",
        end_reason="meco",
        failure_reason=None,
        mcap_path=None,
        in_target_box=False,
        values={
            "perigee_altitude_nmi": PERIGEE_MID_NMI + perigee_error_nmi,
            "apogee_altitude_nmi": APOGEE_MID_NMI - apogee_error_nmi,
            "perigee_error_nmi": perigee_error_nmi,
            "apogee_error_nmi": apogee_error_nmi,
        },
    )


def test_apsides_defaults_are_the_thesis_nn_errors():
    req = ApsidesWithin()
    assert (req.perigee_tolerance_nmi, req.apogee_tolerance_nmi) == (0.40, 0.25)
    assert req.label == "perigee within +-0.4 nmi, apogee within +-0.25 nmi"
    assert any(isinstance(r, ApsidesWithin) for r in default_requirements())


def test_a_perigee_error_of_0_35_passes_and_an_apogee_error_of_0_35_fails():
    req = ApsidesWithin()
    assert outcome(req, run_with_errors(0.35, 0.20)) is True
    assert outcome(req, run_with_errors(0.20, 0.35)) is False


def test_the_default_requirements_are_those_of_the_missions_target():
    thesis = definitions.thesis().definition.mission.target
    assert default_requirements(thesis) == default_requirements()
    gto = definitions.shipped("centaur-gto").definition.mission.target
    apsides = next(r for r in default_requirements(gto) if isinstance(r, ApsidesWithin))
    # the thesis' shares of the apsides' altitudes, at least the box's reach from its middle
    per = gto.perigee_altitude_range_nmi
    reach = 0.5 * (per[1] - per[0]) + gto.apsis_tolerance_nmi
    assert apsides.perigee_tolerance_nmi == pytest.approx(reach)  # 1.5 band > 0.8 nmi
    assert reach > 0.40 * gto.perigee_altitude_nmi / 50
    assert apsides.apogee_tolerance_nmi == pytest.approx(0.25 * gto.apogee_altitude_nmi / 100)
    vehicle = definitions.shipped("centaur-gto").definition.vehicle
    weight = next(r for r in default_requirements(gto, vehicle) if r.kind == "injected_weight")
    assert weight.min_injected_weight_lb == vehicle.mass_final_lb  # it enforces its load
    lighter = definitions.thesis().definition.model_dump(mode="json")
    lighter["vehicle"]["mass_initial_lb"] = 300_000.0
    d = make_definition(vehicle=lighter, methods=["optimize"], cases=2)
    assert d.requirements == default_requirements(thesis)  # the thesis' target: its defaults
