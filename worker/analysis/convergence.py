"""Convergence: each method's running mean weight, mean loss and success rate against the
number of cases (in case order, the order an extension adds them), with a bootstrap band.

At each of up to `POINTS` sample sizes n, the estimate over the first n cases and the 90%
percentile bootstrap interval of it (scipy.stats.bootstrap, `RESAMPLES` resamples, a fixed
seed): if the band is still wide at the campaign's size, more cases would change the answer.
Weight and loss are over the runs that reached orbit; the success rate is the share of
finished runs that are done (failed and timed-out runs are failures).
"""

import warnings

import numpy as np
from pydantic import BaseModel

from worker.analysis.verdicts import RunRecord
from worker.store.states import FINISHED_RUN_STATUSES, RunStatus

POINTS = 40
RESAMPLES = 400
BAND = 0.90
SEED = 1
QUANTITIES = ("injected_weight_mean_lb", "loss_vs_optimum_mean_lb", "success_rate")


class ConvergenceSeries(BaseModel):
    method: str
    quantity: str  # one of QUANTITIES (unit in the name; success_rate in [0, 1])
    cases: list[int]
    estimate: list[float]
    band_low: list[float]
    band_high: list[float]


def running(
    values: np.ndarray, cases_seen: np.ndarray, method: str, quantity: str
) -> ConvergenceSeries | None:
    """The estimate (mean) over the first values and its bootstrap band, at up to POINTS
    sample sizes; `cases_seen[i]`: the number of cases up to and including value i."""
    n = len(values)
    if n < 2:
        return None
    from scipy.stats import bootstrap  # here: scipy.stats costs ~0.6 s to import

    sizes = sorted({int(round(s)) for s in np.geomspace(2, n, min(POINTS, n - 1))})
    est, lo, hi = [], [], []
    rng = np.random.default_rng(SEED)
    for k in sizes:
        x = values[:k]
        est.append(float(x.mean()))
        if np.ptp(x) == 0:
            lo.append(float(x[0]))
            hi.append(float(x[0]))
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ci = bootstrap(
                (x,),
                np.mean,
                n_resamples=RESAMPLES,
                confidence_level=BAND,
                method="percentile",
                vectorized=True,
                rng=rng,
            ).confidence_interval
        lo.append(float(ci.low))
        hi.append(float(ci.high))
    return ConvergenceSeries(
        method=method,
        quantity=quantity,
        cases=[int(cases_seen[k - 1]) for k in sizes],
        estimate=est,
        band_low=lo,
        band_high=hi,
    )


def convergence(runs: list[RunRecord], methods: list[str]) -> list[ConvergenceSeries]:
    """Every method's series (QUANTITIES) over its finished runs in case order."""
    out = []
    for m in methods:
        fin = sorted(
            (r for r in runs if r.method == m and r.status in FINISHED_RUN_STATUSES),
            key=lambda r: r.case_index,
        )
        seen = np.arange(1, len(fin) + 1)
        orbit = [(i, r) for i, r in enumerate(fin) if r.reached_orbit]
        w = [
            (i, r.values["injected_weight_lb"])
            for i, r in orbit
            if r.values["injected_weight_lb"] is not None
        ]
        loss = [
            (i, r.values["loss_vs_optimum_lb"])
            for i, r in orbit
            if r.values["loss_vs_optimum_lb"] is not None
        ]
        for q, pairs in (("injected_weight_mean_lb", w), ("loss_vs_optimum_mean_lb", loss)):
            if m == "optimize" and q.startswith("loss"):
                continue
            s = running(
                np.array([v for _, v in pairs], dtype=float),
                np.array([seen[i] for i, _ in pairs]),
                m,
                q,
            )
            if s is not None:
                out.append(s)
        ok = np.array([float(r.status == RunStatus.DONE) for r in fin])
        s = running(ok, seen, m, "success_rate")
        if s is not None:
            out.append(s)
    return out
