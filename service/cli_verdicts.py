"""`ascent campaign verdict` and `ascent campaign extend`, and `--until-decided` of `run`.

The statistics are worker.verdicts / worker.sensitivity; this module only prints them.
"""

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from service.cli_types import positive_int


def _user_error(msg: str) -> Exception:
    from service.errors import UserError

    return UserError(msg)


def read_requirements(path: str) -> list[Any]:
    """A JSON list of requirements (worker.requirements) from a file; one-line errors."""
    from worker.requirements import Requirement

    try:
        raw = json.loads(Path(path).read_text())
    except OSError as exc:
        raise _user_error(f"--requirements {path}: cannot read ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise _user_error(
            f"--requirements {path}: not JSON ({exc.msg}, line {exc.lineno})"
        ) from None
    try:
        return TypeAdapter(list[Requirement]).validate_python(raw)
    except ValidationError as exc:
        e = exc.errors()[0]
        field = ".".join(str(x) for x in e["loc"])
        raise _user_error(f"--requirements {path}: field {field}: {e['msg']}") from None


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


def _nan_free(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _nan_free(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_nan_free(v) for v in obj]
    return obj


def cmd_campaign_verdict(args: argparse.Namespace) -> int:
    """`ascent campaign verdict ID [--json] [--drivers]`."""
    from service.cli_campaign import _campaign_or_error, _engine, _settings
    from worker.verdicts import campaign_verdicts

    engine = _engine(_settings(args))
    _campaign_or_error(engine, args.id)
    out = campaign_verdicts(engine, args.id)
    sens = None
    if args.drivers:
        from worker.sensitivity import campaign_sensitivity

        sens = campaign_sensitivity(engine, args.id)
    if args.json:
        doc = out.model_dump(mode="json")
        if sens is not None:
            doc["sensitivity"] = sens.model_dump(mode="json")
        print(json.dumps(_nan_free(doc), indent=1))
        return 0
    print(verdict_table(out))
    if sens is not None:
        print()
        print(drivers_text(sens))
    return 0


def run_adaptive(engine: Any, settings: Any, cid: int, workers: int | None, max_cases: int) -> None:
    """Run, extend and run again until every verdict is decided or max_cases is reached."""
    from service.cli_campaign import Progress, _run_worker
    from worker.adaptive import run_until_decided
    from worker.prepare import ExtendRefused

    def run_pending() -> None:
        progress = Progress(engine, cid)
        _run_worker(engine, settings, workers, cid, once=True, progress=progress)
        progress(force=True)

    def log(msg: str) -> None:
        print(f"ascent: {msg}", file=sys.stderr)

    try:
        run_until_decided(engine, cid, max_cases, run_pending, log, settings.max_cases)
    except ExtendRefused as exc:
        raise _user_error(f"--until-decided: {exc}") from None


def cmd_campaign_extend(args: argparse.Namespace) -> int:
    """`ascent campaign extend ID --cases N [--until-decided --max-cases M]`."""
    from service.cli_campaign import _campaign_or_error, _engine, _run_and_report, _settings
    from worker.prepare import ExtendRefused, extend_campaign

    settings = _settings(args)
    engine = _engine(settings)
    row = _campaign_or_error(engine, args.id)
    if args.until_decided:
        _max_cases(args, row.n_cases + args.cases)
    try:
        total = extend_campaign(engine, args.id, args.cases, settings.max_cases)
    except ExtendRefused as exc:
        raise _user_error(f"--{exc.field}: {exc}") from None
    print(f"ascent: campaign {args.id}: extended to {total} cases", file=sys.stderr)
    if args.no_run:
        return 0
    if not args.until_decided:
        return _run_and_report(engine, settings, args.id, args.workers)
    run_adaptive(engine, settings, args.id, args.workers, _max_cases(args, total))
    final_report(engine, args.id)
    return 0


def final_report(engine: Any, cid: int) -> None:
    """The campaign's status, per-method table and verdicts (after --until-decided)."""
    from service.cli_campaign import _campaign_or_error, campaign_table

    print(f"campaign {cid}: {_campaign_or_error(engine, cid).status}")
    print(campaign_table(engine, cid))
    print()
    print(verdict_table(_verdicts(engine, cid)))


def _verdicts(engine: Any, cid: int) -> Any:
    from worker.verdicts import campaign_verdicts

    return campaign_verdicts(engine, cid)


def _max_cases(args: argparse.Namespace, n: int) -> int:
    if args.max_cases is None:
        raise _user_error("--until-decided needs --max-cases M")
    if args.max_cases < n:
        raise _user_error(f"--max-cases {args.max_cases}: below the campaign's {n} cases")
    return int(args.max_cases)


def adaptive_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--until-decided",
        action="store_true",
        help="extend in batches until every verdict is decided (or --max-cases)",
    )
    p.add_argument(
        "--max-cases", type=positive_int, metavar="M", help="with --until-decided: stop at M cases"
    )


def add_verdict_commands(csub: Any, store_options: Any, executor_option: Any) -> None:
    """Add `campaign verdict` and `campaign extend` to the campaign subparsers."""
    ver = csub.add_parser(
        "verdict",
        help="each requirement per method: bound and verdict",
        description="Per requirement and method: passes, failures, the "
        "Clopper-Pearson bound, met / not met / undecided and the cases "
        "that would decide it; order-statistic tolerance values.",
    )
    ver.add_argument("id", type=int)
    ver.add_argument("--json", action="store_true", help="one JSON document")
    ver.add_argument(
        "--drivers",
        action="store_true",
        help="also the sensitivity (SALib) and failure attribution",
    )
    store_options(ver)
    ver.set_defaults(func=cmd_campaign_verdict)

    ext = csub.add_parser(
        "extend",
        help="add cases n..n+N-1 to a campaign and run them",
        description="Add cases to a stored campaign (the same draws as a "
        "campaign created that large) and run them here. Refused for "
        "surveys and Latin hypercube sampling.",
    )
    ext.add_argument("id", type=int)
    ext.add_argument("--cases", type=positive_int, required=True, metavar="N")
    ext.add_argument("--workers", type=positive_int, help="pool processes (default: CPUs)")
    ext.add_argument(
        "--no-run",
        action="store_true",
        help="only queue the new runs (a running `ascent worker` flies them)",
    )
    adaptive_options(ext)
    executor_option(ext)
    store_options(ext)
    ext.set_defaults(func=cmd_campaign_extend)
