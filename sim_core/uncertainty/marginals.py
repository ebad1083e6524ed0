"""One dispersed variable: a distribution by name, its parameters, and how it applies.

Distributions (`distribution`, then `parameters` in the unit of the path, or in the unit of a
multiplier / an increment for `apply = "multiply"` / `"add"`):

* ``normal`` (scipy.stats.norm): ``mean``, ``sigma`` (>= 0);
* ``truncnorm`` (scipy.stats.truncnorm): ``mean``, ``sigma`` (> 0), ``low``, ``high`` (the
  truncation bounds in the unit of the draw; scipy's a, b are (low - mean) / sigma, ...);
* ``uniform`` (scipy.stats.uniform): ``low``, ``high``; or ``mean``, ``half_width`` (the
  seven-variable form's uniform, mean +- half_width);
* ``triang`` (scipy.stats.triang): ``low``, ``mode``, ``high``;
* ``lognorm`` (scipy.stats.lognorm): ``s`` (sigma of the log), ``scale`` (the median,
  exp(mu)), optional ``loc`` (default 0) -- scipy's own parameters;
* ``beta`` (scipy.stats.beta): ``a``, ``b`` (> 0), optional ``loc`` (default 0), ``scale``
  (default 1) -- scipy's own parameters;
* ``choice``: ``values`` (a list) and ``weights`` (a list as long, >= 0, not all 0; normalized);
* ``fixed``: ``value``.

A draw is the distribution's inverse CDF (`ppf`) at a uniform u kept inside
[2^-54, 1 - 2^-53] (normal draws within -8.3 and +8.2 sigma), then clipped to ``clip`` = [low, high]
if given (random and Latin-hypercube sampling). `apply`: ``value`` (the draw is the
parameter's value), ``add`` (nominal + draw) or ``multiply`` (nominal * draw).

Corner sampling puts a variable at the quantiles of +-corner_sigma of a normal,
ppf(Phi(+-corner_sigma)) (a bounded distribution: just inside its ends, 0.13% of its mass
beyond them at 3 sigma); with ``corner_step``, at
median +- corner_sigma * corner_step instead (the seven-variable form's box, mean +-
corner_sigma * sigma).
"""

from functools import lru_cache
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator
from scipy.special import ndtr, ndtri

__all__ = ["DISTRIBUTIONS", "U_EPS", "U_TOP", "Dispersion"]

U_EPS = 2.0**-54  # keeps a uniform draw inside (0, 1) for an inverse CDF (normal: -8.3 sigma)
U_TOP = 1.0 - 2.0**-53  # the largest double below 1 (normal: +8.2 sigma)
ApplyMode = Literal["value", "add", "multiply"]
DISTRIBUTIONS: dict[str, tuple[tuple[frozenset[str], ...], frozenset[str]]] = {
    # name: (the accepted sets of required parameters, the optional ones)
    "normal": ((frozenset({"mean", "sigma"}),), frozenset()),
    "truncnorm": ((frozenset({"mean", "sigma", "low", "high"}),), frozenset()),
    "uniform": ((frozenset({"low", "high"}), frozenset({"mean", "half_width"})), frozenset()),
    "triang": ((frozenset({"low", "mode", "high"}),), frozenset()),
    "lognorm": ((frozenset({"s", "scale"}),), frozenset({"loc"})),
    "beta": ((frozenset({"a", "b"}),), frozenset({"loc", "scale"})),
    "choice": ((frozenset({"values", "weights"}),), frozenset()),
    "fixed": ((frozenset({"value"}),), frozenset()),
}
"""The distributions by name (module docstring) and their parameters."""


def _array_as_tuple(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


# A JSON array read as a tuple in strict validation of Python data too: a model with a "before"
# validator (`Dispersions`) is validated from Python objects even when the request was JSON, and
# strict validation of Python data takes only a tuple for a tuple (a submit is strict).
ArrayTuple = BeforeValidator(_array_as_tuple)


@lru_cache(maxsize=256)
def _frozen(name: str, items: tuple[tuple[str, float], ...]) -> Any:
    """The frozen scipy.stats distribution of a scipy-backed `Dispersion`."""
    import scipy.stats  # here: ~0.7 s to import, and the normal and fixed kinds never need it

    p = dict(items)
    if name == "truncnorm":
        a, b = (p["low"] - p["mean"]) / p["sigma"], (p["high"] - p["mean"]) / p["sigma"]
        return scipy.stats.truncnorm(a, b, loc=p["mean"], scale=p["sigma"])
    if name == "uniform":
        return scipy.stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
    if name == "triang":
        width = p["high"] - p["low"]
        return scipy.stats.triang((p["mode"] - p["low"]) / width, loc=p["low"], scale=width)
    if name == "lognorm":
        return scipy.stats.lognorm(p["s"], loc=p.get("loc", 0.0), scale=p["scale"])
    return scipy.stats.beta(p["a"], p["b"], loc=p.get("loc", 0.0), scale=p.get("scale", 1.0))


class Dispersion(BaseModel):
    """One dispersed parameter (module docstring): `path` (sim_core.uncertainty.parameters),
    `distribution` and `parameters`, `apply`, and for a `[*]` path whether one draw is
    `common` to every element."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    path: str = Field(min_length=1, max_length=200)
    distribution: Literal[
        "normal", "truncnorm", "uniform", "triang", "lognorm", "beta", "choice", "fixed"
    ]
    parameters: dict[str, float | list[float]]
    apply: ApplyMode = "value"
    common: bool = Field(False, description="a [*] path: one draw for every element")
    clip: Annotated[tuple[float, float], ArrayTuple] | None = Field(
        None, description="[low, high] bounds of a draw"
    )
    corner_step: float | None = Field(
        None, ge=0.0, description="corners: median +- corner_sigma * corner_step"
    )

    @model_validator(mode="after")
    def _parameters(self) -> "Dispersion":
        required, optional = DISTRIBUTIONS[self.distribution]
        names = set(self.parameters)
        if not any(r <= names and names <= r | optional for r in required):
            forms = " or ".join("{" + ", ".join(sorted(r | optional)) + "}" for r in required)
            raise ValueError(
                f"{self.path}: {self.distribution} takes parameters {forms}, got "
                f"{{{', '.join(sorted(names))}}}"
            )
        lists = [k for k, v in self.parameters.items() if isinstance(v, list)]
        if self.distribution == "choice":
            v, w = self.parameters["values"], self.parameters["weights"]
            if not isinstance(v, list) or not isinstance(w, list) or not v or len(v) != len(w):
                raise ValueError(f"{self.path}: choice needs values and weights, lists as long")
            if min(w) < 0.0 or sum(w) <= 0.0:
                raise ValueError(f"{self.path}: choice weights must be >= 0 and not all 0")
        elif lists:
            raise ValueError(f"{self.path}: parameter {lists[0]} must be a number")
        else:
            self._check_numbers()
        if self.clip is not None and not self.clip[0] <= self.clip[1]:
            raise ValueError(f"{self.path}: clip must be [low, high] with low <= high")
        return self

    def _check_numbers(self) -> None:
        p = self.scalars()
        bad = ""
        if self.distribution == "normal" and p["sigma"] < 0.0:
            bad = "sigma must be >= 0"
        elif self.distribution == "uniform" and "half_width" in p and p["half_width"] < 0.0:
            bad = "half_width must be >= 0"
        elif self.distribution in ("uniform", "triang") and "low" in p and p["low"] >= p["high"]:
            bad = "low must be < high"
        elif self.distribution == "triang" and not p["low"] <= p["mode"] <= p["high"]:
            bad = "mode must be within [low, high]"
        elif self.distribution == "truncnorm" and not (p["sigma"] > 0 and p["low"] < p["high"]):
            bad = "sigma must be > 0 and low < high"
        elif self.distribution in ("lognorm", "beta"):
            x = self.ppf(np.array([0.0, 0.5, 1.0]))
            if not np.all(np.isfinite(x)):
                bad = "scipy.stats gives no distribution for these parameters"
        if bad:
            raise ValueError(f"{self.path}: {self.distribution}: {bad}")

    def scalars(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.parameters.items() if not isinstance(v, list)}

    @property
    def is_fixed(self) -> bool:
        return self.distribution == "fixed"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The draws at cumulative probabilities u (inverse CDF), not clipped."""
        u = np.clip(np.asarray(u, dtype=float), U_EPS, U_TOP)
        p = self.scalars()
        kind = self.distribution
        if kind == "fixed":
            return np.full_like(u, p["value"])
        if kind == "normal":
            return p["mean"] + p["sigma"] * ndtri(u)
        if kind == "uniform" and "half_width" in p:
            return p["mean"] + p["half_width"] * (2.0 * u - 1.0)
        if kind == "choice":
            values = np.asarray(self.parameters["values"], dtype=float)
            w = np.cumsum(np.asarray(self.parameters["weights"], dtype=float))
            i = np.searchsorted(w / w[-1], u, side="right")
            return values[np.minimum(i, len(values) - 1)]
        return np.asarray(_frozen(kind, tuple(sorted(p.items()))).ppf(u), dtype=float)

    def draw(self, u: float) -> float:
        """The (clipped) draw at one cumulative probability u."""
        x = float(self.ppf(np.array([u]))[0])
        if self.clip is not None:
            x = min(max(x, self.clip[0]), self.clip[1])
        return x

    def corner(self, side: float, corner_sigma: float) -> float:
        """The draw at `side` in [-1, 1] of the corner box (module docstring)."""
        if self.is_fixed:
            return float(self.parameters["value"])  # type: ignore[arg-type]
        if self.corner_step is not None:
            median = float(self.ppf(np.array([0.5]))[0])
            return float(median + side * corner_sigma * self.corner_step)
        return float(self.ppf(np.array([ndtr(side * corner_sigma)]))[0])

    def center_spread(self) -> tuple[float, float]:
        """The distribution's mean and standard deviation (the survey's levels)."""
        p = self.scalars()
        if self.distribution == "fixed":
            return p["value"], 0.0
        if self.distribution == "normal":
            return p["mean"], p["sigma"]
        if self.distribution == "uniform" and "half_width" in p:
            return p["mean"], p["half_width"] / np.sqrt(3.0)
        if self.distribution == "choice":
            v = np.asarray(self.parameters["values"], dtype=float)
            w = np.asarray(self.parameters["weights"], dtype=float) / sum(
                self.parameters["weights"]  # type: ignore[arg-type]
            )
            m = float(v @ w)
            return m, float(np.sqrt(w @ (v - m) ** 2))
        f = _frozen(self.distribution, tuple(sorted(p.items())))
        return float(f.mean()), float(f.std())

    def applied(self, x: float, nominal: float) -> float:
        """The parameter's value for a draw x (its `apply` on the nominal)."""
        if self.apply == "add":
            return nominal + x
        if self.apply == "multiply":
            return nominal * x
        return x
