"""The NN training pipeline (thesis 4.3.1): optimize cases as campaign runs, sample, train.

1. Two campaigns of method `optimize` in a private store (SQLite file + data dir under
   `work_dir`): `cases` cases drawn from the Table 5.1 initial-state dispersions only (sigmas
   times `sigma_scale`; nominal thrust, aero and US76: `training_dispersions`), and the
   nominal case alone (the feasibility bound's pitch history), of the definition `vehicle` /
   `mission` name (`worker.definitions`; default the thesis', its initial state the means).
   The campaign engine's `Worker`
   runs them on `workers` processes like any campaign, so they can be spread, resumed and
   inspected the same way.
2. The converged runs' MCAP logs (`/state`, `/aero`) are read back into trajectories
   (`sim_core.methods.nn.training_set.Trajectory`) and sampled into the three training sets;
   failed cases are left out (thesis: the 100 that converged of 125 attempts).
3. `sim_core.methods.nn.model.train_model` trains the three networks (Levenberg-Marquardt,
   validation on held-out cases); the model is returned with its provenance and the digest
   of the definition it was trained on.
"""

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import sqlalchemy as sa

from sim_core.methods.nn.model import EPOCHS, NNModel, train_model
from sim_core.methods.nn.training_set import NET1_SPACING_S, Trajectory, build_sets
from sim_core.models import constants as C
from sim_core.sim import results
from sim_core.sim.case import Case
from sim_core.uncertainty.dispersions import TABLE_5_1_LEGACY, Dispersions, Distribution
from worker import definitions
from worker.campaign import CampaignDefinition
from worker.execution.loop import Worker
from worker.execution.prepare import create_campaign
from worker.execution.trajectory_log import read_channel
from worker.store.db import Run, make_engine, upgrade_schema
from worker.store.states import RunStatus

STATE_FIELDS = (
    "time_s",
    "velocity_r_fps",
    "altitude_gd_ft",
    "flight_path_r_deg",
    "weight_lb",
    "velocity_i_fps",
    "position_eci_ft",
    "velocity_eci_fps",
)

Log = Callable[[str], None]


def _fixed(mean: float) -> Distribution:
    return Distribution(kind="fixed", mean=mean, sigma=0.0)


def training_dispersions(sigma_scale: float = 1.0, nominal: Case | None = None) -> Dispersions:
    """Table 5.1's initial-state dispersions (sigmas x sigma_scale) about the initial state of
    `nominal` (default: the thesis'), nominal everything else."""
    return Dispersions(**_training_fields(sigma_scale, nominal), atmosphere={"enabled": False})


def _training_fields(sigma_scale: float, nominal: Case | None) -> dict[str, Distribution]:
    """The seven-variable form of `training_dispersions`."""
    t = TABLE_5_1_LEGACY
    wide = {
        name: t[name].model_copy(
            update={"sigma": t[name].sigma * sigma_scale}
            | ({} if nominal is None else {"mean": float(getattr(nominal, name))})
        )
        for name in ("altitude_gd_ft", "velocity_r_fps", "flight_path_r_deg")
    }
    return wide | {
        "thrust_multiplier": _fixed(1.0),
        "cd_multiplier": _fixed(1.0),
        "cl_multiplier": _fixed(1.0),
        "cm_multiplier": _fixed(1.0),
    }


def nominal_dispersions(nominal: Case | None = None) -> Dispersions:
    """Every variable fixed at its mean: the one case is the nominal (default: the thesis')."""
    fields = {name: _fixed(d.mean) for name, d in _training_fields(1.0, nominal).items()}
    return Dispersions(**fields, atmosphere={"enabled": False})


def trajectory_from_mcap(path: Path) -> Trajectory:
    """A run's time histories as read back from its MCAP log."""
    st = read_channel(path, "/state", STATE_FIELDS)
    ae = read_channel(path, "/aero", ["pitch_r_deg"])
    return Trajectory(
        **{k: np.asarray(v, dtype=float) for k, v in st.items()},
        pitch_r_deg=np.asarray(ae["pitch_r_deg"], dtype=float),
    )


def optimize_training_cases(
    work_dir: Path,
    cases: int,
    seed: int,
    workers: int,
    sigma_scale: float = 1.0,
    log: Log | None = None,
    vehicle: definitions.Source = definitions.THESIS,
    mission: definitions.Source | None = None,
) -> tuple[list[Trajectory], Trajectory, dict[str, Any]]:
    """Step 1-2 of the module docstring -> (trajectories of the converged cases in case order,
    the nominal optimum's trajectory, figures, with the definition's digest and its planet's
    (mu, mean radius) the apsides are measured on, None for the thesis')."""
    work_dir = Path(work_dir)
    work_dir.mkdir(parents=True, exist_ok=True)
    url = f"sqlite:///{(work_dir / 'nn-training.db').resolve()}"
    upgrade_schema(url)
    engine = make_engine(url)
    t0 = time.perf_counter()
    loaded = definitions.resolve(vehicle, mission, files=True)
    case = definitions.nominal_case(loaded.definition, loaded.digest)
    common = {
        "seed": seed,
        "methods": ["optimize"],
        "definition": loaded.definition,
        "definition_sha256": loaded.digest,
    }
    train = CampaignDefinition.model_validate(
        common
        | {
            "name": "nn-training",
            "cases": cases,
            "dispersions": training_dispersions(sigma_scale, case),
        }
    )
    nominal = CampaignDefinition.model_validate(
        common | {"name": "nn-nominal", "cases": 1, "dispersions": nominal_dispersions(case)}
    )
    cid = create_campaign(engine, train)
    nid = create_campaign(engine, nominal)
    total = cases + 1
    done = [0]

    def progress() -> None:
        done[0] += 1
        if log:
            log(f"optimized {done[0]}/{total} ({time.perf_counter() - t0:.1f} s)")

    quiet = (lambda _m: None) if log is None else log
    Worker(engine, work_dir, workers, log=quiet).run(None, on_progress=progress)
    with engine.connect() as conn:
        rows = conn.execute(
            sa.select(
                Run.campaign_id, Run.case_index, Run.status, Run.mcap_path, Run.failure_reason
            )
            .where(Run.campaign_id.in_((cid, nid)))
            .order_by(Run.campaign_id, Run.case_index)
        ).all()
    engine.dispose()
    trajs, nominal_traj, failures = [], None, []
    for r in rows:
        if r.status != RunStatus.DONE:
            failures.append(f"case {r.case_index}: {r.status} {r.failure_reason or ''}".strip())
            continue
        tr = trajectory_from_mcap(work_dir / r.mcap_path)
        if r.campaign_id == nid:
            nominal_traj = tr
        else:
            trajs.append(tr)
    if nominal_traj is None:
        raise RuntimeError("the nominal case did not optimize: " + "; ".join(failures))
    figures = {
        "cases_attempted": cases,
        "cases_converged": len(trajs),
        "failures": failures,
        "optimize_wall_time_s": time.perf_counter() - t0,
        "nominal_optimum_weight_lb": float(nominal_traj.weight_lb[-1]),
        "definition_sha256": loaded.digest,
        "planet": results.frame_of(case or Case()).planet,
    }
    return trajs, nominal_traj, figures


def train_pipeline(
    work_dir: Path,
    cases: int = C.NN_TRAINING_CASES,
    seed: int = 0,
    workers: int = 2,
    sigma_scale: float = 1.0,
    epochs: int = EPOCHS,
    net1_spacing_s: float | None = None,
    log: Log | None = None,
    vehicle: definitions.Source = definitions.THESIS,
    mission: definitions.Source | None = None,
) -> NNModel:
    """The whole pipeline (module docstring) on the definition of `vehicle` / `mission` (names
    or files; DefinitionError for a bad one) -> the trained model."""
    t0 = time.perf_counter()
    trajs, nominal, figures = optimize_training_cases(
        work_dir, cases, seed, workers, sigma_scale, log, vehicle, mission
    )
    trained_on = figures.pop("definition_sha256")
    planet = figures.pop("planet")
    if len(trajs) < 2:
        raise RuntimeError(
            f"only {len(trajs)} training case(s) converged: " + "; ".join(figures["failures"])
        )
    spacing_s = NET1_SPACING_S if net1_spacing_s is None else net1_spacing_s
    sets = build_sets(trajs, seed, spacing_s, planet=planet)
    if log:
        log(
            f"training sets from {len(trajs)} cases: "
            + ", ".join(f"{k} {len(s.inputs)} pairs" for k, s in sets.items())
        )
    fit = np.polyfit(nominal.time_s, nominal.pitch_r_deg, 3)
    last = [0.0]

    def on_epoch(name: str, epoch: int, mse: float, val: float) -> None:
        now = time.perf_counter()
        if log and (epoch == 1 or now - last[0] > 2.0):
            last[0] = now
            log(f"{name} epoch {epoch}: train mse {mse:.3e}, validation mse {val:.3e} (scaled)")

    t_train = time.perf_counter()
    meta = figures | {
        "sigma_scale": sigma_scale,
        "epochs_cap": epochs,
        "pairs": {k: len(s.inputs) for k, s in sets.items()},
    }
    model = train_model(sets, len(trajs), fit, seed, meta, trained_on, epochs, on_epoch)
    model.meta["train_wall_time_s"] = time.perf_counter() - t_train
    model.meta["pipeline_wall_time_s"] = time.perf_counter() - t0
    if log:
        for name, n in model.nets.items():
            log(
                f"{name}: {n.info['epochs']} epochs ({n.info['stop_reason']}); RMS train "
                f"{_fmt(n.train_rms)}, validation {_fmt(n.validation_rms)} "
                f"({', '.join(n.output_names)})"
            )
    return model


def _fmt(v: tuple[float, ...]) -> str:
    return "/".join(f"{x:.4g}" for x in v)
