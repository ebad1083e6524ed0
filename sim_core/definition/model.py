"""A whole definition: the planet, the vehicle and the mission that sim_core flies.

One file may hold all three tables (`[planet]`, `[vehicle]`, `[mission]`), or a vehicle file
and a mission file may be loaded together (`loading.load`). `resolved()` fills every default,
so that a resolved definition states every number that will fly; its digest identifies it.
"""

from pydantic import Field

from sim_core.definition.guidance import Guidance
from sim_core.definition.mission import Mission
from sim_core.definition.planet import Planet
from sim_core.definition.section import Section
from sim_core.definition.vehicle import Vehicle


class Definition(Section):
    """Planet, vehicle and mission (internal units: ft, s, lbf, lb of weight, deg/rad)."""

    name: str = Field("", description="the definition's name (shipped: its file name)")
    description: str = Field("", description="what it is, in a line")
    planet: Planet
    vehicle: Vehicle
    mission: Mission
    guidance: Guidance = Field(default_factory=Guidance)

    def resolved(self) -> "Definition":
        """Every default filled in: what `ascent vehicle show` prints and what flies."""
        return self.model_copy(update={"mission": self.mission.resolved(self.planet)})
