"""Per-method statistics of a campaign (thesis chapter 5's figures), from the runs table.

One function serves the CLI table, the HTML report and the service's /stats: success and
inside-box shares, injected-weight statistics, the paired gap to the case's optimum (same case
index, method `optimize`; of the methods registered `paired`) in weight and in equivalent
delta-v (Isp g0 ln(W_opt / W)), apsides errors from the middle of the eq. 4.9 ranges, wall
time per run, and how many runs the NN's domain guard handed over (to pc-optimal or pc: the
run's details, done or failed, carry `sim_core.sim.results.HANDOVER_KEY`), so a user sees how
often the NN really flew.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np
import sqlalchemy as sa
from sqlalchemy.engine import Engine

from sim_core.models import constants as C
from sim_core.sim.results import HANDOVER_KEY
from worker.definitions import is_thesis, judging
from worker.execution.methods import OPTIMUM, paired
from worker.store.db import Campaign, Run
from worker.store.states import PENDING_RUN_STATUSES, RunStatus

_NN_THESIS = (
    "98.2% reasonable orbit; 30 lb (6.6 ft/s) below optimum; perigee +-0.40, apogee +-0.25 nmi"
)
THESIS_FIGURES = {  # thesis chapter 5 (500 dispersed cases), for side-by-side tables
    "optimize": "458/500 first try (42 by hand); mean within 25 lb of nominal",
    "pc": "500/500 orbit, 99.6% in box; 1,040 lb (232.8 ft/s) below optimum",
    "nn": _NN_THESIS,
    "nn-thesis": _NN_THESIS,
}


@dataclass(frozen=True)
class MethodStats:
    """One method's figures over a campaign (units in names; NaN where undefined)."""

    method: str
    runs: int
    done: int
    failed: int
    timeout: int
    pending: int
    success_pct: float
    in_box_pct: float
    injected_weight_mean_lb: float
    injected_weight_std_lb: float
    injected_weight_min_lb: float
    injected_weight_max_lb: float
    propellant_fraction_mean: float
    paired_cases: int
    paired_gap_mean_lb: float
    paired_gap_max_lb: float
    paired_dv_loss_mean_fps: float
    perigee_error_max_nmi: float
    apogee_error_max_nmi: float
    wall_time_mean_s: float
    domain_guard_handovers: int

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def _f(x: float) -> float:
    return float(x) if math.isfinite(x) else float("nan")


def method_stats(engine: Engine, campaign_id: int) -> list[MethodStats]:
    """The figures of every method of a campaign, in method-name order."""
    cols = (
        Run.method,
        Run.case_index,
        Run.status,
        Run.injected_weight_lb,
        Run.in_target_box,
        Run.propellant_fraction,
        Run.perigee_altitude_nmi,
        Run.apogee_altitude_nmi,
        Run.wall_time_s,
        Run.details[HANDOVER_KEY].as_float().label("handover_s"),
    )
    with engine.connect() as conn:
        raw = conn.execute(
            sa.select(Campaign.definition).where(Campaign.id == campaign_id)
        ).scalar_one_or_none()
        rows = conn.execute(sa.select(*cols).where(Run.campaign_id == campaign_id)).all()
    ref = judging(raw or {})
    by_method: dict[str, list[sa.Row]] = {}
    for r in rows:
        by_method.setdefault(r.method, []).append(r)
    optimum = {
        r.case_index: r.injected_weight_lb
        for r in by_method.get(OPTIMUM, [])
        if r.status == RunStatus.DONE and r.injected_weight_lb is not None
    }
    out = []
    for method in sorted(by_method):
        rs = by_method[method]
        done = [r for r in rs if r.status == RunStatus.DONE]
        w = np.array([r.injected_weight_lb for r in done], dtype=float)
        pairs = [
            (optimum[r.case_index], r.injected_weight_lb)
            for r in done
            if r.case_index in optimum and paired(method)
        ]
        gap = np.array([o - m for o, m in pairs])
        dv = np.array([ref.isp_s * C.G0_FPS2 * math.log(o / m) for o, m in pairs if o > 0 < m])
        per = np.array(
            [
                abs(r.perigee_altitude_nmi - ref.perigee_mid_nmi)
                for r in done
                if r.perigee_altitude_nmi is not None
            ]
        )
        apo = np.array(
            [
                abs(r.apogee_altitude_nmi - ref.apogee_mid_nmi)
                for r in done
                if r.apogee_altitude_nmi is not None
            ]
        )
        walls = np.array([r.wall_time_s for r in done if r.wall_time_s is not None])
        n = len(rs)

        def stat(a: np.ndarray, fn: str) -> float:
            return _f(getattr(np, fn)(a)) if a.size else float("nan")

        out.append(
            MethodStats(
                method=method,
                runs=n,
                done=len(done),
                failed=sum(r.status == RunStatus.FAILED for r in rs),
                timeout=sum(r.status == RunStatus.TIMEOUT for r in rs),
                pending=sum(r.status in PENDING_RUN_STATUSES for r in rs),
                success_pct=100.0 * len(done) / n if n else float("nan"),
                in_box_pct=100.0 * sum(bool(r.in_target_box) for r in done) / n
                if n
                else float("nan"),
                injected_weight_mean_lb=stat(w, "mean"),
                injected_weight_std_lb=stat(w, "std"),
                injected_weight_min_lb=stat(w, "min"),
                injected_weight_max_lb=stat(w, "max"),
                propellant_fraction_mean=stat(
                    np.array(
                        [r.propellant_fraction for r in done if r.propellant_fraction is not None]
                    ),
                    "mean",
                ),
                paired_cases=len(pairs),
                paired_gap_mean_lb=stat(gap, "mean"),
                paired_gap_max_lb=stat(gap, "max"),
                paired_dv_loss_mean_fps=stat(dv, "mean"),
                perigee_error_max_nmi=stat(per, "max"),
                apogee_error_max_nmi=stat(apo, "max"),
                wall_time_mean_s=stat(walls, "mean"),
                domain_guard_handovers=sum(r.handover_s is not None for r in rs),
            )
        )
    return out


def paired_differences(engine: Engine, first_id: int, second_id: int) -> dict[str, list[float]]:
    """{method: injected weight [lb] of campaign `second_id` minus `first_id`'s, one value per
    case index both flew to done}, in method-name order (methods with no pair left out)."""
    with engine.connect() as conn:
        rows = conn.execute(
            sa.select(Run.campaign_id, Run.method, Run.case_index, Run.injected_weight_lb).where(
                Run.campaign_id.in_((first_id, second_id)), Run.status == RunStatus.DONE
            )
        ).all()
    w = {(r.campaign_id, r.method, r.case_index): r.injected_weight_lb for r in rows}
    out = {}
    for m in sorted({k[1] for k in w}):
        d = [
            w[(second_id, m, k)] - w[(first_id, m, k)]
            for (c, mm, k) in w
            if c == first_id and mm == m and (second_id, m, k) in w
        ]
        if d:
            out[m] = d
    return out


def thesis_figures(digest: str) -> dict[str, str]:
    """The thesis' chapter 5 figures per method to show beside a campaign's: only for one
    that flies the thesis definition (another is no comparison)."""
    return dict(THESIS_FIGURES) if is_thesis(digest) else {}
