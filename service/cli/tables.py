"""The text the campaign commands print: progress lines, the per-method table
(worker.analysis.stats)
next to the thesis' figures, two campaigns compared, the list of campaigns, and the verdict
and drivers tables (worker.analysis.verdicts, worker.analysis.sensitivity)."""

import math
import sys
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from worker.store.listing import ListedCampaign


class Progress:
    """One line per method on stderr (at most every `every_s`), with an ETA."""

    def __init__(self, engine: Any, campaign_id: int, every_s: float = 2.0) -> None:
        self.engine, self.cid, self.every_s = engine, campaign_id, every_s
        self.t0 = time.monotonic()
        self.last = 0.0
        self.start_done: dict[str, int] | None = None

    def __call__(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last < self.every_s:
            return
        self.last = now
        from worker.store.progress import eta_s, finished, method_counts

        counts = method_counts(self.engine, self.cid)
        fins = {m: finished(c) for m, c in counts.items()}
        if self.start_done is None:
            self.start_done = dict(fins)
        elapsed = now - self.t0
        for m, c in counts.items():
            fin = fins[m]
            t = eta_s(sum(c.values()) - fin, fin - self.start_done.get(m, 0), elapsed)
            print(progress_line(m, c, t), file=sys.stderr)


def progress_line(method: str, counts: Mapping[str, int], eta_s: float | None) -> str:
    """A method's progress: runs finished of all, done, failed, running, the ETA."""
    from worker.store.progress import finished

    c = dict(counts)
    eta = "?" if eta_s is None else f"{eta_s:.0f} s"
    return (
        f"{method:>10s}: {finished(c)}/{sum(c.values())} finished ({c.get('done', 0)} done, "
        f"{c.get('failed', 0) + c.get('timeout', 0)} failed), {c.get('running', 0)} running, "
        f"ETA {eta}"
    )


TABLE_COLUMNS = (  # (header, MethodStats field, format)
    ("done", "done", "5d"),
    ("failed", "failed", "6d"),
    ("timeout", "timeout", "7d"),
    ("success%", "success_pct", "8.1f"),
    ("in-box%", "in_box_pct", "7.1f"),
    ("W mean", "injected_weight_mean_lb", "9.1f"),
    ("W std", "injected_weight_std_lb", "7.1f"),
    ("W min", "injected_weight_min_lb", "9.1f"),
    ("W max", "injected_weight_max_lb", "9.1f"),
    ("gap opt", "paired_gap_mean_lb", "8.1f"),
    ("dV loss", "paired_dv_loss_mean_fps", "7.1f"),
    ("s/run", "wall_time_mean_s", "7.3f"),
    ("handed", "domain_guard_handovers", "6d"),
)


def _cell(value: object, fmt: str) -> str:
    width = int(fmt.split(".")[0].rstrip("df"))
    if isinstance(value, float) and math.isnan(value):
        return f"{'-':>{width}s}"
    return f"{value:{fmt}}"


def campaign_table(engine: Any, campaign_id: int) -> str:
    """Per method (worker.analysis.stats): done/failed, success and in-box %, injected weight,
    paired
    gap to the optimum, wall time, next to the thesis' figures (a campaign on the thesis
    definition)."""
    from worker.analysis.stats import method_stats, thesis_figures
    from worker.execution.prepare import load_definition

    figures = thesis_figures(load_definition(engine, campaign_id).definition_sha256)

    head = (
        f"{'method':>10s} "
        + " ".join(f"{h:>{int(f.split('.')[0].rstrip('df'))}s}" for h, _, f in TABLE_COLUMNS)
        + "  thesis"
    )
    lines = [head, "-" * len(head)]
    for st in method_stats(engine, campaign_id):
        d = st.as_dict()
        cells = " ".join(_cell(d[k], f) for _, k, f in TABLE_COLUMNS)
        lines.append(f"{st.method:>10s} {cells}  {figures.get(st.method, '')}")
    lines.append(
        "W: injected weight [lb] of done runs; gap opt / dV loss: mean paired "
        "shortfall against optimize on the same case [lb] / [ft/s]; s/run: wall time "
        "per run; handed: runs the NN's domain guard handed over to pc-optimal or the "
        "predictor-corrector"
    )
    return "\n".join(lines)


def compare_table(engine: Any, first_id: int, second_id: int) -> str:
    """Two campaigns' tables side by side, with paired differences where cases match."""
    from worker.analysis.stats import paired_differences

    parts = [
        f"campaign {first_id}",
        campaign_table(engine, first_id),
        "",
        f"campaign {second_id}",
        campaign_table(engine, second_id),
        "",
        f"paired differences (campaign {second_id} - campaign {first_id}, same method "
        "and case index):",
    ]
    for m, d in paired_differences(engine, first_id, second_id).items():
        parts.append(
            f"{m:>10s}: {len(d)} paired cases, injected weight difference mean "
            f"{sum(d) / len(d):+.1f} lb, min {min(d):+.1f}, max {max(d):+.1f}"
        )
    return "\n".join(parts)


def list_table(campaigns: "list[ListedCampaign]") -> str:
    """One line per campaign (worker.store.listing): id, status, kind, cases, seed, methods,
    creation time, name and how many of its runs are done."""
    lines = [
        f"{'id':>5s} {'status':>9s} {'kind':>10s} {'cases':>6s} {'seed':>8s}  "
        f"{'methods':20s} {'created (UTC)':19s}  name"
    ]
    for c in campaigns:
        r = c.row
        lines.append(
            f"{r.id:5d} {r.status:>9s} {r.kind:>10s} {r.n_cases:6d} {r.seed:8d}  "
            f"{','.join(r.definition.get('methods', [])):20s} "
            f"{r.created_at:%Y-%m-%d %H:%M:%S}  {r.name} ({c.runs('done')}/{c.runs()} runs done)"
        )
    return "\n".join(lines)


def _pct(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{100 * x:.{digits}f}%"


def _decide_text(v: Any) -> str:
    if v.verdict != "undecided":
        return ""
    if v.more_cases_to_decide is None:
        return "never at this rate"
    return f"+{v.more_cases_to_decide} cases"


def verdict_table(out: Any) -> str:
    """The verdict table and the tolerance values as text."""
    state = "complete" if out.complete else "runs still queued or running"
    lines = [f"campaign {out.campaign_id}: {out.n_cases} cases ({state})"]
    head = (
        f"{'requirement':50s} {'method':>10s} {'pass':>5s} {'fail':>5s} {'n/r':>4s} "
        f"{'estimate':>9s} {'bound':>14s} {'verdict':>9s}  would decide"
    )
    lines += [head, "-" * len(head)]
    for v in out.verdicts:
        req = f"{v.requirement} [p {_pct(v.required_probability)}]"
        bound = f"{_pct(v.lower_bound, 3)} @{v.confidence:.0%}"
        lines.append(
            f"{req[:50]:50s} {v.method:>10s} {v.passes:5d} {v.failures:5d} "
            f"{v.not_run:4d} {_pct(v.success_estimate, 2):>9s} {bound:>14s} "
            f"{v.verdict:>9s}  {_decide_text(v)}"
        )
    lines.append(
        "bound: one-sided Clopper-Pearson lower bound of the pass probability at the "
        "confidence shown; met: bound >= p; not met: upper bound < p; would decide: "
        "further cases if the failure rate stays as observed; n/r: not run"
    )
    lines += [f"note: {n}" for n in out.method_notes]
    lines += ["", "tolerance values (order statistics; at least p of cases, 90% confidence):"]
    by: dict[tuple[str, str], list[Any]] = {}
    for t in out.tolerance_values:
        by.setdefault((t.method, t.column), []).append(t)
    for (m, col), ts in by.items():
        low = col == "injected_weight_lb"
        cells = []
        for t in ts:
            val = t.lower_value if low else t.upper_value
            if t.order_rank is None:
                cells.append(f"p {_pct(t.probability)}: needs {t.min_cases} cases")
            else:
                cells.append(
                    f"p {_pct(t.probability)}: {'>=' if low else '<='} "
                    f"{'(failed runs)' if val is None else f'{val:,.4g}'}"
                )
        lines.append(f"{m:>10s} {col:20s} " + "; ".join(cells))
    return "\n".join(lines)


def drivers_text(s: Any, top: int = 3) -> str:
    """The top drivers per method and outcome (SALib delta) and the failure attribution."""
    lines = ["drivers (SALib delta +- 95% half-width; Spearman rho):"]
    for o in s.outcomes:
        if not o.indices:
            lines.append(f"{o.method:>10s} {o.outcome:20s} {o.note}")
            continue
        cells = [
            f"{i.variable} {i.delta:.2f}+-{i.delta_conf or 0:.2f} (rho {i.spearman_rho or 0:+.2f})"
            for i in o.indices[:top]
            if i.delta is not None
        ]
        if not cells:  # no delta: the strongest rank correlations, and why
            by_rho = sorted(o.indices, key=lambda i: -abs(i.spearman_rho or 0))[:top]
            cells = [f"{i.variable} rho {i.spearman_rho or 0:+.2f}" for i in by_rho] + [o.note]
        lines.append(f"{o.method:>10s} {o.outcome:20s} " + "; ".join(cells))
    lines.append("failure attribution (failed or outside the box vs the rest; KS statistic):")
    for a in s.attribution:
        tails = "; ".join(
            f"{t.variable} KS {t.ks_statistic:.2f} (p {t.ks_p_value:.2g}), "
            f"mean percentile {t.bad_mean_percentile:.0f}"
            for t in a.variables[:top]
        )
        lines.append(f"{a.method:>10s} {a.note}" + (f": {tails}" if tails else ""))
        for w in a.worst_cases[:3]:
            lines.append(
                f"{'':>12s}case {w.case_index}: {w.reason}; "
                f"{', '.join(w.extreme_draws)}; {w.rerun_command}"
            )
    lines += [f"assumption: {a}" for a in s.assumptions]
    return "\n".join(lines)
