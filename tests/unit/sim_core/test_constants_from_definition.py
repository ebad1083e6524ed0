"""sim_core.models.constants reads the thesis vehicle, planet and mission from the shipped
thesis-tsto definition: every value is still the thesis' literal, bit for bit (repr compares
the exact float, its sign and its type), so that every flight is what it was."""

import pytest

from sim_core.models import constants as C

# the thesis' values as constants.py stated them before it read the definition
LITERALS = {
    "MU_FT3_S2": 1.4076539e16,
    "RE_EQUATORIAL_FT": 2.092564633e7,
    "RE_POLAR_FT": 2.085554866e7,
    "RE_MEAN_FT": 0.5 * (2.092564633e7 + 2.085554866e7),
    "OMEGA_EARTH_RAD_S": 7.292115e-5,
    "J_ZONAL": (
        1.0826393e-3,
        -2.53215307e-6,
        -1.61098761e-6,
        -2.35785649e-7,
        5.43169846e-7,
        -3.32376398e-7,
        -1.77210399e-7,
    ),
    "WEIGHT_INITIAL_LB": 304863.0,
    "FUEL_INITIAL_LB": 67781.2,
    "OXIDIZER_INITIAL_LB": 176231.1,
    "MIXTURE_RATIO_OF": 2.6,
    "N_ENGINES": 4,
    "ISP_S": 346.8,
    "NOZZLE_EXIT_AREA_FT2": 6.644,
    "THRUST_VACUUM_LB": 101643.0,
    "THROTTLE_INITIAL": 0.90,
    "SENSED_ACCEL_LIMIT_G": 3.0,
    "AERO_REF_AREA_FT2": 1364.4,
    "AERO_REF_LENGTH_FT": 73.2,
    "CG_X_FRACTION": 0.60,
    "CG_Z_FRACTION": 0.06,
    "AERO_REF_X_FRACTION": 0.67,
    "GIMBAL_POINTS_FT": (
        (70.27, 0.0, -3.093),
        (69.89, 6.312, 4.368),
        (69.89, 0.0, 10.73),
        (69.89, -6.312, 4.368),
    ),
    "LATITUDE_GD_INITIAL_DEG": 28.5,
    "LONGITUDE_INITIAL_DEG": 287.0,
    "ALTITUDE_GD_INITIAL_FT": 135000.0,
    "VELOCITY_R_INITIAL_FPS": 6000.0,
    "AZIMUTH_R_INITIAL_DEG": 92.7,
    "FLIGHT_PATH_R_INITIAL_DEG": 7.5,
    "ALPHA_NODES_VR_FPS": (
        6000.0,
        8500.0,
        9000.0,
        9500.0,
        10000.0,
        12000.0,
        16000.0,
        20000.0,
        23000.0,
        26000.0,
    ),
    "ALPHA_TABLE_NOMINAL_DEG": (
        30.24,
        26.93,
        23.37,
        22.13,
        20.84,
        14.81,
        4.70,
        -3.84,
        -9.83,
        -15.12,
    ),
    "MECO_VELOCITY_NOMINAL_FPS": 25752.26,
    "TARGET_PERIGEE_NMI": (50.0, 50.01),
    "TARGET_APOGEE_NMI": (100.0, 100.01),
    "TARGET_ALTITUDE_GD_FT": (375000.0, 380000.0),
    "TARGET_FLIGHT_PATH_I_DEG": (0.05, 60.0),
    # peg's literals before they moved into the file (sim_core.methods.peg.cycle)
    "PEG_FIRST_GUESS_BURN_S": 280.0,
    "PEG_INSERTION_ALTITUDE_GD_FT": 375_500.0,
}


def _typed(x):
    """The value with the type of every element, so that 4 and 4.0 differ."""
    if isinstance(x, tuple):
        return tuple(_typed(v) for v in x)
    return (type(x).__name__, repr(x))


@pytest.mark.parametrize("name", sorted(LITERALS))
def test_constant_is_the_thesis_literal(name):
    assert _typed(getattr(C, name)) == _typed(LITERALS[name])
