"""Cascade-forward network with an analytic Jacobian, trained by Levenberg-Marquardt (thesis
4.3.1-4.3.2, eqs. 4.10-4.32).

Architecture (thesis fig. 4.12, eqs. 4.14-4.19): inputs P (n_in), two hidden layers of
`hidden` tansig neurons (f(x) = 2 / (1 + exp(-2x)) - 1 = tanh x, eq. 4.10), a linear output
layer, and cascade connections (every layer sees the inputs and all earlier layers):

    a1 = tanh(IW1 P + b1)                              (4.14, 4.15)
    a2 = tanh(IW2 P + LW21 a1 + b2)                    (4.16, 4.17)
    y  = IW3 P + LW31 a1 + LW32 a2 + b3                (4.18, 4.19)

Inputs and outputs are mapped linearly to [-1, 1] over the training set's range (`Scaling`,
MATLAB's mapminmax). The parameter vector chi concatenates, layer by layer, the input
weights, the layer weights and the bias (row-major), in the order of `CascadeNet.SHAPES`.

`jacobian` is d y / d chi for every sample and output by backpropagation of the sensitivities
(eqs. 4.25-4.32: delta3 = 1, delta2 = LW32' delta3 * f', delta1 = (LW31' + LW21' delta2) * f'),
vectorised over samples. `train_lm` is the Levenberg-Marquardt loop of eqs. 4.21-4.23
(Hagan and Menhaj; MATLAB trainlm's mu schedule): dchi = (J'J + mu I)^-1 J'e on the scaled
errors e = T - y, mu / 10 after an epoch that lowers the error, x 10 and retry otherwise;
it stops at the epoch cap, at mu_max, at the error goal, or when the held-out validation
error has not improved for `max_fail` epochs (the weights of the best validation epoch are
kept).
"""

from dataclasses import dataclass, field
from typing import Any

import numpy as np

MU_INIT = 1e-3
MU_DEC = 0.1
MU_INC = 10.0
MU_MAX = 1e10
ERROR_GOAL = 1e-10  # thesis 4.3.2: set to force training until no further improvement
MAX_FAIL = 6  # epochs without a validation improvement (MATLAB's default)
EPOCHS = 500  # thesis 4.3.2


@dataclass(frozen=True)
class Scaling:
    """Linear map of each column from [lo, hi] to [-1, 1] (constant columns map to 0)."""

    lo: np.ndarray
    hi: np.ndarray
    half: np.ndarray = field(init=False, repr=False)
    mid: np.ndarray = field(init=False, repr=False)

    @classmethod
    def fit(cls, data: np.ndarray) -> "Scaling":
        return cls(np.min(data, axis=0), np.max(data, axis=0))

    def __post_init__(self) -> None:
        h = 0.5 * (self.hi - self.lo)
        object.__setattr__(self, "half", np.where(h > 0.0, h, 1.0))
        object.__setattr__(self, "mid", 0.5 * (self.lo + self.hi))

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mid) / self.half

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        return u * self.half + self.mid


class CascadeNet:
    """The network's shapes and its evaluation; parameters are a flat vector chi."""

    def __init__(self, n_in: int, n_out: int, hidden: tuple[int, int] = (20, 20)) -> None:
        self.n_in, self.n_out, self.hidden = n_in, n_out, hidden
        h1, h2 = hidden
        self.SHAPES: tuple[tuple[str, tuple[int, ...]], ...] = (
            ("IW1", (h1, n_in)),
            ("b1", (h1,)),
            ("IW2", (h2, n_in)),
            ("LW21", (h2, h1)),
            ("b2", (h2,)),
            ("IW3", (n_out, n_in)),
            ("LW31", (n_out, h1)),
            ("LW32", (n_out, h2)),
            ("b3", (n_out,)),
        )
        ends = np.cumsum([int(np.prod(s)) for _, s in self.SHAPES])
        self.n_params = int(ends[-1])
        self._slices = [
            (n, s, int(e - np.prod(s)), int(e)) for (n, s), e in zip(self.SHAPES, ends, strict=True)
        ]

    def unpack(self, chi: np.ndarray) -> dict[str, np.ndarray]:
        """The named weight arrays of chi (views, no copies)."""
        return {name: chi[a:b].reshape(shape) for name, shape, a, b in self._slices}

    def initial(self, rng: np.random.Generator) -> np.ndarray:
        """Random weights: N(0, 1 / fan_in) for the hidden layers, small outputs."""
        h1, h2 = self.hidden
        parts = []
        for name, shape in self.SHAPES:
            fan = {"IW1": self.n_in, "IW2": self.n_in + h1, "LW21": self.n_in + h1}.get(name)
            if fan is not None:
                parts.append(rng.normal(0.0, 1.0 / np.sqrt(fan), shape).ravel())
            elif name in ("IW3", "LW31", "LW32"):
                parts.append(rng.normal(0.0, 0.1 / np.sqrt(self.n_in + h1 + h2), shape).ravel())
            else:
                parts.append(np.zeros(shape).ravel())
        return np.concatenate(parts)

    def _layers(self, chi: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        w = self.unpack(chi)
        return (w, *self.evaluate(w, p))

    @staticmethod
    def evaluate(w: dict[str, np.ndarray], p: np.ndarray) -> tuple[Any, ...]:
        """(a1, a2, y) of scaled inputs p (N, n_in) for unpacked weights w."""
        a1 = np.tanh(p @ w["IW1"].T + w["b1"])
        a2 = np.tanh(p @ w["IW2"].T + a1 @ w["LW21"].T + w["b2"])
        y = p @ w["IW3"].T + a1 @ w["LW31"].T + a2 @ w["LW32"].T + w["b3"]
        return a1, a2, y

    def forward(self, chi: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Outputs (N, n_out) of scaled inputs p (N, n_in), eqs. 4.14-4.19."""
        return self._layers(chi, p)[3]

    def jacobian(self, chi: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(outputs (N, n_out), d outputs / d chi (N * n_out, n_params), rows sample-major)."""
        w, a1, a2, y = self._layers(chi, p)
        n, k = p.shape[0], self.n_out
        eye = np.eye(k)[None, :, :]  # d y_k / d (row j of an output-layer weight): k == j
        d2 = w["LW32"][None, :, :] * (1.0 - a2 * a2)[:, None, :]  # (N, K, H2), eq. 4.28
        d1 = (w["LW31"][None, :, :] + d2 @ w["LW21"]) * (1.0 - a1 * a1)[:, None, :]  # 4.31

        def outer(d: np.ndarray, a: np.ndarray) -> np.ndarray:
            return (d[:, :, :, None] * a[:, None, None, :]).reshape(n, k, -1)

        blocks = {
            "IW1": outer(d1, p),
            "b1": d1,
            "IW2": outer(d2, p),
            "LW21": outer(d2, a1),
            "b2": d2,
            "IW3": outer(np.broadcast_to(eye, (n, k, k)), p),
            "LW31": outer(np.broadcast_to(eye, (n, k, k)), a1),
            "LW32": outer(np.broadcast_to(eye, (n, k, k)), a2),
            "b3": np.broadcast_to(eye, (n, k, k)),
        }
        jac = np.concatenate([blocks[name] for name, _ in self.SHAPES], axis=2)
        return y, jac.reshape(n * k, self.n_params)


@dataclass
class TrainingLog:
    """What training did: per-epoch scaled mean squared errors, the stop reason."""

    epochs: int = 0
    stop_reason: str = ""
    best_epoch: int = 0
    train_mse: list[float] = field(default_factory=list)
    validation_mse: list[float] = field(default_factory=list)


def _mse(net: CascadeNet, chi: np.ndarray, p: np.ndarray, t: np.ndarray) -> float:
    e = t - net.forward(chi, p)
    return float(np.mean(e * e))


def train_lm(
    net: CascadeNet,
    chi: np.ndarray,
    p: np.ndarray,
    t: np.ndarray,
    p_val: np.ndarray,
    t_val: np.ndarray,
    epochs: int = EPOCHS,
    max_fail: int = MAX_FAIL,
    progress: Any = None,
) -> tuple[np.ndarray, TrainingLog]:
    """Levenberg-Marquardt on scaled inputs p (N, n_in) and targets t (N, n_out), validation
    on (p_val, t_val) -> (best-validation parameters, log). `progress(epoch, train_mse,
    validation_mse)` is called after every epoch."""
    log = TrainingLog()
    mu = MU_INIT
    e = (t - net.forward(chi, p)).ravel()
    sse = float(e @ e)
    val = _mse(net, chi, p_val, t_val) if len(p_val) else float("nan")
    best, best_val, fails = chi.copy(), val, 0
    log.train_mse.append(sse / e.size)
    log.validation_mse.append(val)
    eye = np.eye(net.n_params)
    for epoch in range(1, epochs + 1):
        if sse / e.size < ERROR_GOAL:
            log.stop_reason = "error goal reached"
            break
        _, jy = net.jacobian(chi, p)
        jtj = jy.T @ jy
        g = jy.T @ e  # = -(d SSE / d chi) / 2: the step direction of eq. 4.21 with J = -jy
        while mu <= MU_MAX:
            try:
                step = np.linalg.solve(jtj + mu * eye, g)
            except np.linalg.LinAlgError:
                mu *= MU_INC
                continue
            trial = chi + step
            e_t = (t - net.forward(trial, p)).ravel()
            sse_t = float(e_t @ e_t)
            if sse_t < sse:
                chi, e, sse = trial, e_t, sse_t
                mu *= MU_DEC
                break
            mu *= MU_INC
        else:
            log.stop_reason = "mu reached its maximum (no further gain)"
            log.epochs = epoch - 1
            break
        log.epochs = epoch
        val = _mse(net, chi, p_val, t_val) if len(p_val) else float("nan")
        log.train_mse.append(sse / e.size)
        log.validation_mse.append(val)
        if progress is not None:
            progress(epoch, sse / e.size, val)
        if not len(p_val) or val < best_val:
            best, best_val, fails, log.best_epoch = chi.copy(), val, 0, epoch
        else:
            fails += 1
            if fails >= max_fail:
                log.stop_reason = f"validation error not improved for {max_fail} epochs"
                break
    else:
        log.stop_reason = f"epoch cap ({epochs})"
    if not log.stop_reason:
        log.stop_reason = "stopped"
    return best, log
