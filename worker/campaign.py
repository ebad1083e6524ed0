"""A campaign definition: what to fly (cases, seed, dispersions) and with which methods.

The same model is the body of the REST submit route, so it forbids unknown fields and
non-finite numbers; a bad definition is refused with the field named (`definition_error`).
The case limit (ASCENT_MAX_CASES) is a rule of new campaigns, not of stored ones: it is checked
when a definition is made (`make_definition`, for the CLI and the API alike).

The model's defaults are the one set of defaults: the thesis' chapter 5 campaign (500 cases of
the Table 5.1 dispersions, every thesis method and the PEG baseline). `ascent campaign run`
without options and a submit of `{}` both get them; a preset is a named set of fields over them.

Settings: `settings` are shared by every method; `method_settings[name]` gives one method's own
fields (its `Method.settings_model`) and may override shared ones for it alone; each entry is
validated against that method's model, a bad value named by its path
(`method_settings.<method>.<field>`). A run is flown with `run_settings_json(name)`.

`vehicle` and `mission` name what flies (`worker.definitions`: a shipped definition or one
inline; default the thesis'); validation resolves them into `definition` and its digest
`definition_sha256`, stored with the campaign, so a stored campaign flies what it resolved to
(one stored without them is the thesis'). The cases are drawn about the mission's nominal; a
new campaign without `dispersions` gets Table 5.1's sigmas about its initial state
(`make_definition`). A method that cannot fly the
definition is refused, naming it and why (`worker.definitions.refusal`).
"""

from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from sim_core.definition import Definition, DefinitionError
from sim_core.definition.checks import check
from sim_core.definition.loading import digest
from sim_core.uncertainty.dispersions import Dispersions, table_5_1
from worker import definitions
from worker.analysis.requirements import Requirement, default_requirements
from worker.execution.methods import METHODS, MethodSettings, known_methods
from worker.settings import Settings
from worker.validation import error_line

THESIS_CASES = 500  # thesis 5.1: 500 dispersed cases
STRESS_SIGMA = 4.0
STRESS_CASES = 256  # the 2^7 corners at 4 sigma, then as many uniform draws inside that box
# thesis chapter 5: every method; openloop flies the nominal optimum's table (thesis fig. 5.1);
# nn and nn-thesis fly the shipped model (sim_core/data/nn_model_default.json) unless
# settings.nn_model_path names another (e.g. "thesis-1sigma", the thesis' training domain:
# sim_core.methods.nn.guidance.MODELS); peg-delayed (not in the thesis) is the industry
# baseline, 100% in the box (README)
THESIS_METHODS = ("optimize", "pc", "pc-optimal", "openloop", "nn", "nn-thesis", "peg-delayed")


class CampaignDefinition(BaseModel):
    """A Monte Carlo campaign: `cases` draws of `dispersions` from `seed`, flown by `methods`.

    `kind="survey"` flies the thesis' 27-case survey instead of random draws (`cases` and
    `seed` are then ignored: the number of cases is the survey's).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    name: str = Field("", max_length=200, pattern=r"^[^\x00-\x1f\x7f]*$")  # no control chars
    kind: Literal["dispersion", "survey"] = "dispersion"
    cases: int = Field(
        THESIS_CASES,
        ge=1,
        validate_default=True,
        description="number of cases (<= ASCENT_MAX_CASES)",
    )
    seed: int = Field(0, ge=0, lt=2**63)
    vehicle: definitions.Source = Field(
        definitions.THESIS,
        description="a shipped definition's name (GET /api/v1/vehicles) or a definition "
        "inline (the tables of a definition file: planet, vehicle, mission)",
    )
    mission: definitions.Source | None = Field(
        None,
        description="the mission from another definition (a shipped name or inline tables); "
        "default: the vehicle's",
    )
    definition: Definition | None = Field(
        None, description="the resolved definition flown (filled from vehicle and mission)"
    )
    definition_sha256: str = Field("", description="the resolved definition's digest")
    methods: list[str] = Field(
        default_factory=lambda: list(THESIS_METHODS),
        min_length=1,
        description="registered method names (worker.execution.methods; GET /api/v1/methods "
        "lists them)",
    )
    dispersions: Dispersions = Field(default_factory=Dispersions)
    settings: MethodSettings = Field(default_factory=MethodSettings)
    method_settings: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        exclude_if=lambda v: not v,
        description="per method: its own settings (GET /api/v1/methods: each method's "
        "settings schema), over the shared `settings`",
    )
    task_timeout_s: float = Field(600.0, gt=0.0, le=86_400.0)
    max_attempts: int = Field(3, ge=1, le=100)
    requirements: list[Requirement] = Field(
        default_factory=default_requirements,
        max_length=100,
        description="what the runs are judged by (worker.analysis.requirements); default: "
        "those of the mission's target (a definition stored without them: the thesis')",
    )

    @field_validator("cases")
    @classmethod
    def _case_limit(cls, v: int, info: ValidationInfo) -> int:
        """`cases` <= the `max_cases` of the validation context (make_definition's), if any;
        a survey's `cases` is ignored."""
        limit = (info.context or {}).get("max_cases")
        if limit is not None and v > limit and info.data.get("kind") == "dispersion":
            raise PydanticCustomError(
                "less_than_equal",
                "at most {limit} cases per campaign (ASCENT_MAX_CASES)",
                {"limit": limit},
            )
        return v

    @field_validator("methods")
    @classmethod
    def _known_methods(cls, v: list[str]) -> list[str]:
        unknown = [m for m in v if m not in METHODS]
        if unknown:
            raise ValueError(f"unknown method {unknown[0]!r}; known: {known_methods()}")
        if len(set(v)) != len(v):
            raise ValueError("methods must be unique")
        return v

    @field_validator("method_settings")
    @classmethod
    def _method_settings(
        cls, v: dict[str, dict[str, Any]], info: ValidationInfo
    ) -> dict[str, dict[str, Any]]:
        """Each entry names one of the campaign's methods and validates against its settings
        model over the shared settings; kept as the JSON values of the fields it sets."""
        methods = info.data.get("methods") or []
        shared = info.data.get("settings") or MethodSettings()
        errors: list[InitErrorDetails] = []
        out: dict[str, dict[str, Any]] = {}
        for name, own in v.items():
            if name not in methods:
                raise ValueError(
                    f"{name!r} is not one of the campaign's methods ({', '.join(methods)})"
                )
            try:
                model = METHODS[name].settings_model.model_validate(shared.model_dump() | own)
            except ValidationError as exc:
                errors += [
                    InitErrorDetails(
                        type=PydanticCustomError(e["type"], e["msg"]),
                        loc=(name, *e["loc"]),
                        input=e.get("input"),
                    )
                    for e in exc.errors()
                ]
                continue
            out[name] = model.model_dump(mode="json", include=set(own))
        if errors:
            raise ValidationError.from_exception_data(cls.__name__, errors)
        return out

    def _refusal(self, method: str, d: Definition) -> str | None:
        """Why `method` cannot fly the definition with its settings (`definitions.refusal`)."""
        return definitions.refusal(
            method, d, self.definition_sha256, self.run_settings_json(method)
        )

    def run_settings_json(self, method: str) -> dict[str, Any]:
        """The settings `method` flies with (JSON values): the shared ones, its own over them."""
        return self.settings.model_dump(mode="json") | self.method_settings.get(method, {})

    @field_validator("requirements")
    @classmethod
    def _requirement_methods(cls, v: list[Requirement], info: ValidationInfo) -> list[Requirement]:
        methods = info.data.get("methods") or []
        for i, r in enumerate(v):
            for m in r.methods or []:
                if m not in methods:
                    raise ValueError(
                        f"requirement {i}: method {m!r} is not one of the "
                        f"campaign's ({', '.join(methods)})"
                    )
        return v

    @model_validator(mode="after")
    def _flies(self, info: ValidationInfo) -> "CampaignDefinition":
        """`definition` and its digest filled from `vehicle` and `mission` (a stored campaign's
        kept: the digest checked); a bad source is refused with the key's path under its
        field, a method that cannot fly the definition naming it and why."""
        d = self.definition
        if d is None:
            files = bool((info.context or {}).get("files"))
            try:
                loaded = definitions.resolve(self.vehicle, self.mission, files)
            except DefinitionError as exc:
                raise _source_errors(exc, self) from None
            d = loaded.definition
            self.__dict__.update(definition=d, definition_sha256=loaded.digest)  # frozen
            if "requirements" not in self.model_fields_set:  # the defaults of its target
                self.__dict__["requirements"] = default_requirements(d.mission.target, d.vehicle)
        found = check(d)
        if found.errors:
            raise _error("definition", found.errors[0], d)
        if not self.definition_sha256:  # a definition given without its digest
            self.__dict__["definition_sha256"] = digest(d)
        if self.definition_sha256 != digest(d):
            raise _error(
                "definition_sha256", "not the digest of definition", self.definition_sha256
            )
        errors = [
            InitErrorDetails(
                type=PydanticCustomError(
                    "definition_refused",
                    "{method} cannot fly {name} ({digest}): {reason}",
                    {
                        "method": m,
                        "name": d.name or "the definition",
                        "digest": self.definition_sha256[:12],
                        "reason": reason,
                    },
                ),
                loc=("methods", i),
                input=m,
            )
            for i, m in enumerate(self.methods)
            if (reason := self._refusal(m, d)) is not None
        ]
        if errors:
            raise ValidationError.from_exception_data(type(self).__name__, errors)
        try:  # the dispersions over this vehicle: its engine count (parameters.registry_for)
            self.dispersions.bound(definitions.nominal_case(d, self.definition_sha256))
        except ValueError as exc:
            raise _error("dispersions", str(exc), self.dispersions.model_dump()) from None
        return self


def _error(field: str, msg: str, given: object) -> ValidationError:
    """A refusal of one field, as pydantic's."""
    detail = InitErrorDetails(
        type=PydanticCustomError("definition", "{msg}", {"msg": msg}), loc=(field,), input=given
    )
    return ValidationError.from_exception_data("CampaignDefinition", [detail])


def _source_errors(exc: DefinitionError, d: CampaignDefinition) -> ValidationError:
    """The definition's errors under the campaign field of their source: `vehicle`, or
    `mission` for a mission key when a mission is given (inline: with the key's path)."""
    details = []
    for line in exc.errors:
        key, _, msg = line.partition(": ")
        parts = key.split(".")
        field = "mission" if d.mission is not None and parts[0] == "mission" else "vehicle"
        source = getattr(d, field)
        inline = isinstance(source, dict)
        details.append(
            InitErrorDetails(
                type=PydanticCustomError("definition", "{msg}", {"msg": msg if inline else line}),
                loc=(field, *parts) if inline else (field,),
                input=None if inline else source,
            )
        )
    return ValidationError.from_exception_data("CampaignDefinition", details)


PRESETS: dict[str, dict[str, object]] = {
    "thesis": {"name": "thesis"},  # the defaults: thesis chapter 5 (THESIS_METHODS)
    # the tails: the Table 5.1 variables at +-4 sigma, every corner (cases 0-127, bit i of the
    # case index: variable i high), then uniform draws inside the 4-sigma box (cases 128-255),
    # each with a dispersed atmosphere (sim_core.uncertainty.dispersions, sampling="corners");
    # case k's draws depend on (seed, k) only. Fewer cases: the first corners only.
    "stress": {
        "name": "stress",
        "cases": STRESS_CASES,
        "methods": ["optimize", "pc", "pc-optimal", "nn"],
        "dispersions": Dispersions(sampling="corners", corner_sigma=STRESS_SIGMA),
    },
}


def definition_error(exc: ValidationError) -> str:
    """The first error of a refused definition as one line naming the field."""
    return error_line(exc, "(definition)")


def make_definition(
    preset: str | None = None,
    *,
    max_cases: int | None = None,
    files: bool = False,
    **fields: object,
) -> CampaignDefinition:
    """A new campaign's definition: a preset (or the defaults) with `fields` (None ignored)
    over it, at most `max_cases` cases (default: the settings' ASCENT_MAX_CASES); with
    `files`, `vehicle` and `mission` may name definition files (the CLI's). Without
    `dispersions`, another definition than the thesis' is dispersed by Table 5.1 about its
    mission's initial state."""
    base: dict[str, object] = dict(PRESETS[preset]) if preset else {}
    base.update({k: v for k, v in fields.items() if v is not None})
    limit = Settings().max_cases if max_cases is None else max_cases
    context = {"max_cases": limit, "files": files}
    d = CampaignDefinition.model_validate(base, context=context)
    nominal = (
        None
        if d.definition is None
        else definitions.nominal_case(d.definition, d.definition_sha256)
    )
    if "dispersions" in base or nominal is None:
        return d
    centred = Dispersions(variables=list(table_5_1(nominal)))  # Table 5.1 about the mission
    return CampaignDefinition.model_validate(
        d.model_dump(mode="json") | {"dispersions": centred.model_dump(mode="json")},
        context=context,
    )
