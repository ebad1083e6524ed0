"""The binomial statistics of verdicts (worker.analysis.verdicts' docstring gives the method):
one-sided Clopper-Pearson bounds, the verdict they decide, the cases still needed to decide it,
and the order-statistic rank of a tolerance value (Wilks)."""

import math
from typing import Literal

MAX_TOTAL_CASES = 10**8  # search cap of `more_cases_to_decide`
VerdictName = Literal["met", "not met", "undecided"]


def clopper_pearson(passes: int, n: int, confidence: float) -> tuple[float, float]:
    """One-sided Clopper-Pearson (lower, upper) bounds of the success probability, each at
    `confidence`, from `passes` successes in `n` trials (exact binomial)."""
    from scipy.stats import beta  # here: scipy.stats costs ~0.6 s to import

    if n <= 0:
        return 0.0, 1.0
    k = passes
    lower = 0.0 if k == 0 else float(beta.ppf(1.0 - confidence, k, n - k + 1))
    upper = 1.0 if k == n else float(beta.ppf(confidence, k + 1, n - k))
    return lower, upper


def decide(passes: int, n: int, probability: float, confidence: float) -> VerdictName:
    lower, upper = clopper_pearson(passes, n, confidence)
    if n and lower >= probability:
        return "met"
    if n and upper < probability:
        return "not met"
    return "undecided"


def zero_failure_cases(probability: float, confidence: float) -> int:
    """Cases without a failure that show `probability` at `confidence`: ln(1-C) / ln(p)."""
    return math.ceil(math.log(1.0 - confidence) / math.log(probability) - 1e-9)


def _decided_at(total: float, q_fail: float, p: float, conf: float) -> bool:
    from scipy.stats import beta

    k = total * (1.0 - q_fail)  # passes at the observed rate (real-valued: beta accepts it)
    lower = 0.0 if k <= 0 else float(beta.ppf(1.0 - conf, k, total - k + 1.0))
    upper = 1.0 if k >= total else float(beta.ppf(conf, k + 1.0, total - k))
    return lower >= p or upper < p


def more_cases_to_decide(
    passes: int, failures: int, probability: float, confidence: float
) -> int | None:
    """Further cases after which the verdict is decided if the failure rate stays as observed
    (0 if decided now; None if it never is: observed rate equal to the requirement)."""
    n = passes + failures
    if decide(passes, n, probability, confidence) != "undecided":
        return 0
    if failures == 0:
        return max(0, zero_failure_cases(probability, confidence) - n)
    q = failures / n
    if abs((1.0 - q) - probability) < 1e-12:
        return None
    hi = max(n, 1)
    while not _decided_at(hi, q, probability, confidence):
        hi *= 2
        if hi > MAX_TOTAL_CASES:
            return None
    lo = hi // 2 if hi > n else n  # undecided at lo (or lo == n), decided at hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if _decided_at(mid, q, probability, confidence) else (mid, hi)
    return hi - n


def tolerance_rank(n: int, probability: float, confidence: float) -> int | None:
    """r such that the r-th smallest of n values bounds the `probability` quantile from above
    with `confidence` (the r-th largest, from below); None when n is too small."""
    if n < 1:
        return None
    from scipy.stats import binom

    r = int(binom.ppf(confidence, n, probability)) + 1
    return r if r <= n else None
