"""The steering parameterization of a mission: the angle-of-attack table (thesis 4.1.1) and
the bounds of the trajectory-optimization NLP.

`[mission.steering]`: the relative-velocity nodes of the alpha table (`alpha_nodes_velocity_r`;
omitted: `alpha_node_count` nodes from the start's Earth-relative speed to the target orbit's
at insertion, spaced as the thesis' 10 nodes for that count (table 4.1, mapped affinely:
`mission.default_nodes_fps`), evenly for another), optional first guesses (the table's
values, the MECO inertial velocity), and `[mission.steering.nlp_bounds]`: `kind =
"mission"` (the methods derive the NLP's bounds from the mission and its nominal optimum) or
`kind = "user"` with the bounds given here; `[mission.steering.peg]` (optional): what `peg` and
`peg-delayed` take from the mission (`PegSteering`), each omitted value derived by the method
(`sim_core.methods.peg.nominal`).
"""

from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from sim_core.definition.section import Section, key_error

Range = tuple[float, float]


def _check_ranges(section: Section) -> None:
    for name in type(section).model_fields:
        v = getattr(section, name)
        if "_range_" in name and v is not None and v[0] >= v[1]:
            raise key_error(name, "low end must be below the high end")


class MissionBounds(Section):
    """The NLP's bounds follow from the mission (derived by the method)."""

    kind: Literal["mission"] = "mission"


class UserBounds(Section):
    """The NLP's bounds as the user sets them."""

    kind: Literal["user"]
    alpha_range_deg: Range = Field(description="bounds of every alpha-table value")
    meco_velocity_i_range_fps: Range = Field(description="bounds of the MECO inertial speed")
    meco_time_range_s: Range = Field(description="bounds of the MECO time")

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        _check_ranges(self)
        return self


Bounds = Annotated[MissionBounds | UserBounds, Field(discriminator="kind")]


class PegSteering(Section):
    """Powered Explicit Guidance's numbers of the mission; omitted: derived from the mission
    and the vehicle (`sim_core.methods.peg.nominal`)."""

    first_guess_burn_s: float | None = Field(
        None,
        gt=0.0,
        description="first guess of the burn time to MECO; omitted: the rocket equation's "
        "for the velocity the start needs, bounded by the load",
    )
    insertion_altitude_gd_ft: float | None = Field(
        None,
        description="the geodetic altitude the cutoff is aimed at (within the target's "
        "altitude_gd_range); omitted: the middle of that range on the target orbit",
    )


class Steering(Section):
    """Alpha table nodes and first guesses."""

    alpha_nodes_velocity_r_fps: tuple[float, ...] | None = Field(
        None, min_length=2, max_length=100, description="Earth-relative speed of each node"
    )
    alpha_node_count: int = Field(
        10, ge=2, le=100, description="number of nodes when their speeds are omitted"
    )
    alpha_guess_deg: tuple[float, ...] | None = Field(
        None, description="first guess of the table's values, one per node"
    )
    meco_velocity_i_guess_fps: float | None = Field(
        None, gt=0.0, description="first guess of the MECO inertial speed"
    )
    nlp_bounds: Bounds = Field(default_factory=MissionBounds)
    peg: PegSteering = Field(default_factory=PegSteering)

    @model_validator(mode="after")
    def _nodes(self) -> Self:
        nodes = self.alpha_nodes_velocity_r_fps
        if nodes is not None and any(b <= a for a, b in zip(nodes, nodes[1:], strict=False)):
            raise key_error("alpha_nodes_velocity_r_fps", "must be strictly increasing")
        given_count = "alpha_node_count" in self.model_fields_set
        if nodes is not None and given_count and self.alpha_node_count != len(nodes):
            raise key_error("alpha_node_count", f"{len(nodes)} node speeds are given")
        n = self.alpha_node_count if nodes is None else len(nodes)
        if self.alpha_guess_deg is not None and len(self.alpha_guess_deg) != n:
            raise key_error("alpha_guess_deg", f"needs {n} values, one per node")
        return self
