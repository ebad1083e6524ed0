"""A case: one frozen set of conditions to fly (RocketPy-style stochastic/physical split).

The Monte Carlo layer samples dispersions into a `Case`; `ascent fly --case FILE.json` reads
the same model from a file. Fields carry their units; everything is validated on entry
(finite numbers, physical ranges) so a bad file is refused with the field named.
"""

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_core.models import constants as C
from sim_core.models import frames
from sim_core.models.atmosphere.profile import AtmosphereProfile, us76_profile

Finite = Annotated[float, Field(allow_inf_nan=False)]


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
    """Initial state just after staging (thesis 3.4.1), multipliers and atmosphere."""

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
    atmosphere: AtmosphereTable | None = Field(
        None, description="dispersed atmosphere and winds; None = US76, no winds"
    )

    def initial_state(self) -> np.ndarray:
        """ECI state x0 (8) at t = 0, where ECI and ECR axes coincide."""
        lat = self.latitude_gd_deg * C.DEG
        lon = self.longitude_deg * C.DEG
        r = frames.ecr_from_geodetic(lat, lon, self.altitude_gd_ft)
        n, e, d = frames.ned_basis(lat, lon)
        v_rel = frames.velocity_from_local_horizontal(
            self.velocity_r_fps, self.azimuth_r_deg * C.DEG, self.flight_path_r_deg * C.DEG, n, e, d
        )
        v = v_rel + frames.earth_rate_cross(r)
        return np.concatenate([frames.numeric(r), frames.numeric(v), [self.weight_lb, 0.0]])

    def atmosphere_profile(self) -> AtmosphereProfile:
        """The case's true atmosphere on the simulator's grid."""
        return us76_profile() if self.atmosphere is None else self.atmosphere.profile()

    def parameters(self) -> np.ndarray:
        """Case parameter vector p of `dynamics` (multipliers, then the atmosphere)."""
        mult = [self.thrust_multiplier, self.cd_multiplier, self.cl_multiplier, self.cm_multiplier]
        return np.concatenate([mult, self.atmosphere_profile().parameters()])

    def nominal_models(self) -> "Case":
        """The same initial state under nominal models (US76, 100% thrust and aero): what a
        guidance computer knows (thesis 4.2.1)."""
        return self.model_copy(
            update={
                "thrust_multiplier": 1.0,
                "cd_multiplier": 1.0,
                "cl_multiplier": 1.0,
                "cm_multiplier": 1.0,
                "atmosphere": None,
            }
        )
