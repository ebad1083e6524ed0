"""Every physical constant of the reference problem, once, with its unit and source.

Unit system of `sim_core` (thesis units): length ft, time s, force lbf, mass slug,
temperature K, angles rad internally (deg only at the edges, in names ending `_deg`).
Sources: thesis = ../shared/seed (Chapter 3), problem = ../shared/spec/problem.md. The thesis
vehicle, planet and mission come from the shipped definition `thesis-tsto`
(sim_core/data/definitions/thesis-tsto.toml, which cites the thesis for each value).
"""

import math
import tomllib
from importlib import resources

# --- conversions -----------------------------------------------------------------------------
FT_PER_M = 1.0 / 0.3048  # exact, international foot
FT_PER_NMI = 6076.1155  # problem.md
G0_FPS2 = 32.174  # standard gravity [ft/s^2], problem.md (thesis uses it for Isp)
DEG = math.pi / 180.0  # rad per deg

# --- the thesis definition ---------------------------------------------------------------------
# The planet, vehicle, initial state, nominal optimum and target below are read from the shipped
# definition data/definitions/thesis-tsto.toml (its comments cite the thesis for each value), so
# that the numbers have one source. The file is written in these constants' own units and read
# as TOML (tomllib: floats parsed exactly as Python literals), not through sim_core.definition's
# loader: that package's estimates use sim_core.models.frames, which imports this module. A test
# compares every value below with the thesis' literals, bit for bit.
_THESIS = tomllib.loads(
    (resources.files("sim_core") / "data" / "definitions" / "thesis-tsto.toml").read_text()
)
_PLANET, _VEHICLE, _MISSION = _THESIS["planet"], _THESIS["vehicle"], _THESIS["mission"]
_PROPELLANT, _ENGINES, _AERO = _VEHICLE["propellant"], _VEHICLE["engines"], _VEHICLE["aero"]
_TRIM, _START = _VEHICLE["trim"], _MISSION["initial_state"]
_TARGET, _STEERING = _MISSION["target"], _MISSION["steering"]

# --- planet (thesis 3.2.1, table 3.1) ---------------------------------------------------------
MU_FT3_S2: float = _PLANET["mu_ft3_s2"]  # gravitational parameter [ft^3/s^2]
RE_EQUATORIAL_FT: float = _PLANET["radius_equatorial_ft"]  # equatorial radius [ft]
RE_POLAR_FT: float = _PLANET["radius_polar_ft"]  # polar radius [ft] (thesis value)
RE_MEAN_FT = 0.5 * (RE_EQUATORIAL_FT + RE_POLAR_FT)  # thesis eq. 3.1, apsides reference [ft]
OMEGA_EARTH_RAD_S: float = _PLANET["rotation_rate_rad_s"]  # rotation rate [rad/s]
# zonal harmonics J2..J8 (thesis table 3.1, WGS-84 equipotential ellipsoid)
J_ZONAL: tuple[float, ...] = tuple(_PLANET["j_zonal"])

# --- vehicle (thesis 3.3) ---------------------------------------------------------------------
WEIGHT_INITIAL_LB: float = _VEHICLE["mass_initial_lb"]  # total initial weight [lb]
FUEL_INITIAL_LB: float = _PROPELLANT["fuel_mass_lb"]  # RP-1 [lb]
OXIDIZER_INITIAL_LB: float = _PROPELLANT["oxidizer_mass_lb"]  # LOX [lb]
MIXTURE_RATIO_OF: float = _PROPELLANT["mixture_ratio_of"]  # oxidizer/fuel mass ratio
N_ENGINES: int = _ENGINES["count"]
ISP_S: float = _ENGINES["isp_s"]  # vacuum specific impulse, each engine [s]
NOZZLE_EXIT_AREA_FT2: float = _ENGINES["exit_area_ft2"]  # each engine [ft^2]
THRUST_VACUUM_LB: float = _ENGINES["thrust_vacuum_lbf"]  # vacuum thrust, each engine [lbf]
THROTTLE_INITIAL: float = _ENGINES["throttle_initial"]  # thesis 3.3.2
# throttled to hold sensed acceleration <= 3 g (thesis 3.3.2)
SENSED_ACCEL_LIMIT_G: float = _VEHICLE["sensed_accel_limit_g"]
AERO_REF_AREA_FT2: float = _AERO["reference_area_ft2"]  # thesis 3.3.3
AERO_REF_LENGTH_FT: float = _AERO["reference_length_ft"]  # thesis 3.3.4
# body reference frame (thesis fig. 3.5): origin at the nose, X aft along the longitudinal
# axis, Y out the right wing, Z up (POST convention).
CG_X_FRACTION: float = _TRIM["cg_x_fraction"]  # thesis 3.3.4
CG_Z_FRACTION: float = _TRIM["cg_z_fraction"]
AERO_REF_X_FRACTION: float = _TRIM["aero_reference_x_fraction"]
# gimbal points [ft] (X, Y, Z), thesis table 3.2
GIMBAL_POINTS_FT: tuple[tuple[float, float, float], ...] = tuple(
    (x, y, z) for x, y, z in _TRIM["gimbal_points_ft"]
)

# --- initial state (thesis 3.4.1) -------------------------------------------------------------
LATITUDE_GD_INITIAL_DEG: float = _START["latitude_gd_deg"]
LONGITUDE_INITIAL_DEG: float = _START["longitude_deg"]
ALTITUDE_GD_INITIAL_FT: float = _START["altitude_gd_ft"]
VELOCITY_R_INITIAL_FPS: float = _START["velocity_r_fps"]
AZIMUTH_R_INITIAL_DEG: float = _START["azimuth_r_deg"]
FLIGHT_PATH_R_INITIAL_DEG: float = _START["flight_path_r_deg"]

# --- nominal optimum (thesis table 4.1, 4.1.1) ------------------------------------------------
ALPHA_NODES_VR_FPS: tuple[float, ...] = tuple(_STEERING["alpha_nodes_velocity_r_fps"])
ALPHA_TABLE_NOMINAL_DEG: tuple[float, ...] = tuple(_STEERING["alpha_guess_deg"])
MECO_VELOCITY_NOMINAL_FPS: float = _STEERING["meco_velocity_i_guess_fps"]
# the bounds of the trajectory-optimization NLP (sim_core.methods.table_limits)
ALPHA_RANGE_DEG: tuple[float, float] = tuple(_STEERING["nlp_bounds"]["alpha_range_deg"])
MECO_VELOCITY_RANGE_FPS: tuple[float, float] = tuple(
    _STEERING["nlp_bounds"]["meco_velocity_i_range_fps"]
)
MECO_TIME_RANGE_S: tuple[float, float] = tuple(_STEERING["nlp_bounds"]["meco_time_range_s"])
# PEG's first guess of the burn time [s] and its insertion aim [ft] (sim_core.methods.peg)
PEG_FIRST_GUESS_BURN_S: float = _THESIS["guidance"]["peg_first_guess_burn_s"]
PEG_INSERTION_ALTITUDE_GD_FT: float = _THESIS["guidance"]["peg_insertion_altitude_gd_ft"]

# --- target at MECO (thesis eq. 4.9): (low, high) ranges --------------------------------------
TARGET_PERIGEE_NMI: tuple[float, float] = tuple(_TARGET["perigee_altitude_range_nmi"])
TARGET_APOGEE_NMI: tuple[float, float] = tuple(_TARGET["apogee_altitude_range_nmi"])
TARGET_ALTITUDE_GD_FT: tuple[float, float] = tuple(_TARGET["altitude_gd_range_ft"])
TARGET_FLIGHT_PATH_I_DEG: tuple[float, float] = tuple(_TARGET["flight_path_i_range_deg"])

# --- run guards -------------------------------------------------------------------------------
ALTITUDE_FLOOR_FT = 0.0  # ground impact / altitude floor
WEIGHT_FLOOR_LB = 1000.0  # a run that burns below this has no vehicle left
# a run diving back into the atmosphere: ~17x the nominal's peak (~120 psf), far past any
# structure; also where RK4 at 1 s would go unstable in the stiff aero
DYNAMIC_PRESSURE_LIMIT_PSF = 2000.0

NN_TRAINING_CASES = 125  # thesis 4.3.1: 125 attempts, the 100 that converged kept
