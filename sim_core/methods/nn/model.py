"""A trained neural-network guidance model: the artifact file, and training it from sets.

`NNModel` holds the three trained networks (thesis 4.3.1: "net1", "net2", "closing"), each
with its input/output scaling, its training and held-out validation errors and its training
log, plus the cubic fit of the nominal optimum's pitch history (the thesis' feasibility
bound), the digest of the definition it was trained on (`sim_core.definition`: planet,
vehicle, mission) and where the model came from (training seed and size, dispersion scale,
sim_core version, wall time).

File format: one JSON object (floats written with Python's shortest round-trip repr, so a
reloaded model evaluates bit-identically); `content_sha256` is the SHA-256 of the canonical
JSON of everything else. `load_model` refuses a missing, unreadable, altered (hash mismatch)
or malformed file, one without its definition's digest, and networks of other inputs or
outputs than the guidance feeds them (`training_set`), with `ModelError`; `check_definition`
refuses a model on another definition than its own. What a model computes depends on its
weights, its inputs and the definition it was trained on, not on the sim_core release, so a
model keeps working across releases: it is never retrained or silently reinterpreted.
"""

import bisect
import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import numpy as np

import sim_core
from sim_core.methods.nn.network import EPOCHS, CascadeNet, Scaling, train_lm
from sim_core.methods.nn.training_set import (
    CLOSING_OUTPUTS,
    NET1_INPUTS,
    NET1_OUTPUTS,
    NET2_INPUTS,
    NET2_OUTPUTS,
    TrainingSet,
)

FORMAT = "ascent-nn-model/1"
HIDDEN = (20, 20)  # thesis 4.3.1
VALIDATION_SHARE = 0.15  # share of the training cases held out for validation
TUBE_BINS = 40  # relative-velocity bins of the domain tube
TUBE_MIN_WIDTH = 0.02  # narrowest tube width, as a share of the input's half-range
NET_NAMES = {  # each network's (inputs, outputs), as the guidance feeds and reads them
    "net1": (NET1_INPUTS, NET1_OUTPUTS),
    "net2": (NET2_INPUTS, NET2_OUTPUTS),
    "closing": (NET1_INPUTS, CLOSING_OUTPUTS),
}
RETRAIN = "ascent nn train --vehicle ... --mission ..."


class ModelError(Exception):
    """A model file that cannot be used (missing, corrupt, altered, another definition's)."""


@dataclass(frozen=True)
class TrainedNet:
    """One network: parameters, scalings, names, errors (RMS in output units) and its log."""

    net: CascadeNet
    chi: np.ndarray
    in_scale: Scaling
    out_scale: Scaling
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    train_rms: tuple[float, ...]
    validation_rms: tuple[float, ...]
    info: dict[str, Any]

    @cached_property
    def _weights(self) -> dict[str, np.ndarray]:
        return self.net.unpack(self.chi)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Outputs (N, n_out) in their units for inputs (N, n_in) in theirs."""
        y = self.net.evaluate(self._weights, self.in_scale.to_unit(x))[2]
        return self.out_scale.from_unit(y)

    def to_json(self) -> dict[str, Any]:
        return {
            "hidden": list(self.net.hidden),
            "chi": self.chi.tolist(),
            "input_names": list(self.input_names),
            "output_names": list(self.output_names),
            "input_lo": self.in_scale.lo.tolist(),
            "input_hi": self.in_scale.hi.tolist(),
            "output_lo": self.out_scale.lo.tolist(),
            "output_hi": self.out_scale.hi.tolist(),
            "train_rms": list(self.train_rms),
            "validation_rms": list(self.validation_rms),
            "info": self.info,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "TrainedNet":
        ins, outs = tuple(d["input_names"]), tuple(d["output_names"])
        net = CascadeNet(len(ins), len(outs), (int(d["hidden"][0]), int(d["hidden"][1])))
        chi = np.array(d["chi"], dtype=float)
        if chi.shape != (net.n_params,):
            raise ModelError(f"network of {len(chi)} parameters, expected {net.n_params}")
        return cls(
            net,
            chi,
            Scaling(np.array(d["input_lo"]), np.array(d["input_hi"])),
            Scaling(np.array(d["output_lo"]), np.array(d["output_hi"])),
            ins,
            outs,
            tuple(d["train_rms"]),
            tuple(d["validation_rms"]),
            dict(d["info"]),
        )


@dataclass(frozen=True)
class DomainTube:
    """Net 1's training domain as a tube along the trajectories: in each of TUBE_BINS bins of
    relative velocity (monotonic along a burn), the range of the other three inputs
    (geodetic altitude, relative flight path angle, weight) over the training set. Distances
    are in widths of the tube at that velocity (at least TUBE_MIN_WIDTH of the input's
    half-range over the whole set, for bins where all cases agree, e.g. the initial weight)."""

    velocity_edges_fps: np.ndarray  # (TUBE_BINS + 1,)
    lo: np.ndarray  # (TUBE_BINS, 3)
    hi: np.ndarray  # (TUBE_BINS, 3)
    half: np.ndarray  # (3,) the inputs' half-ranges over the whole set: the distance unit

    @classmethod
    def fit(cls, inputs: np.ndarray, bins: int = TUBE_BINS) -> "DomainTube":
        v = inputs[:, 0]
        edges = np.linspace(v.min(), v.max(), bins + 1)
        k = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, bins - 1)
        lo = np.full((bins, 3), np.nan)
        hi = np.full((bins, 3), np.nan)
        for b in range(bins):
            rows = inputs[k == b, 1:]
            if len(rows):
                lo[b], hi[b] = rows.min(axis=0), rows.max(axis=0)
        filled = ~np.isnan(lo[:, 0])
        centers = 0.5 * (edges[1:] + edges[:-1])
        for j in range(3):  # an empty bin takes its neighbours' range
            lo[:, j] = np.interp(centers, centers[filled], lo[filled, j])
            hi[:, j] = np.interp(centers, centers[filled], hi[filled, j])
        half = 0.5 * (inputs[:, 1:].max(axis=0) - inputs[:, 1:].min(axis=0))
        return cls(edges, lo, hi, np.where(half > 0.0, half, 1.0))

    @cached_property
    def _rows(self) -> tuple[list[float], list[tuple[tuple[float, float, float], ...]]]:
        """Plain-float copies for `distance` (called every guidance interval: ~2 us, not the
        ~15 us of numpy on 3-vectors): edges, and per bin (lo, hi, width) per input."""
        width = np.maximum(self.hi - self.lo, TUBE_MIN_WIDTH * self.half)
        bins = [
            tuple(zip(lo, hi, w, strict=True))
            for lo, hi, w in zip(self.lo.tolist(), self.hi.tolist(), width.tolist(), strict=True)
        ]
        return self.velocity_edges_fps.tolist(), bins

    def distance(self, x: np.ndarray) -> float:
        """How far net 1's inputs x (4,) lie outside the tube, in tube widths (0 inside; a
        velocity beyond the tube's ends counts in bin widths)."""
        edges, bins = self._rows
        v, *rest = (float(c) for c in x)
        k = min(max(bisect.bisect_right(edges, v) - 1, 0), len(bins) - 1)
        d = max(edges[0] - v, v - edges[-1], 0.0) / (edges[1] - edges[0])
        for value, (lo, hi, w) in zip(rest, bins[k], strict=True):
            d = max(d, (lo - value) / w, (value - hi) / w)
        return d

    def to_json(self) -> dict[str, Any]:
        return {
            "velocity_edges_fps": self.velocity_edges_fps.tolist(),
            "lo": self.lo.tolist(),
            "hi": self.hi.tolist(),
            "half": self.half.tolist(),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "DomainTube":
        return cls(
            *(np.array(d[k], dtype=float) for k in ("velocity_edges_fps", "lo", "hi", "half"))
        )


@dataclass(frozen=True)
class NNModel:
    """The three networks, the feasibility fit, the trained-on definition's digest and the
    provenance (`meta`)."""

    nets: dict[str, TrainedNet]
    pitch_fit_deg: np.ndarray  # cubic coefficients (numpy.polyval order) of pitch vs time [s]
    tube: DomainTube
    meta: dict[str, Any]
    definition_sha256: str  # `sim_core.definition.load(...).digest` of its training cases
    content_sha256: str = ""  # of the file it was loaded from (not part of the content)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "sim_core_version": sim_core.__version__,
            "definition_sha256": self.definition_sha256,
            "meta": self.meta,
            "pitch_fit_deg": self.pitch_fit_deg.tolist(),
            "tube": self.tube.to_json(),
            "nets": {k: v.to_json() for k, v in self.nets.items()},
        }


def content_digest(body: dict[str, Any]) -> str:
    """SHA-256 of a model file's content (`content_sha256`: the file without that key)."""
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def save_model(model: NNModel, path: str | Path) -> str:
    """Write the model file; returns its content hash."""
    body = model.to_json()
    digest = content_digest(body)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(body | {"content_sha256": digest}, indent=1))
    os.replace(tmp, path)  # a reader never sees a half-written model
    return digest


def load_model(path: str | Path) -> NNModel:
    """Read and verify a model file (module docstring); ModelError says what is wrong."""
    try:
        raw = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ModelError(f"{path}: no such model file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"{path}: not a readable model file ({exc})") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise ModelError(f"{path}: not an {FORMAT} file")
    digest = raw.pop("content_sha256", None)
    if digest != content_digest(raw):
        raise ModelError(f"{path}: content hash mismatch (the file was altered or truncated)")
    definition = raw.get("definition_sha256")
    if not isinstance(definition, str) or len(definition) != 64:
        raise ModelError(
            f"{path}: records no definition digest (the definition it was trained on): "
            f"retrain with `{RETRAIN}`"
        )
    try:
        nets = {k: TrainedNet.from_json(v) for k, v in raw["nets"].items()}
        fit = np.array(raw["pitch_fit_deg"], dtype=float)
        tube = DomainTube.from_json(raw["tube"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(f"{path}: malformed model ({exc!r})") from None
    missing = set(NET_NAMES) - set(nets)
    if missing or fit.shape != (4,):
        raise ModelError(f"{path}: malformed model (missing {sorted(missing) or 'pitch fit'})")
    for name, (ins, outs) in NET_NAMES.items():
        if (nets[name].input_names, nets[name].output_names) != (ins, outs):
            raise ModelError(
                f"{path}: {name} maps {', '.join(nets[name].input_names)} to "
                f"{', '.join(nets[name].output_names)}; the guidance feeds it {', '.join(ins)} "
                f"for {', '.join(outs)}: retrain with `{RETRAIN}`"
            )
    return NNModel(nets, fit, tube, dict(raw["meta"]), definition, digest)


def recorded_definition(path: str | Path) -> str | None:
    """The definition digest a model file records, read without verifying the file (cheap:
    to choose or refuse a model before loading it); None for a file that cannot be read."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        return None
    return _recorded(str(p), st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=32)
def _recorded(path: str, mtime_ns: int, size: int) -> str | None:
    """recorded_definition(path); the file's mtime and size are part of the cache key only."""
    try:
        raw = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    digest = raw.get("definition_sha256") if isinstance(raw, dict) else None
    return digest if isinstance(digest, str) else None


def check_definition(model: NNModel, definition_sha256: str, path: str | Path) -> None:
    """ModelError unless the model was trained on the definition of this digest."""
    check_recorded(model.definition_sha256, definition_sha256, path)


def check_recorded(recorded_sha256: str, definition_sha256: str, path: str | Path) -> None:
    """ModelError unless the definition digest a model file records (`recorded_definition`)
    is this one."""
    if recorded_sha256 != definition_sha256:
        raise ModelError(
            f"{path}: trained on definition {recorded_sha256[:12]}, not on the one "
            f"flown ({definition_sha256[:12]}): train a model for it with `{RETRAIN}`"
        )


def _rms(tn: TrainedNet, s: TrainingSet) -> tuple[float, ...]:
    if not len(s.inputs):
        return tuple(float("nan") for _ in s.output_names)
    e = tn(s.inputs) - s.targets
    return tuple(float(v) for v in np.sqrt(np.mean(e * e, axis=0)))


ProgressFn = Callable[[str, int, float, float], None]


def train_net(
    name: str,
    s: TrainingSet,
    validation_cases: np.ndarray,
    seed: int,
    epochs: int = EPOCHS,
    progress: ProgressFn | None = None,
) -> TrainedNet:
    """Fit one network to a set by Levenberg-Marquardt, whole cases held out for validation.
    `progress(name, epoch, train_mse, validation_mse)` (scaled units) after every epoch."""
    tr, va = s.split(validation_cases)
    in_scale, out_scale = Scaling.fit(tr.inputs), Scaling.fit(tr.targets)
    net = CascadeNet(len(s.input_names), len(s.output_names), HIDDEN)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(3, len(name))))
    chi0 = net.initial(rng)
    t0 = time.perf_counter()
    cb = None if progress is None else (lambda e, a, b: progress(name, e, a, b))
    chi, log = train_lm(
        net,
        chi0,
        in_scale.to_unit(tr.inputs),
        out_scale.to_unit(tr.targets),
        in_scale.to_unit(va.inputs),
        out_scale.to_unit(va.targets),
        epochs,
        progress=cb,
    )
    info = {
        "epochs": log.epochs,
        "best_epoch": log.best_epoch,
        "stop_reason": log.stop_reason,
        "train_pairs": len(tr.inputs),
        "validation_pairs": len(va.inputs),
        "initial_train_mse": log.train_mse[0],
        "final_train_mse": log.train_mse[-1],
        "train_mse": log.train_mse,
        "validation_mse": log.validation_mse,
        "wall_time_s": time.perf_counter() - t0,
    }
    untrained = TrainedNet(
        net, chi, in_scale, out_scale, s.input_names, s.output_names, (), (), info
    )
    return TrainedNet(
        net,
        chi,
        in_scale,
        out_scale,
        s.input_names,
        s.output_names,
        _rms(untrained, tr),
        _rms(untrained, va),
        info,
    )


def validation_cases(n_cases: int, seed: int) -> np.ndarray:
    """The case indices held out for validation (VALIDATION_SHARE of them, at least one when
    there are three cases or more)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(4,)))
    n_val = max(1, round(VALIDATION_SHARE * n_cases)) if n_cases >= 3 else 0
    return np.sort(rng.permutation(n_cases)[:n_val])


def train_model(
    sets: dict[str, TrainingSet],
    n_cases: int,
    pitch_fit_deg: np.ndarray,
    seed: int,
    meta: dict[str, Any],
    definition_sha256: str,
    epochs: int = EPOCHS,
    progress: ProgressFn | None = None,
) -> NNModel:
    """Train the three networks on their sets (`build_sets`) of cases of the definition of
    `definition_sha256` -> NNModel."""
    val = validation_cases(n_cases, seed)
    nets = {name: train_net(name, s, val, seed, epochs, progress) for name, s in sets.items()}
    return NNModel(
        nets,
        np.asarray(pitch_fit_deg, dtype=float),
        DomainTube.fit(sets["net1"].inputs),
        meta | {"seed": seed, "validation_cases": val.tolist()},
        definition_sha256,
    )
