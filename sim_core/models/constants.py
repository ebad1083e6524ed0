"""Every physical constant of the reference problem, once, with its unit and source.

Unit system of `sim_core` (thesis units): length ft, time s, force lbf, mass slug,
temperature K, angles rad internally (deg only at the edges, in names ending `_deg`).
Sources: thesis = ../shared/seed (Chapter 3), problem = ../shared/spec/problem.md.
"""

import math

# --- conversions -----------------------------------------------------------------------------
FT_PER_M = 1.0 / 0.3048  # exact, international foot
FT_PER_NMI = 6076.1155  # problem.md
G0_FPS2 = 32.174  # standard gravity [ft/s^2], problem.md (thesis uses it for Isp)
DEG = math.pi / 180.0  # rad per deg

# --- planet (thesis 3.2.1, table 3.1) ---------------------------------------------------------
MU_FT3_S2 = 1.4076539e16  # gravitational parameter [ft^3/s^2]
RE_EQUATORIAL_FT = 2.092564633e7  # equatorial radius [ft]
RE_POLAR_FT = 2.085554866e7  # polar radius [ft] (thesis value; WGS-84's is 2.08554866e7)
RE_MEAN_FT = 0.5 * (RE_EQUATORIAL_FT + RE_POLAR_FT)  # thesis eq. 3.1, apsides reference [ft]
OMEGA_EARTH_RAD_S = 7.292115e-5  # rotation rate [rad/s]
# zonal harmonics J2..J8 (thesis table 3.1, WGS-84 equipotential ellipsoid)
J_ZONAL = (
    1.0826393e-3,
    -2.53215307e-6,
    -1.61098761e-6,
    -2.35785649e-7,
    5.43169846e-7,
    -3.32376398e-7,
    -1.77210399e-7,
)

# --- vehicle (thesis 3.3) ---------------------------------------------------------------------
WEIGHT_INITIAL_LB = 304863.0  # total initial weight [lb]
FUEL_INITIAL_LB = 67781.2  # RP-1 [lb]
OXIDIZER_INITIAL_LB = 176231.1  # LOX [lb]
MIXTURE_RATIO_OF = 2.6  # oxidizer/fuel mass ratio
N_ENGINES = 4
ISP_S = 346.8  # vacuum specific impulse, each engine [s]
NOZZLE_EXIT_AREA_FT2 = 6.644  # each engine [ft^2]
THRUST_VACUUM_LB = 101643.0  # vacuum thrust, each engine [lbf]
THROTTLE_INITIAL = 0.90  # thesis 3.3.2
SENSED_ACCEL_LIMIT_G = 3.0  # throttled to hold sensed acceleration <= 3 g (thesis 3.3.2)
AERO_REF_AREA_FT2 = 1364.4  # thesis 3.3.3
AERO_REF_LENGTH_FT = 73.2  # thesis 3.3.4
# body reference frame (thesis fig. 3.5): origin at the nose, X aft along the longitudinal
# axis, Y out the right wing, Z up (POST convention).
CG_X_FRACTION = 0.60  # thesis 3.3.4
CG_Z_FRACTION = 0.06
AERO_REF_X_FRACTION = 0.67
# gimbal points [ft] (X, Y, Z), thesis table 3.2
GIMBAL_POINTS_FT = (
    (70.27, 0.0, -3.093),
    (69.89, 6.312, 4.368),
    (69.89, 0.0, 10.73),
    (69.89, -6.312, 4.368),
)

# --- initial state (thesis 3.4.1) -------------------------------------------------------------
LATITUDE_GD_INITIAL_DEG = 28.5
LONGITUDE_INITIAL_DEG = 287.0
ALTITUDE_GD_INITIAL_FT = 135000.0
VELOCITY_R_INITIAL_FPS = 6000.0
AZIMUTH_R_INITIAL_DEG = 92.7
FLIGHT_PATH_R_INITIAL_DEG = 7.5

# --- nominal optimum (thesis table 4.1, 4.1.1) ------------------------------------------------
ALPHA_NODES_VR_FPS = (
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
)
ALPHA_TABLE_NOMINAL_DEG = (30.24, 26.93, 23.37, 22.13, 20.84, 14.81, 4.70, -3.84, -9.83, -15.12)
MECO_VELOCITY_NOMINAL_FPS = 25752.26

# --- target at MECO (thesis eq. 4.9): (low, high) ranges --------------------------------------
TARGET_PERIGEE_NMI = (50.0, 50.01)
TARGET_APOGEE_NMI = (100.0, 100.01)
TARGET_ALTITUDE_GD_FT = (375000.0, 380000.0)
TARGET_FLIGHT_PATH_I_DEG = (0.05, 60.0)

# --- run guards -------------------------------------------------------------------------------
ALTITUDE_FLOOR_FT = 0.0  # ground impact / altitude floor
WEIGHT_FLOOR_LB = 1000.0  # a run that burns below this has no vehicle left
# a run diving back into the atmosphere: ~17x the nominal's peak (~120 psf), far past any
# structure; also where RK4 at 1 s would go unstable in the stiff aero
DYNAMIC_PRESSURE_LIMIT_PSF = 2000.0

NN_TRAINING_CASES = 125  # thesis 4.3.1: 125 attempts, the 100 that converged kept
