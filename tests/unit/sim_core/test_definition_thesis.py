"""The shipped thesis-tsto definition, loaded (validated and resolved), states exactly the
numbers sim_core flies today: each value, in internal units, == the constant of
sim_core.models.constants and of the methods (bit for bit: the file is written in the
constants' own units, so no value is converted). constants.py reads the same file as plain TOML;
test_constants_from_definition pins those constants to the thesis' literals."""

import pytest

from sim_core.definition import load
from sim_core.models import constants as C
from sim_core.models.atmosphere import us76
from sim_core.sim import results


@pytest.fixture(scope="module")
def thesis():
    return load("thesis-tsto").definition


# (attribute path in the loaded definition, the constant it must equal)
EQUAL = [
    ("planet.mu_ft3_s2", C.MU_FT3_S2),
    ("planet.radius_equatorial_ft", C.RE_EQUATORIAL_FT),
    ("planet.radius_polar_ft", C.RE_POLAR_FT),
    ("planet.radius_mean_ft", C.RE_MEAN_FT),
    ("planet.rotation_rate_rad_s", C.OMEGA_EARTH_RAD_S),
    ("planet.j_zonal", C.J_ZONAL),
    ("planet.atmosphere.kind", "us76"),
    ("planet.atmosphere.winds", None),
    ("vehicle.mass_initial_lb", C.WEIGHT_INITIAL_LB),
    ("vehicle.propellant.fuel_mass_lb", C.FUEL_INITIAL_LB),
    ("vehicle.propellant.oxidizer_mass_lb", C.OXIDIZER_INITIAL_LB),
    ("vehicle.propellant.mixture_ratio_of", C.MIXTURE_RATIO_OF),
    ("vehicle.engines.count", C.N_ENGINES),
    ("vehicle.engines.thrust_vacuum_lbf", C.THRUST_VACUUM_LB),
    ("vehicle.engines.isp_s", C.ISP_S),
    ("vehicle.engines.exit_area_ft2", C.NOZZLE_EXIT_AREA_FT2),
    ("vehicle.engines.throttle_initial", C.THROTTLE_INITIAL),
    ("vehicle.engines.throttle_min", 0.0),  # propulsion.throttle_for_accel_limit's floor
    ("vehicle.sensed_accel_limit_g", C.SENSED_ACCEL_LIMIT_G),
    ("vehicle.aero.kind", "table"),
    ("vehicle.aero.reference_area_ft2", C.AERO_REF_AREA_FT2),
    ("vehicle.aero.reference_length_ft", C.AERO_REF_LENGTH_FT),
    ("vehicle.trim.cg_x_fraction", C.CG_X_FRACTION),
    ("vehicle.trim.cg_z_fraction", C.CG_Z_FRACTION),
    ("vehicle.trim.aero_reference_x_fraction", C.AERO_REF_X_FRACTION),
    ("vehicle.trim.gimbal_points_ft", list(C.GIMBAL_POINTS_FT)),
    ("mission.initial_state.kind", "geodetic"),
    ("mission.initial_state.latitude_gd_deg", C.LATITUDE_GD_INITIAL_DEG),
    ("mission.initial_state.longitude_deg", C.LONGITUDE_INITIAL_DEG),
    ("mission.initial_state.altitude_gd_ft", C.ALTITUDE_GD_INITIAL_FT),
    ("mission.initial_state.velocity_r_fps", C.VELOCITY_R_INITIAL_FPS),
    ("mission.initial_state.azimuth_r_deg", C.AZIMUTH_R_INITIAL_DEG),
    ("mission.initial_state.flight_path_r_deg", C.FLIGHT_PATH_R_INITIAL_DEG),
    ("mission.target.perigee_altitude_range_nmi", C.TARGET_PERIGEE_NMI),
    ("mission.target.apogee_altitude_range_nmi", C.TARGET_APOGEE_NMI),
    ("mission.target.altitude_gd_range_ft", C.TARGET_ALTITUDE_GD_FT),
    ("mission.target.flight_path_i_range_deg", C.TARGET_FLIGHT_PATH_I_DEG),
    ("mission.target.apsis_tolerance_nmi", results.TOL_APSIS_NMI),
    ("mission.target.altitude_tolerance_ft", results.TOL_ALTITUDE_FT),
    ("mission.target.flight_path_tolerance_deg", results.TOL_FLIGHT_PATH_DEG),
    ("mission.steering.alpha_nodes_velocity_r_fps", C.ALPHA_NODES_VR_FPS),
    ("mission.steering.alpha_guess_deg", C.ALPHA_TABLE_NOMINAL_DEG),
    ("mission.steering.meco_velocity_i_guess_fps", C.MECO_VELOCITY_NOMINAL_FPS),
    ("mission.steering.nlp_bounds.kind", "user"),
    ("mission.steering.nlp_bounds.alpha_range_deg", (-25.0, 50.0)),
    ("mission.steering.nlp_bounds.meco_velocity_i_range_fps", (23000.0, 29000.0)),
    ("mission.steering.nlp_bounds.meco_time_range_s", (100.0, 600.0)),
    ("guidance.peg_first_guess_burn_s", C.PEG_FIRST_GUESS_BURN_S),
    ("guidance.peg_insertion_altitude_gd_ft", C.PEG_INSERTION_ALTITUDE_GD_FT),
]


@pytest.mark.parametrize(("path", "constant"), EQUAL, ids=[p for p, _ in EQUAL])
def test_the_definition_states_the_constant(thesis, path, constant):
    value = thesis
    for name in path.split("."):
        value = getattr(value, name)
    assert value == constant
    assert repr(value) == repr(constant)  # the same float to the bit, sign included


def test_the_aero_table_is_the_stand_in(thesis):
    assert thesis.vehicle.aero.table_file.endswith("aero_tsto_standin.csv")


def test_the_propellant_limit_is_off_with_the_thesis_reason(thesis):
    v = thesis.vehicle
    assert v.propellant_limit_enforced is False
    assert (
        "The propellant weights are allowed to go negative during the simulation because the "
        "optimization objective is to maximize the injected weight." in v.propellant_limit_note
    )
    # the load is short of what the target needs: a warning, not an error (3.3.1's choice)
    assert any("burn beyond its load" in w for w in load("thesis-tsto").warnings)


def test_every_value_is_read_unconverted():
    # the same file read without unit conversion gives the same model: nothing was rounded
    import tomllib

    from sim_core.definition.loading import source_path

    raw = tomllib.loads(source_path("thesis-tsto").read_text())
    d = load("thesis-tsto").definition
    assert d.vehicle.engines.thrust_vacuum_lbf == raw["vehicle"]["engines"]["thrust_vacuum_lbf"]
    assert d.planet.mu_ft3_s2 == raw["planet"]["mu_ft3_s2"]


def test_the_internal_unit_factors_are_the_constants():
    from sim_core.definition import units

    assert float(units.G0_FPS2) == C.G0_FPS2
    assert float(units.NMI_FT) == C.FT_PER_NMI
    assert float(units.DEG_RAD) == C.DEG
    # the foot and the pound-force of US76's conversions; (constants.FT_PER_M is 1 / 0.3048
    # in floats, one ulp from the exact 1250/381 that the loader multiplies by)
    assert float(units.FOOT_M) == us76.M_PER_FT
    assert float(units.LBF_N) == us76.N_PER_LBF
    assert abs(float(1 / units.FOOT_M) - C.FT_PER_M) <= 4.5e-16
