"""What drives the results: sensitivity of each outcome to each dispersed variable, and failure
attribution, from a campaign's own samples ("given data": no extra runs).

Sensitivity (per method and outcome):

* SALib's delta moment-independent measure (Borgonovo 2007; the given-data estimator of
  Plischke, Borgonovo & Smith 2013: `SALib.analyze.delta`, the `raw` bootstrap, i.e. the
  cases as drawn), with SALib's bias-reduced bootstrap confidence interval (half-width at
  `CONF_LEVEL`). delta is 0 when the outcome's distribution does not depend on the variable and
  at most 1; it sees any dependence, not just a trend;
* SALib's PAWN index (median KS distance over the conditioning slices; `SALib.analyze.pawn`,
  no interval);
* the Spearman rank correlation and its p-value (scipy.stats.spearmanr): sign and monotone
  trend.

Inputs: every dispersed path of the campaign (the names of its stored draws,
sim_core.uncertainty.dispersions; a campaign stored with the seven-variable names reads under
their paths) and four summaries of its atmosphere (`ATMOSPHERE_INPUTS`); those that vary.

Assumptions: the inputs are independent (true of the Table 5.1 draws, each from its own
uniform, but not of correlated dispersions, whose indices then share the effect; the
atmosphere descriptors are summaries of one random field per case, independent of
the other variables, and density levels 100,000 ft apart are nearly independent of each other
with a 25,000 ft correlation length); the cases are a random sample of the input distribution
(random sampling or LHS); with n cases the indices carry a sampling error of the order of the
interval shown, and below `MIN_CASES` cases none is given.

Outcomes: injected weight, loss against the paired optimum, apsis errors (runs that reached
orbit), and the out-of-box and failure indicators over the finished runs (`out_of_box`: 1 =
failed or outside the eq. 4.9 box; `failed`: 1 = failed, timed out or ended without reaching
orbit). A constant outcome has no sensitivity (noted).

Failure attribution (per method): the "bad" runs (failed, timed out, or outside the eq. 4.9
box; when every run is outside the box, those that reached no orbit) against the rest, per
variable: the two-sample Kolmogorov-Smirnov statistic and p-value (scipy.stats.ks_2samp), the
bad cases' mean percentile rank among all cases and their share in the 5% tails; and the worst
runs with their most extreme draws, their MCAP log and the `campaign rerun` command.
"""

import math
import warnings
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import sqlalchemy as sa
from pydantic import BaseModel, Field
from sqlalchemy.engine import Engine

from sim_core.uncertainty.parameters import REACHABLE
from worker.analysis.verdicts import RunRecord, load_runs
from worker.execution.prepare import load_definition
from worker.store.db import CaseRow
from worker.store.states import FAILED_RUN_STATUSES, FINISHED_RUN_STATUSES, RunStatus

ATMOSPHERE_INPUTS = (
    "density_deviation_at_100kft_pct",
    "density_deviation_at_200kft_pct",
    "density_deviation_at_300kft_pct",
    "wind_speed_at_100kft_fps",
)
OUTCOMES = (
    "injected_weight_lb",
    "loss_vs_optimum_lb",
    "perigee_error_nmi",
    "apogee_error_nmi",
    "out_of_box",
    "failed",
)
MIN_CASES = 30  # SALib delta: at least 3 classes of 10 cases (its minimum class size)
NUM_RESAMPLES = 50  # SALib delta bootstrap resamples (its default is 100; cost is linear)
CONF_LEVEL = 0.95
SALIB_SEED = 20_070_771  # SALib reseeds numpy's global generator with it: fixed, reproducible
TAIL_PCT = 5.0
WORST_CASES = 10
ASSUMPTIONS = [
    "inputs independent (Table 5.1 draws each from their own uniform; correlated dispersions "
    "share their effect; atmosphere descriptors summarize one random field per case, "
    "independent of the other variables)",
    "the cases are a random sample of the input distribution; indices from the campaign's own "
    "samples (given data), no extra runs",
    f"delta: SALib moment-independent, raw bootstrap ({NUM_RESAMPLES} resamples), "
    f"+- half-width of its {CONF_LEVEL:.0%} interval; PAWN: SALib median KS over 10 slices; "
    "Spearman: scipy rank correlation with its p-value",
    f"below {MIN_CASES} cases, or for a constant outcome, no index is given",
]


class VariableIndex(BaseModel):
    variable: str
    delta: float | None
    delta_conf: float | None = Field(description=f"half-width of SALib's {CONF_LEVEL:.0%} interval")
    pawn_median: float | None
    spearman_rho: float | None
    spearman_p_value: float | None


class OutcomeSensitivity(BaseModel):
    method: str
    outcome: str
    cases: int
    note: str
    indices: list[VariableIndex] = Field(description="by delta, largest first")


class VariableTail(BaseModel):
    variable: str
    ks_statistic: float
    ks_p_value: float
    bad_mean_percentile: float = Field(
        description="mean percentile rank [0-100] of the bad "
        "cases' draws among all cases (50: typical)"
    )
    bad_tail_share: float = Field(
        description=f"share of bad cases in the {TAIL_PCT:g}% tails "
        f"(expected {2 * TAIL_PCT / 100:g})"
    )


class WorstCase(BaseModel):
    case_index: int
    status: str
    reason: str
    extreme_draws: list[str] = Field(
        description="the three draws furthest from the median, with their percentile ranks"
    )
    trajectory_url: str | None = Field(description="its MCAP log (API route)")
    rerun_command: str


class MethodAttribution(BaseModel):
    method: str
    bad_runs: int
    finished_runs: int
    note: str
    variables: list[VariableTail] = Field(description="by KS statistic, largest first")
    worst_cases: list[WorstCase]


class SensitivityOut(BaseModel):
    campaign_id: int
    assumptions: list[str]
    inputs: list[str] = Field(description="the dispersed variables analyzed (units in names)")
    outcomes: list[OutcomeSensitivity]
    attribution: list[MethodAttribution]


@contextmanager
def _quiet_single_thread() -> Iterator[None]:
    """SALib prints notices as warnings and changes the global warning format; its KDEs call
    BLAS, whose threads only contend on a loaded machine."""
    from threadpoolctl import threadpool_limits

    fmt = warnings.formatwarning
    try:
        # record=True: SALib's own simplefilter("once") cannot bring its notices back out
        with warnings.catch_warnings(record=True), threadpool_limits(1):
            warnings.simplefilter("ignore")
            yield
    finally:
        warnings.formatwarning = fmt


def _input_name(key: str) -> str | None:
    """The input a stored draw key is (its canonical path; None: not an input)."""
    return key if key in ATMOSPHERE_INPUTS else REACHABLE.stored_name(key)


def load_draws(engine: Engine, campaign_id: int) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(case indices, input names, draws[case, input]) of a campaign, NaN where not stored:
    the dispersed paths in the order stored, then `ATMOSPHERE_INPUTS`."""
    with engine.connect() as conn:
        rows = conn.execute(
            sa.select(CaseRow.case_index, CaseRow.draws)
            .where(CaseRow.campaign_id == campaign_id)
            .order_by(CaseRow.case_index)
        ).all()
    named = [{_input_name(k): v for k, v in (r[1] or {}).items()} for r in rows]
    paths: dict[str, None] = {}
    for d in named:
        paths.update((k, None) for k in d if k is not None and k not in ATMOSPHERE_INPUTS)
    names = [*paths, *ATMOSPHERE_INPUTS]
    idx = np.array([r[0] for r in rows], dtype=int)
    x = np.array(
        [[np.nan if d.get(n) is None else d[n] for n in names] for d in named], dtype=float
    )
    return idx, names, x.reshape(len(rows), len(names))


def outcome_value(run: RunRecord, outcome: str) -> float | None:
    """One run's outcome (None: not available for this run)."""
    if run.status not in FINISHED_RUN_STATUSES:
        return None
    if outcome == "failed":
        return float(not run.reached_orbit)
    if outcome == "out_of_box":
        return float(not (run.status == RunStatus.DONE and run.in_target_box))
    if not run.reached_orbit:
        return None
    v = run.values.get(outcome)
    return None if v is None else float(v)


def indices(x: np.ndarray, y: np.ndarray, names: list[str]) -> tuple[list[VariableIndex], str]:
    """delta (with interval), PAWN and Spearman of y against each column of x, largest delta
    first; and a note naming the variables SALib gave no delta for (too few distinct values
    per class)."""
    from SALib.analyze import delta, pawn
    from scipy.stats import spearmanr  # here: scipy.stats costs ~0.6 s to import

    problem = {
        "num_vars": len(names),
        "names": names,
        "bounds": [[float(c.min()), float(c.max())] for c in x.T],
    }
    nan = {"delta_raw": [math.nan] * len(names), "delta_raw_conf": [math.nan] * len(names)}
    refused = ""
    with _quiet_single_thread():
        try:
            d = delta.analyze(
                problem,
                x,
                y,
                num_resamples=NUM_RESAMPLES,
                conf_level=CONF_LEVEL,
                seed=SALIB_SEED,
                method="delta",
            )
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            # e.g. a rare 0/1 outcome: a bootstrap resample holds no 1 and its KDE is singular
            d, refused = nan, f"SALib delta refused: {str(exc).splitlines()[0][:160]}"
        try:
            p = pawn.analyze(problem, x, y, S=10, seed=SALIB_SEED)
        except (ValueError, RuntimeError, np.linalg.LinAlgError):
            p = {"median": [math.nan] * len(names)}
        out = []
        for i, name in enumerate(names):
            rho, pv = spearmanr(x[:, i], y)
            out.append(
                VariableIndex(
                    variable=name,
                    delta=_num(d["delta_raw"][i]),
                    delta_conf=_num(d["delta_raw_conf"][i]),
                    pawn_median=_num(p["median"][i]),
                    spearman_rho=_num(rho),
                    spearman_p_value=_num(pv),
                )
            )
    missing = [v.variable for v in out if v.delta is None]
    note = refused or (f"SALib gave no delta for {', '.join(missing)}" if missing else "")
    return sorted(out, key=lambda v: math.inf if v.delta is None else -v.delta), note[:300]


def _num(v: object) -> float | None:
    f = float(v)  # type: ignore[arg-type]
    return f if math.isfinite(f) else None


def _varying(x: np.ndarray) -> list[int]:
    return [i for i in range(x.shape[1]) if np.all(np.isfinite(x[:, i])) and np.ptp(x[:, i]) > 0]


def outcome_sensitivity(
    runs: list[RunRecord],
    case_idx: np.ndarray,
    inputs: list[str],
    x: np.ndarray,
    methods: list[str],
) -> list[OutcomeSensitivity]:
    """Every (method, outcome) of the campaign."""
    row_of = {int(k): i for i, k in enumerate(case_idx)}
    out = []
    for m in methods:
        mine = [r for r in runs if r.method == m and r.case_index in row_of]
        for oc in OUTCOMES:
            if oc == "loss_vs_optimum_lb" and m == "optimize":
                continue
            pairs = [(row_of[r.case_index], outcome_value(r, oc)) for r in mine]
            rows = [i for i, v in pairs if v is not None]
            y = np.array([v for _, v in pairs if v is not None], dtype=float)
            xs = x[rows]
            cols = _varying(xs) if len(rows) else []
            note, idx = "", list[VariableIndex]()
            if len(rows) < MIN_CASES:
                note = f"{len(rows)} cases: too few (at least {MIN_CASES})"
            elif np.ptp(y) == 0:
                note = f"constant ({y[0]:g}): no sensitivity"
            elif not cols:
                note = "no dispersed variable"
            else:
                idx, note = indices(xs[:, cols], y, [inputs[c] for c in cols])
            out.append(
                OutcomeSensitivity(method=m, outcome=oc, cases=len(rows), note=note, indices=idx)
            )
    return out


def _bad(run: RunRecord) -> bool:
    return run.status in FAILED_RUN_STATUSES or (
        run.status == RunStatus.DONE and not run.in_target_box
    )


def _no_orbit(run: RunRecord) -> bool:
    return not run.reached_orbit


def _reason(run: RunRecord) -> str:
    if run.status != RunStatus.DONE:
        return f"{run.status}: {run.failure_reason or ''}".strip()
    pe, ae = run.values.get("perigee_error_nmi"), run.values.get("apogee_error_nmi")
    if pe is None or ae is None:
        return f"outside the box (ended by {run.end_reason})"
    return f"outside the box: perigee error {pe:.3f} nmi, apogee error {ae:.3f} nmi"


def _severity(run: RunRecord) -> float:
    if run.status != RunStatus.DONE:
        return math.inf
    return max(
        run.values.get("perigee_error_nmi") or math.inf,
        run.values.get("apogee_error_nmi") or math.inf,
    )


def attribution(
    runs: list[RunRecord],
    case_idx: np.ndarray,
    inputs: list[str],
    x: np.ndarray,
    methods: list[str],
    campaign_id: int,
) -> list[MethodAttribution]:
    """Per method: which variables sit in the tails of the bad runs, and the worst runs."""
    from scipy.stats import ks_2samp, rankdata

    row_of = {int(k): i for i, k in enumerate(case_idx)}
    cols = _varying(x) if len(x) else []
    pct = (
        np.column_stack([100.0 * (rankdata(x[:, c]) - 0.5) / len(x) for c in cols])
        if cols
        else None
    )
    out = []
    for m in methods:
        fin = [
            r
            for r in runs
            if r.method == m and r.status in FINISHED_RUN_STATUSES and r.case_index in row_of
        ]
        is_bad = _bad
        note = f"{sum(map(_bad, fin))} of {len(fin)} finished runs failed or ended outside the box"
        if fin and all(map(_bad, fin)) and not all(r.reached_orbit for r in fin):
            is_bad = _no_orbit  # every run misses the box: what keeps some from orbit?
            note += f"; compared: the {sum(map(_no_orbit, fin))} that reached no orbit"
        bad = [r for r in fin if is_bad(r)]
        good_rows = [row_of[r.case_index] for r in fin if not is_bad(r)]
        bad_rows = [row_of[r.case_index] for r in bad]
        tails: list[VariableTail] = []
        if bad and good_rows and pct is not None:
            for j, c in enumerate(cols):
                ks = ks_2samp(x[bad_rows, c], x[good_rows, c])
                p = pct[bad_rows, j]
                tails.append(
                    VariableTail(
                        variable=inputs[c],
                        ks_statistic=float(ks.statistic),
                        ks_p_value=float(ks.pvalue),
                        bad_mean_percentile=float(p.mean()),
                        bad_tail_share=float(np.mean((p < TAIL_PCT) | (p > 100 - TAIL_PCT))),
                    )
                )
            tails.sort(key=lambda t: -t.ks_statistic)
        elif bad:
            note += "; no good runs to compare with" if not good_rows else ""
        worst = []
        for r in sorted(bad, key=lambda r: (-_severity(r), r.case_index))[:WORST_CASES]:
            extreme: list[str] = []
            if pct is not None:
                p = pct[row_of[r.case_index]]
                order = np.argsort(-np.abs(p - 50.0))[:3]
                extreme = [f"{inputs[cols[j]]} at percentile {p[j]:.0f}" for j in order]
            worst.append(
                WorstCase(
                    case_index=r.case_index,
                    status=r.status,
                    reason=_reason(r),
                    extreme_draws=extreme,
                    trajectory_url=(
                        f"/api/v1/campaigns/{campaign_id}/cases/{r.case_index}/runs/"
                        f"{m}/trajectory.mcap"
                    )
                    if r.mcap_path
                    else None,
                    rerun_command=f"ascent campaign rerun {campaign_id} --case {r.case_index} "
                    f"--method {m}",
                )
            )
        out.append(
            MethodAttribution(
                method=m,
                bad_runs=len(bad),
                finished_runs=len(fin),
                note=note,
                variables=tails,
                worst_cases=worst,
            )
        )
    return out


def campaign_sensitivity(engine: Engine, campaign_id: int) -> SensitivityOut:
    """Sensitivity and failure attribution of a stored campaign (LookupError: unknown)."""
    methods = list(load_definition(engine, campaign_id).methods)
    runs = load_runs(engine, campaign_id)
    case_idx, inputs, x = load_draws(engine, campaign_id)
    cols = _varying(x) if len(x) else []
    return SensitivityOut(
        campaign_id=campaign_id,
        assumptions=ASSUMPTIONS,
        inputs=[inputs[c] for c in cols],
        outcomes=outcome_sensitivity(runs, case_idx, inputs, x, methods),
        attribution=attribution(runs, case_idx, inputs, x, methods, campaign_id),
    )
