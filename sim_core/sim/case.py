"""A case: one frozen set of conditions to fly (RocketPy-style stochastic/physical split).

The Monte Carlo layer samples dispersions into a `Case`; `ascent fly --case FILE.json` reads
the same model from a file. Fields carry their units; everything is validated on entry
(finite numbers, physical ranges) so a bad file is refused with the field named.
"""

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_core.definition.initial_state import GeodeticStart
from sim_core.definition.model import Definition
from sim_core.models import constants as C
from sim_core.models import frames
from sim_core.models import planet_numbers as planets
from sim_core.models import vehicle_numbers as vehicles
from sim_core.models.aero import AeroTables, standin_sha256, unit_tables
from sim_core.models.atmosphere.planet_profile import planet_profile
from sim_core.models.atmosphere.profile import ALTITUDE_GRID_FT, AtmosphereProfile, us76_profile
from sim_core.models.dynamics import THESIS_GUARDS, THESIS_NODE_MAP

Finite = Annotated[float, Field(allow_inf_nan=False)]
IspS = Annotated[float, Field(ge=10.0, le=10_000.0)]  # a vacuum specific impulse [s]
NODE_AFFINE_TOLERANCE = 1e-9  # a node set's distance from an affine image, over its span [-]


class AtmosphereTable(BaseModel):
    """A tabulated atmosphere vs geodetic altitude (thesis 3.2.2: the GRAM99 table set)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    altitude_gd_ft: list[Finite] = Field(min_length=2, max_length=5000)
    temperature_k: list[Annotated[float, Field(gt=0, allow_inf_nan=False)]]
    pressure_psf: list[Annotated[float, Field(gt=0, allow_inf_nan=False)]]
    density_slug_ft3: list[Annotated[float, Field(gt=0, allow_inf_nan=False)]]
    speed_of_sound_fps: list[Annotated[float, Field(gt=0, allow_inf_nan=False)]]
    wind_north_fps: list[Finite] | None = None
    wind_east_fps: list[Finite] | None = None
    wind_down_fps: list[Finite] | None = None

    @model_validator(mode="after")
    def _same_lengths(self) -> "AtmosphereTable":
        n = len(self.altitude_gd_ft)
        if any(b <= a for a, b in zip(self.altitude_gd_ft, self.altitude_gd_ft[1:], strict=False)):
            raise ValueError("altitude_gd_ft must be strictly increasing")
        for name in type(self).model_fields:
            v = getattr(self, name)
            if v is not None and len(v) != n:
                raise ValueError(f"{name} must have {n} values like altitude_gd_ft")
        return self

    @classmethod
    def on_grid(cls, profile: AtmosphereProfile) -> "AtmosphereTable":
        """A profile's table on `ALTITUDE_GRID_FT` (`profile()` reads it back exactly on the
        grid, to round-off in pressure and density)."""
        return cls(
            altitude_gd_ft=ALTITUDE_GRID_FT.tolist(),
            temperature_k=profile.temperature_k.tolist(),
            pressure_psf=profile.pressure_psf.tolist(),
            density_slug_ft3=profile.density_slug_ft3.tolist(),
            speed_of_sound_fps=profile.speed_of_sound_fps.tolist(),
            wind_north_fps=profile.wind_north_fps.tolist(),
            wind_east_fps=profile.wind_east_fps.tolist(),
            wind_down_fps=profile.wind_down_fps.tolist(),
        )

    def profile(self) -> AtmosphereProfile:
        """Resampled onto the simulator's grid."""

        def arr(v: list[float] | None) -> np.ndarray | None:
            return None if v is None else np.asarray(v, dtype=float)

        return AtmosphereProfile.from_table(
            np.asarray(self.altitude_gd_ft, dtype=float),
            np.asarray(self.temperature_k, dtype=float),
            np.asarray(self.pressure_psf, dtype=float),
            np.asarray(self.density_slug_ft3, dtype=float),
            np.asarray(self.speed_of_sound_fps, dtype=float),
            arr(self.wind_north_fps),
            arr(self.wind_east_fps),
            arr(self.wind_down_fps),
        )


class Case(BaseModel):
    """Initial state just after staging (thesis 3.4.1), multipliers, the engines' Isp and
    atmosphere, and the definition flown (planet, vehicle, mission; omitted: the thesis',
    `thesis-tsto`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    latitude_gd_deg: float = Field(C.LATITUDE_GD_INITIAL_DEG, ge=-89.0, le=89.0)
    longitude_deg: float = Field(C.LONGITUDE_INITIAL_DEG, ge=-360.0, le=360.0)
    altitude_gd_ft: float = Field(C.ALTITUDE_GD_INITIAL_FT, ge=10_000.0, le=600_000.0)
    velocity_r_fps: float = Field(C.VELOCITY_R_INITIAL_FPS, gt=100.0, le=35_000.0)
    azimuth_r_deg: float = Field(C.AZIMUTH_R_INITIAL_DEG, ge=-360.0, le=360.0)
    flight_path_r_deg: float = Field(C.FLIGHT_PATH_R_INITIAL_DEG, ge=-45.0, le=60.0)
    weight_lb: float = Field(C.WEIGHT_INITIAL_LB, gt=C.WEIGHT_FLOOR_LB, le=1e7)
    thrust_multiplier: float = Field(1.0, gt=0.0, le=3.0)
    cd_multiplier: float = Field(1.0, ge=0.0, le=10.0)
    cl_multiplier: float = Field(1.0, ge=0.0, le=10.0)
    cm_multiplier: float = Field(1.0, ge=-10.0, le=10.0)
    engine_isp_s: tuple[IspS, ...] | None = Field(
        None,
        exclude_if=lambda v: v is None,
        description="vacuum Isp of each engine [s]; None: the vehicle's",
    )
    atmosphere: AtmosphereTable | None = Field(
        None,
        description="dispersed atmosphere and winds; None: the planet's (the thesis': US76, "
        "no winds)",
    )
    definition: Definition | None = Field(
        None,
        exclude_if=lambda d: d is None,
        description="the resolved definition flown (planet, vehicle, mission); None: thesis-tsto",
    )

    @model_validator(mode="after")
    def _one_isp_per_engine(self) -> "Case":
        count = C.N_ENGINES if self.definition is None else self.definition.vehicle.engines.count
        if self.engine_isp_s is not None and len(self.engine_isp_s) != count:
            raise ValueError(f"engine_isp_s: {len(self.engine_isp_s)} values for {count} engines")
        return self

    @classmethod
    def nominal(cls, definition: Definition) -> "Case":
        """The nominal case of a definition: its mission's initial state, its vehicle's mass.
        ValueError for an initial state this Case cannot hold (the inertial form)."""
        d = definition.resolved()
        start = d.mission.initial_state
        if not isinstance(start, GeodeticStart):
            raise ValueError("mission.initial_state: only the geodetic form flies so far")  # noqa: TRY004
        names = (
            "latitude_gd_deg",
            "longitude_deg",
            "altitude_gd_ft",
            "velocity_r_fps",
            "azimuth_r_deg",
            "flight_path_r_deg",
        )
        return cls(
            **{k: getattr(start, k) for k in names},
            weight_lb=d.vehicle.mass_initial_lb,
            definition=d,
        )

    def vehicle_numbers(self) -> vehicles.VehicleNumbers:
        """The vehicle's runtime numbers (`sim_core.models.vehicle_numbers`), with the case's
        own Isp per engine if it has them."""
        n = (
            vehicles.THESIS
            if self.definition is None
            else vehicles.from_definition(self.definition.vehicle)
        )
        return n if self.engine_isp_s is None else n.with_engine_isp(self.engine_isp_s)

    def planet_numbers(self) -> planets.PlanetNumbers:
        """The planet's runtime numbers (`sim_core.models.planet_numbers`)."""
        if self.definition is None:
            return planets.THESIS
        return planets.from_definition(self.definition.planet)

    def check_compiled(self) -> None:
        """ValueError naming what of the definition does not fly yet: alpha nodes that are not
        an affine image of the compiled ones (`node_map`), aero tables other than the
        shipped stand-in's (the methods fly their `aero` argument; constant aero flies on
        `aero.unit_tables`). The vehicle's Isp, acceleration limit and engine count fly as
        ratios on the compiled literals (`vehicle_numbers`), the planet's atmosphere as the
        case's profile (`atmosphere_profile`)."""
        if self.definition is None:
            return
        d = self.definition
        differ = []
        if self._node_map() is None:
            differ.append(
                "mission.steering.alpha_nodes_velocity_r_fps (only an affine image of the "
                f"thesis' {len(C.ALPHA_NODES_VR_FPS)} nodes)"
            )
        aero = d.vehicle.aero
        if aero.kind == "table" and aero.table_sha256 != standin_sha256():
            differ.append("vehicle.aero (only the stand-in's tables, or constant aero)")
        if differ:
            raise ValueError(
                "this definition cannot fly yet: it changes what the compiled code holds "
                "as the thesis': " + ", ".join(differ)
            )

    def aero_tables(self) -> AeroTables | None:
        """The aero tables the case flies by default: `aero.unit_tables` for constant aero
        (its coefficients fly as factors, `aero_constants`), None (the stand-in's) for
        tables."""
        if self.definition is None or self.definition.vehicle.aero.kind == "table":
            return None
        return unit_tables()

    def aero_constants(self) -> tuple[float, float, float]:
        """(CD, CL, CM) of constant aero, flown as factors on the case's multipliers over
        `aero.unit_tables`; (1, 1, 1) for tables."""
        aero = None if self.definition is None else self.definition.vehicle.aero
        if aero is None or aero.kind == "table":
            return (1.0, 1.0, 1.0)
        return (aero.cd, aero.cl, aero.cm)

    def node_map(self) -> tuple[float, float]:
        """(k1 [-], k0 [ft/s]) of the steering's node map (`dynamics.NODE_MAP`): the mission's
        nodes m_i = a t_i + b on the compiled nodes t_i (`constants.ALPHA_NODES_VR_FPS`) fly
        as v k1 + k0 = (v - b) / a on them; exactly (1, 0) for the thesis' nodes."""
        k = self._node_map()
        if k is None:
            self.check_compiled()
        assert k is not None
        return k

    def _node_map(self) -> tuple[float, float] | None:
        """`node_map`, or None for nodes that are not an affine image of the compiled ones
        (to NODE_AFFINE_TOLERANCE of their span)."""
        if self.definition is None:
            return THESIS_NODE_MAP
        nodes = self.definition.resolved().mission.steering.alpha_nodes_velocity_r_fps
        t = C.ALPHA_NODES_VR_FPS
        if nodes is None or len(nodes) != len(t):
            return None
        if tuple(nodes) == t:
            return THESIS_NODE_MAP
        a = (nodes[-1] - nodes[0]) / (t[-1] - t[0])
        b = nodes[0] - a * t[0]
        span = nodes[-1] - nodes[0]
        residual = max(abs(a * ti + b - m) for ti, m in zip(t, nodes, strict=True))
        if residual > NODE_AFFINE_TOLERANCE * span:
            return None
        return (1.0 / a, -b / a)

    def propellant_enforced(self) -> bool:
        """Does the definition enforce its vehicle's propellant load: is the weight floor the
        dry mass (`guards`), so that a flight reaching it ends "propellant_depleted"
        (`flight.end_reason`)?"""
        return self.definition is not None and self.definition.vehicle.propellant_limit_enforced

    def guards(self) -> tuple[float, float]:
        """The run guards (`dynamics.GUARDS`): the weight floor [lb] (the dry mass when the
        definition enforces its propellant load) and the dynamic pressure limit [psf]."""
        if self.definition is None:
            return THESIS_GUARDS
        v = self.definition.vehicle
        floor = v.mass_final_lb if self.propellant_enforced() else C.WEIGHT_FLOOR_LB
        return (floor, C.DYNAMIC_PRESSURE_LIMIT_PSF)

    def initial_state(self) -> np.ndarray:
        """ECI state x0 (8) at t = 0, where ECI and ECR axes coincide."""
        lat = self.latitude_gd_deg * C.DEG
        lon = self.longitude_deg * C.DEG
        pn = self.planet_numbers()
        a, b = pn.radius_equatorial_ft, pn.radius_polar_ft
        r = frames.ecr_from_geodetic(lat, lon, self.altitude_gd_ft, a, b)
        n, e, d = frames.ned_basis(lat, lon)
        v_rel = frames.velocity_from_local_horizontal(
            self.velocity_r_fps, self.azimuth_r_deg * C.DEG, self.flight_path_r_deg * C.DEG, n, e, d
        )
        v = v_rel + frames.earth_rate_cross(r, pn.rotation_rate_rad_s)
        return np.concatenate([frames.numeric(r), frames.numeric(v), [self.weight_lb, 0.0]])

    def has_atmosphere(self) -> bool:
        """Has the case's planet an atmosphere (the thesis' does; kind "none" is a vacuum, which
        a dispersion leaves alone)?"""
        return self.definition is None or self.definition.planet.atmosphere.kind != "none"

    def atmosphere_profile(self) -> AtmosphereProfile:
        """The case's true atmosphere on the simulator's grid: its own table, else its planet's
        (`planet_profile`), else US76."""
        if self.atmosphere is not None:
            return self.atmosphere.profile()
        if self.definition is not None:
            return planet_profile(self.definition.planet.atmosphere)
        return us76_profile()

    def parameters(self) -> np.ndarray:
        """Case parameter vector p of `dynamics`: the case scalars (the multipliers, those of
        CD, CL, CM times `aero_constants`, the vehicle's and the planet's numbers, the run
        guards and the steering's node map: runtime inputs of the compiled dynamics), then the
        atmosphere."""
        self.check_compiled()
        cd, cl, cm = self.aero_constants()
        mult = [
            self.thrust_multiplier,
            self.cd_multiplier * cd,
            self.cl_multiplier * cl,
            self.cm_multiplier * cm,
        ]
        return np.concatenate(
            [
                mult,
                self.vehicle_numbers().vector(),
                self.planet_numbers().vector(),
                self.guards(),
                self.node_map(),
                self.atmosphere_profile().parameters(),
            ]
        )
