"""The parameters a dispersion can reach: a registry of paths, each one entry.

A dispersion names a dotted path, with its unit in the last key. A path is accepted only if an
entry of the registry says where its value goes, so that every dispersed value is flown. The
shipped registry `REACHABLE` holds what a flight consumes today: the fields of
`sim_core.sim.case.Case` (initial state, initial weight, thrust and aero multipliers, the
engines' Isp) and the scalar parameters of the dispersed atmosphere
(`sim_core.uncertainty.dispersed_atmosphere`):

=============================================  ========================  ====================
path                                           alias (Case field)        nominal
=============================================  ========================  ====================
mission.initial_state.latitude_gd_deg          latitude_gd_deg           28.5 deg
mission.initial_state.longitude_deg            longitude_deg             287.0 deg
mission.initial_state.altitude_gd_ft           altitude_gd_ft            135,000 ft
mission.initial_state.velocity_r_fps           velocity_r_fps            6,000 ft/s
mission.initial_state.azimuth_r_deg            azimuth_r_deg             92.7 deg
mission.initial_state.flight_path_r_deg        flight_path_r_deg         7.5 deg
vehicle.mass_initial_lb                        weight_lb                 304,863 lb
vehicle.thrust_multiplier                      thrust_multiplier         1 (vacuum thrust)
vehicle.engines[*].isp_s                       (engine_isp_s, per engine) 346.8 s each
aero.cd_multiplier, aero.cl_multiplier,        cd_multiplier, ...        1
aero.cm_multiplier
atmosphere.density_sigma_scale, ...            (AtmosphereDispersion)    the campaign's value
=============================================  ========================  ====================

(the atmosphere entries: density_sigma_scale, temperature_sigma_scale, wind_sigma_scale,
correlation_length_ft, wind_correlation_length_ft, density_temperature_correlation.)

A list-valued entry (`count` elements, a path with `[*]`: `vehicle.engines[*].isp_s`)
expands to one path per element (`vehicle.engines[0].isp_s`, ...), or stays one common path
when the dispersion says `common = true`; `[i]` names one element. `REACHABLE` counts the
thesis vehicle's four engines at its Isp; `registry_for(case)` is the registry of the vehicle a
case flies: as many engines as it has, at its own Isp. A new reachable parameter is one more
`Parameter` in `REACHABLE`.
"""

import re
from collections.abc import Iterable
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Literal

from sim_core.models import constants as C
from sim_core.sim.case import Case

__all__ = ["REACHABLE", "Parameter", "Registry", "registry_for"]

_INDEX = re.compile(r"\[(\d+)\]")


@dataclass(frozen=True)
class Parameter:
    """One reachable parameter: `path` (with `[*]` if list-valued, then `count` elements),
    where it goes (`target`: a Case field or an AtmosphereDispersion field, `field` its name)
    and `nominal`, its value when not dispersed (None: read from the Case defaults or from the
    campaign's atmosphere model)."""

    path: str
    target: Literal["case", "atmosphere"]
    field: str
    aliases: tuple[str, ...] = ()
    count: int | None = None
    nominal: tuple[float, ...] | float | None = None

    def nominal_value(
        self, element: int | None, atmosphere: object, case: Case | None = None
    ) -> float:
        """The nominal of the parameter (of one element of a list-valued one); a Case field's
        is that of `case` (default: the Case defaults, the thesis')."""
        if self.nominal is not None:
            v = self.nominal
            return float(v[element or 0] if isinstance(v, tuple) else v)
        if self.target == "atmosphere":
            return float(getattr(atmosphere, self.field))
        return float(getattr(case or Case(), self.field))


class Registry:
    """Paths (and aliases) to their `Parameter`; `resolve` refuses a path of none."""

    def __init__(self, parameters: Iterable[Parameter]) -> None:
        self.parameters = tuple(parameters)
        self._by_name: dict[str, Parameter] = {}
        self._stored_names: dict[str, str | None] = {}  # stored_name's answers
        for p in self.parameters:
            for name in (p.path, *p.aliases):
                if name in self._by_name:
                    raise ValueError(f"registry: {name!r} twice")
                self._by_name[name] = p

    def paths(self) -> list[str]:
        return [p.path for p in self.parameters]

    def with_count(self, path: str, count: int, nominal: float) -> "Registry":
        """The same registry with the list-valued parameter `path` given `count` elements,
        each of nominal value `nominal`."""
        p, _ = self.resolve(path)
        new = replace(p, count=count, nominal=(nominal,) * count)
        return Registry(new if q is p else q for q in self.parameters)

    def resolve(self, path: str, in_range: bool = True) -> tuple[Parameter, int | None]:
        """The parameter a path (or alias) names, and the element index of `[i]` (None: the
        path as registered); `in_range=False` takes any index. ValueError naming the known
        paths otherwise."""
        m = _INDEX.search(path)
        key = _INDEX.sub("[*]", path) if m else path
        p = self._by_name.get(key)
        if p is None and m is not None and _INDEX.sub("", path) in self._by_name:
            raise ValueError(f"path {path!r}: {_INDEX.sub('', path)!r} is not a list")
        if p is None:
            raise ValueError(
                f"unknown path {path!r}: no parameter of the registry is reached by it "
                f"(reachable: {', '.join(self.paths())}; aliases: the Case field names)"
            )
        if m is None:
            return p, None
        i = int(m.group(1))
        if p.count is None or (in_range and i >= p.count):
            raise ValueError(f"path {path!r}: index {i} out of range (it has {p.count} elements)")
        return p, i

    def canonical(self, path: str, in_range: bool = True) -> str:
        """The registered spelling of a path or alias (an element keeps its index)."""
        p, i = self.resolve(path, in_range)
        return p.path if i is None else p.path.replace("[*]", f"[{i}]")

    def stored_name(self, key: str) -> str | None:
        """The canonical path of a stored draw's key (a path, an element, or a Case field name
        as the seven-variable form stored it; an element of any index: another vehicle may
        have more engines); None for a key that names no parameter (the atmosphere
        summaries). Remembered per key (the registry never changes, and every case of a
        campaign stores the same keys: a page of cases asks for each key again)."""
        if key not in self._stored_names:
            try:
                self._stored_names[key] = self.canonical(key, in_range=False)
            except ValueError:
                self._stored_names[key] = None
        return self._stored_names[key]

    def expand(self, path: str, common: bool) -> list[tuple[str, int | None]]:
        """The draw names of one dispersion with their element index: one per element of a
        `[*]` path (one common name, index None, when `common`), else the canonical path."""
        p, i = self.resolve(path)
        if p.count is None or i is not None:
            if common:
                raise ValueError(f"path {path!r}: common applies to a [*] path only")
            return [(self.canonical(path), i)]
        if common:
            return [(p.path, None)]
        return [(p.path.replace("[*]", f"[{k}]"), k) for k in range(p.count)]


ENGINE_ISP = "vehicle.engines[*].isp_s"


def _case(path: str, field: str) -> Parameter:
    return Parameter(path, "case", field, aliases=(field,))


def _atmosphere(field: str) -> Parameter:
    return Parameter(f"atmosphere.{field}", "atmosphere", field)


REACHABLE = Registry(
    [
        _case("mission.initial_state.latitude_gd_deg", "latitude_gd_deg"),
        _case("mission.initial_state.longitude_deg", "longitude_deg"),
        _case("mission.initial_state.altitude_gd_ft", "altitude_gd_ft"),
        _case("mission.initial_state.velocity_r_fps", "velocity_r_fps"),
        _case("mission.initial_state.azimuth_r_deg", "azimuth_r_deg"),
        _case("mission.initial_state.flight_path_r_deg", "flight_path_r_deg"),
        _case("vehicle.mass_initial_lb", "weight_lb"),
        _case("vehicle.thrust_multiplier", "thrust_multiplier"),
        Parameter(ENGINE_ISP, "case", "engine_isp_s", count=C.N_ENGINES, nominal=C.ISP_S),
        _case("aero.cd_multiplier", "cd_multiplier"),
        _case("aero.cl_multiplier", "cl_multiplier"),
        _case("aero.cm_multiplier", "cm_multiplier"),
        _atmosphere("density_sigma_scale"),
        _atmosphere("temperature_sigma_scale"),
        _atmosphere("wind_sigma_scale"),
        _atmosphere("correlation_length_ft"),
        _atmosphere("wind_correlation_length_ft"),
        _atmosphere("density_temperature_correlation"),
    ]
)
"""Every parameter a campaign's flight consumes today (module docstring), for the thesis
vehicle."""


def registry_for(case: Case | None) -> Registry:
    """The registry of the vehicle `case` flies (None: the thesis'): its engine count and
    Isp for `vehicle.engines[*].isp_s`; `REACHABLE` itself for the thesis vehicle's."""
    if case is None or case.definition is None:
        return REACHABLE
    e = case.definition.vehicle.engines
    return _for_engines(e.count, e.isp_s)


@lru_cache(maxsize=32)
def _for_engines(count: int, isp_s: float) -> Registry:
    if (count, isp_s) == (C.N_ENGINES, C.ISP_S):
        return REACHABLE
    return REACHABLE.with_count(ENGINE_ISP, count, isp_s)
