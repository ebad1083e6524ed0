"""Requirements a campaign's runs are judged by (part of `worker.campaign.CampaignDefinition`).

Each requirement is a pass/fail test of one run, demanded with a probability (default 0.9973,
the two-sided 3-sigma share) at a confidence level (default 0.90); `worker.analysis.verdicts`
turns the passes into a verdict. The defaults follow the thesis (chapter 5 judges every method
by these):

* `reaches_orbit`: the run ends at MECO with a perigee above the surface (thesis 5.4's
  "reasonable orbit");
* `in_target_box`: inside the eq. 4.9 ranges widened by their tolerances (as NPSOL accepts);
* `apsides_within`: perigee and apogee within `perigee_tolerance_nmi` / `apogee_tolerance_nmi`
  of the middle of their eq. 4.9 ranges (defaults: the thesis' NN apsides errors, section 5.4:
  +-0.40 nmi perigee, +-0.25 nmi apogee);
* `injected_weight`: injected weight >= `min_injected_weight_lb` (the thesis states no payload
  requirement; the default 45,000 lb is about 90% of the nominal optimum's 50,414 lb);
* `loss_vs_optimum`: weight below the paired `optimize` run of the same case <= `max_loss_lb`
  (default 2,000 lb, about twice the thesis' mean pc loss of 1,040 lb); not applied to
  `optimize` itself;
* `column`: user-defined, `column op value` over a result column (`RESULT_COLUMNS`, units in
  the names), e.g. `{"kind": "column", "column": "meco_time_s", "op": "<=", "value": 400}`.

`methods` limits a requirement to some of the campaign's methods (default: all). A campaign
on another mission gets the defaults of its target (`default_requirements(target)`).
"""

import operator
from collections.abc import Callable
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from sim_core.definition.target import Target
from sim_core.definition.vehicle import Vehicle
from worker.store.db import SUMMARY_COLUMNS

# the share of a normal variable within +-3 sigma of its mean (two-sided; one-sided, below
# mean + 3 sigma, it would be 0.99865): "3 sigma" as the thesis uses it for its dispersions
# (section 5.1), which states no probability of its own
REQUIRED_PROBABILITY = 0.9973
CONFIDENCE = 0.90
PERIGEE_TOLERANCE_NMI = 0.40  # thesis 5.4: the NN's apsides within +-0.40 nmi for perigee
APOGEE_TOLERANCE_NMI = 0.25  # and +-0.25 nmi for apogee
THESIS_PERIGEE_NMI = 50.0  # thesis 3.4.2: the 50 x 100 nmi orbit those tolerances are of
THESIS_APOGEE_NMI = 100.0
MIN_INJECTED_WEIGHT_LB = 45_000.0
MAX_LOSS_LB = 2_000.0

# numeric result columns of a run (worker.store.db.Run, units in names) and the derived ones of
# worker.analysis.verdicts
STORED_COLUMNS = (
    *(c for c in SUMMARY_COLUMNS if c not in ("end_reason", "in_target_box")),
    "wall_time_s",
)
DERIVED_COLUMNS = ("loss_vs_optimum_lb", "perigee_error_nmi", "apogee_error_nmi")
RESULT_COLUMNS = STORED_COLUMNS + DERIVED_COLUMNS
OPS: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}


class _Requirement(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: str = Field(
        "",
        max_length=200,
        pattern=r"^[^\x00-\x1f\x7f]*$",
        description="a label (default: from the test)",
    )
    probability: float = Field(
        REQUIRED_PROBABILITY, gt=0.0, lt=1.0, description="required share of runs that pass"
    )
    confidence: float = Field(
        CONFIDENCE, gt=0.0, lt=1.0, description="confidence level of the one-sided bound"
    )
    methods: list[str] | None = Field(
        None, min_length=1, max_length=64, description="methods judged (default: all)"
    )

    def describe(self) -> str:
        raise NotImplementedError

    @property
    def label(self) -> str:
        return self.name or self.describe()

    def applies_to(self, method: str) -> bool:
        return self.methods is None or method in self.methods


class ReachesOrbit(_Requirement):
    kind: Literal["reaches_orbit"] = "reaches_orbit"

    def describe(self) -> str:
        return "reaches orbit (MECO, perigee > 0)"


class InTargetBox(_Requirement):
    kind: Literal["in_target_box"] = "in_target_box"

    def describe(self) -> str:
        return "inside the eq. 4.9 box"


class ApsidesWithin(_Requirement):
    kind: Literal["apsides_within"] = "apsides_within"
    perigee_tolerance_nmi: float = Field(PERIGEE_TOLERANCE_NMI, gt=0.0, le=1000.0)
    apogee_tolerance_nmi: float = Field(APOGEE_TOLERANCE_NMI, gt=0.0, le=1000.0)

    def describe(self) -> str:
        return (
            f"perigee within +-{self.perigee_tolerance_nmi:g} nmi, "
            f"apogee within +-{self.apogee_tolerance_nmi:g} nmi"
        )


class InjectedWeight(_Requirement):
    kind: Literal["injected_weight"] = "injected_weight"
    min_injected_weight_lb: float = Field(MIN_INJECTED_WEIGHT_LB, ge=0.0, le=1e6)

    def describe(self) -> str:
        return f"injected weight >= {self.min_injected_weight_lb:,.0f} lb"


class LossVsOptimum(_Requirement):
    kind: Literal["loss_vs_optimum"] = "loss_vs_optimum"
    max_loss_lb: float = Field(MAX_LOSS_LB, ge=-1e6, le=1e6)

    def describe(self) -> str:
        return f"loss vs the paired optimum <= {self.max_loss_lb:,.0f} lb"

    def applies_to(self, method: str) -> bool:
        return method != "optimize" and super().applies_to(method)


class ColumnTest(_Requirement):
    kind: Literal["column"] = "column"
    column: str = Field(description=f"one of {', '.join(RESULT_COLUMNS)}")
    op: Literal["<", "<=", ">", ">=", "==", "!="]
    value: float

    @field_validator("column")
    @classmethod
    def _known_column(cls, v: str) -> str:
        if v not in RESULT_COLUMNS:
            known = ", ".join(RESULT_COLUMNS)
            raise ValueError(f"unknown result column {v[:64]!r}; known: {known}")
        return v

    def describe(self) -> str:
        return f"{self.column} {self.op} {self.value:g}"

    def applies_to(self, method: str) -> bool:
        if self.column == "loss_vs_optimum_lb" and method == "optimize":
            return False
        return super().applies_to(method)


Requirement = Annotated[
    ReachesOrbit | InTargetBox | ApsidesWithin | InjectedWeight | LossVsOptimum | ColumnTest,
    Field(discriminator="kind"),
]


def default_requirements(
    target: Target | None = None, vehicle: Vehicle | None = None
) -> list[Requirement]:
    """The thesis' requirements, each at 0.9973 with 0.90 confidence, for a mission's (resolved)
    `target` and its `vehicle` (default: the thesis'):

    - the apsides tolerances are the thesis' as shares of its apsides' altitudes (0.40 nmi of
      50 nmi, 0.25 nmi of 100 nmi), at least the target box's reach from the middle of its
      range (half its width plus its tolerance), so the thesis' target gives them exactly;
    - inside the box is inside the target's;
    - the injected weight: the thesis' 45,000 lb for a vehicle that does not enforce its
      propellant load (as the thesis'), else its dry mass (the load lasts to MECO)."""
    apsides = ApsidesWithin()
    if target is not None:
        apsides = ApsidesWithin(
            perigee_tolerance_nmi=max(
                PERIGEE_TOLERANCE_NMI * target.perigee_altitude_nmi / THESIS_PERIGEE_NMI,
                _reach(target.perigee_altitude_range_nmi, target.apsis_tolerance_nmi),
            ),
            apogee_tolerance_nmi=max(
                APOGEE_TOLERANCE_NMI * target.apogee_altitude_nmi / THESIS_APOGEE_NMI,
                _reach(target.apogee_altitude_range_nmi, target.apsis_tolerance_nmi),
            ),
        )
    weight = InjectedWeight()
    if vehicle is not None and vehicle.propellant_limit_enforced:
        weight = InjectedWeight(min_injected_weight_lb=vehicle.mass_final_lb)
    return [ReachesOrbit(), InTargetBox(), apsides, weight, LossVsOptimum()]


def _reach(span: tuple[float, float] | None, tolerance: float | None) -> float:
    """Half a range's width plus its tolerance [nmi] (0 for a target not resolved)."""
    return 0.0 if span is None else 0.5 * (span[1] - span[0]) + (tolerance or 0.0)
