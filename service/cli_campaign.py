"""`ascent campaign ...` and `ascent worker`: create, run, resume and inspect campaigns.

`add_campaign_commands(subparsers)` adds the `campaign` and `worker` commands to the `ascent`
parser; each sets `func`. User errors (a bad definition, an unknown campaign) end with one line
on stderr and exit code 2.
"""

import argparse
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from service.cli_types import positive_int

PRESET_NAMES = ("thesis", "stress")  # worker.campaign.PRESETS (not imported for a quick --help)


def _user_error(msg: str) -> Exception:
    from service.errors import UserError

    return UserError(msg)


def _settings(args: argparse.Namespace) -> Any:
    from worker.settings import Settings, settings_error

    try:
        return Settings.from_env(
            database_url=getattr(args, "db", None),
            data_dir=getattr(args, "data_dir", None),
            executor=getattr(args, "executor", None),
        )
    except ValidationError as exc:
        raise _user_error(f"settings: {settings_error(exc)}") from None


def _engine(settings: Any) -> Any:
    import sqlalchemy as sa

    from worker.db import make_engine, upgrade_schema

    try:
        upgrade_schema(settings.url)
    except sa.exc.SQLAlchemyError as exc:
        raise _user_error(
            f"database {settings.url}: {exc.__class__.__name__}: {str(exc).splitlines()[0]}"
        ) from None
    return make_engine(settings.url)


def _campaign_or_error(engine: Any, campaign_id: int) -> Any:
    import sqlalchemy as sa

    from worker.db import Campaign

    with engine.begin() as conn:
        row = conn.execute(sa.select(Campaign).where(Campaign.id == campaign_id)).first()
    if row is None:
        raise _user_error(f"no campaign {campaign_id}")
    return row


# --- progress and the final table --------------------------------------------------------------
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
        from worker.progress import eta_s, finished, method_counts

        counts = method_counts(self.engine, self.cid)
        fins = {m: finished(c) for m, c in counts.items()}
        if self.start_done is None:
            self.start_done = dict(fins)
        elapsed = now - self.t0
        for m, c in counts.items():
            total = sum(c.values())
            fin = fins[m]
            t = eta_s(total - fin, fin - self.start_done.get(m, 0), elapsed)
            eta = "?" if t is None else f"{t:.0f} s"
            print(
                f"{m:>10s}: {fin}/{total} finished ({c.get('done', 0)} done, "
                f"{c.get('failed', 0) + c.get('timeout', 0)} failed), "
                f"{c.get('running', 0)} running, ETA {eta}",
                file=sys.stderr,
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
    ("to pc", "domain_guard_handovers", "5d"),
)


def _cell(value: object, fmt: str) -> str:
    width = int(fmt.split(".")[0].rstrip("df"))
    if isinstance(value, float) and math.isnan(value):
        return f"{'-':>{width}s}"
    return f"{value:{fmt}}"


def campaign_table(engine: Any, campaign_id: int) -> str:
    """Per method (worker.stats): done/failed, success and in-box %, injected weight, paired
    gap to the optimum, wall time, next to the thesis' figures."""
    from worker.stats import THESIS_FIGURES, method_stats

    head = (
        f"{'method':>10s} "
        + " ".join(f"{h:>{int(f.split('.')[0].rstrip('df'))}s}" for h, _, f in TABLE_COLUMNS)
        + "  thesis"
    )
    lines = [head, "-" * len(head)]
    for st in method_stats(engine, campaign_id):
        d = st.as_dict()
        cells = " ".join(_cell(d[k], f) for _, k, f in TABLE_COLUMNS)
        lines.append(f"{st.method:>10s} {cells}  {THESIS_FIGURES.get(st.method, '')}")
    lines.append(
        "W: injected weight [lb] of done runs; gap opt / dV loss: mean paired "
        "shortfall against optimize on the same case [lb] / [ft/s]; s/run: wall time "
        "per run; to pc: runs the NN's domain guard handed to the "
        "predictor-corrector"
    )
    return "\n".join(lines)


def compare_table(engine: Any, first_id: int, second_id: int) -> str:
    """Two campaigns' tables side by side, with paired differences where cases match."""
    import sqlalchemy as sa

    from worker.db import Run

    parts = [
        f"campaign {first_id}",
        campaign_table(engine, first_id),
        "",
        f"campaign {second_id}",
        campaign_table(engine, second_id),
        "",
    ]
    with engine.begin() as conn:
        rows = conn.execute(
            sa.select(Run.campaign_id, Run.method, Run.case_index, Run.injected_weight_lb).where(
                Run.campaign_id.in_((first_id, second_id)), Run.status == "done"
            )
        ).all()
    w: dict[tuple[int, str, int], float] = {
        (r.campaign_id, r.method, r.case_index): r.injected_weight_lb for r in rows
    }
    parts.append(
        f"paired differences (campaign {second_id} - campaign {first_id}, same method "
        "and case index):"
    )
    for m in sorted({k[1] for k in w}):
        d = [
            w[(second_id, m, k)] - w[(first_id, m, k)]
            for (c, mm, k) in w
            if c == first_id and mm == m and (second_id, m, k) in w
        ]
        if d:
            mean = sum(d) / len(d)
            print_line = (
                f"{m:>10s}: {len(d)} paired cases, injected weight difference mean "
                f"{mean:+.1f} lb, min {min(d):+.1f}, max {max(d):+.1f}"
            )
            parts.append(print_line)
    return "\n".join(parts)


# --- commands ----------------------------------------------------------------------------------
def _run_worker(
    engine: Any,
    settings: Any,
    workers: int | None,
    campaign_id: int | None,
    once: bool,
    progress: Progress | None,
) -> Any:
    from worker.executors import ExecutorUnavailable
    from worker.loop import Worker

    w = Worker(
        engine,
        settings.data_dir,
        workers=settings.workers if workers is None else workers,
        lease_s=settings.lease_s,
        poll_s=settings.poll_s,
        executor=settings.executor,
    )

    def _stop(signum: int, _frame: Any) -> None:
        print(
            f"ascent: signal {signum}: stopping (in-flight runs go back to the queue)",
            file=sys.stderr,
        )
        w.stop()

    old = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return w.run(campaign_id, once=once, on_progress=progress)
    except ExecutorUnavailable as exc:
        raise _user_error(f"--executor: {exc}") from None
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def cmd_campaign_run(args: argparse.Namespace) -> int:
    """Create a campaign and run it in this process."""
    from service import cli_verdicts
    from worker.campaign import definition_error, make_definition
    from worker.prepare import create_campaign

    methods = args.methods.split(",") if args.methods else None
    reqs = cli_verdicts.read_requirements(args.requirements) if args.requirements else None
    settings = _settings(args)
    try:
        d = make_definition(
            args.preset,
            max_cases=settings.max_cases,
            cases=args.cases,
            seed=args.seed,
            methods=methods,
            kind=args.kind,
            name=args.name,
            requirements=reqs,
        )
    except ValidationError as exc:
        raise _user_error(f"campaign definition: {definition_error(exc)}") from None
    max_cases = cli_verdicts._max_cases(args, d.cases) if args.until_decided else 0
    engine = _engine(settings)
    cid = create_campaign(engine, d)
    print(
        f"ascent: campaign {cid}: {d.kind}, {len(d.methods)} method(s) x cases, seed "
        f"{d.seed}, data in {settings.data_dir}",
        file=sys.stderr,
    )
    if not args.until_decided:
        return _run_and_report(engine, settings, cid, args.workers)
    cli_verdicts.run_adaptive(engine, settings, cid, args.workers, max_cases)
    cli_verdicts.final_report(engine, cid)
    return 0


def _run_and_report(engine: Any, settings: Any, cid: int, workers: int | None) -> int:
    progress = Progress(engine, cid)
    _run_worker(engine, settings, workers, cid, once=True, progress=progress)
    progress(force=True)
    print(f"campaign {cid}: {_campaign_or_error(engine, cid).status}")
    print(campaign_table(engine, cid))
    return 0


def cmd_campaign_resume(args: argparse.Namespace) -> int:
    from worker import queue

    settings = _settings(args)
    engine = _engine(settings)
    _campaign_or_error(engine, args.id)
    queue.requeue_campaign(engine, args.id)
    return _run_and_report(engine, settings, args.id, args.workers)


def cmd_campaign_rerun(args: argparse.Namespace) -> int:
    """Re-fly one stored case alone (nothing is stored) and print its summary."""
    from worker.methods import RunFailed, run_method
    from worker.prepare import load_definition

    settings = _settings(args)
    engine = _engine(settings)
    _campaign_or_error(engine, args.id)
    d = load_definition(engine, args.id)
    case = _case_or_error(engine, args.id, args.case)
    methods = [args.method] if args.method else d.methods
    for m in methods:
        if m not in d.methods:
            raise _user_error(
                f"--method {m}: not a method of campaign {args.id} ({', '.join(d.methods)})"
            )
    status = 0
    for m in methods:
        try:
            r = run_method(m, case, d.settings)
        except RunFailed as exc:
            print(f"method {m}: failed: {exc.reason}")
            status = 1
            continue
        s = r.summary
        print(
            f"method {m}: {s.end_reason} at t = {s.meco_time_s:.2f} s, injected "
            f"{s.injected_weight_lb:.1f} lb, perigee {s.perigee_altitude_nmi:.3f} nmi, "
            f"apogee {s.apogee_altitude_nmi:.3f} nmi, altitude {s.altitude_gd_ft:.0f} ft, "
            f"flight path {s.flight_path_i_deg:.3f} deg, "
            f"{'inside' if s.in_target_box else 'OUTSIDE'} the box "
            f"({r.wall_time_s:.2f} s wall)"
        )
    return status


def _case_or_error(engine: Any, cid: int, index: int) -> Any:
    import sqlalchemy as sa

    from worker.prepare import load_case

    try:
        return load_case(engine, cid, index)
    except sa.exc.NoResultFound:
        raise _user_error(f"--case {index}: campaign {cid} has no case {index}") from None


def cmd_campaign_export_case(args: argparse.Namespace) -> int:
    settings = _settings(args)
    engine = _engine(settings)
    _campaign_or_error(engine, args.id)
    case = _case_or_error(engine, args.id, args.case)
    try:
        Path(args.out).write_text(case.model_dump_json(indent=1) + "\n")
    except OSError as exc:
        raise _user_error(f"--out {args.out}: cannot write ({exc.strerror})") from None
    print(f"case {args.case} of campaign {args.id}: {args.out}", file=sys.stderr)
    return 0


def cmd_campaign_report(args: argparse.Namespace) -> int:
    """`ascent campaign report ID --out DIR`: the HTML report with the thesis' plots."""
    from service.report import build_report

    settings = _settings(args)
    engine = _engine(settings)
    _campaign_or_error(engine, args.id)
    index = build_report(engine, args.id, Path(settings.data_dir), Path(args.out))
    print(f"report: {index}")
    return 0


def cmd_campaign_compare(args: argparse.Namespace) -> int:
    """`ascent campaign compare ID1 ID2`: both tables and the paired differences."""
    settings = _settings(args)
    engine = _engine(settings)
    for cid in (args.first, args.second):
        _campaign_or_error(engine, cid)
    print(compare_table(engine, args.first, args.second))
    return 0


def cmd_campaign_list(args: argparse.Namespace) -> int:
    import sqlalchemy as sa

    from worker.db import Campaign

    settings = _settings(args)
    engine = _engine(settings)
    with engine.begin() as conn:
        rows = conn.execute(sa.select(Campaign).order_by(Campaign.id)).all()
    print(
        f"{'id':>5s} {'status':>9s} {'kind':>10s} {'cases':>6s} {'seed':>8s}  "
        f"{'methods':20s} {'created (UTC)':19s}  name"
    )
    from worker.progress import method_counts

    for r in rows:
        counts = method_counts(engine, r.id)
        done = sum(c.get("done", 0) for c in counts.values())
        total = sum(sum(c.values()) for c in counts.values())
        print(
            f"{r.id:5d} {r.status:>9s} {r.kind:>10s} {r.n_cases:6d} {r.seed:8d}  "
            f"{','.join(r.definition.get('methods', [])):20s} "
            f"{r.created_at:%Y-%m-%d %H:%M:%S}  {r.name} ({done}/{total} runs done)"
        )
    return 0


def cmd_worker(args: argparse.Namespace) -> int:
    settings = _settings(args)
    engine = _engine(settings)
    st = _run_worker(engine, settings, args.workers, None, once=args.once, progress=None)
    print(
        f"ascent worker: {st.done} done, {st.failed} failed, {st.refused} stale results "
        f"refused, {st.pool_breaks} pool rebuilds, {st.timeouts} timeouts",
        file=sys.stderr,
    )
    return 0


def _executor_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--executor",
        metavar="local|dask://HOST:PORT",
        help="where runs execute: the local process pool (default: ASCENT_EXECUTOR "
        "or local) or a dask.distributed scheduler",
    )


def _store_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--db",
        metavar="URL",
        help="database URL (default: ASCENT_DATABASE_URL or sqlite:///<data dir>/ascent.db)",
    )
    p.add_argument(
        "--data-dir", metavar="DIR", help="data directory (default: ASCENT_DATA_DIR or ./data)"
    )


def add_campaign_commands(subparsers: Any) -> None:
    """Add `campaign {run,resume,rerun,export-case,report,compare,verdict,extend,list}` and
    `worker` to `subparsers`."""
    from service import cli_verdicts

    camp = subparsers.add_parser("campaign", help="create, run and inspect Monte Carlo campaigns")
    csub = camp.add_subparsers(dest="campaign_command", required=True, metavar="SUBCOMMAND")

    run = csub.add_parser(
        "run",
        help="create a campaign and run it here",
        description="Create a campaign (cases x methods) and run it in this process; "
        "progress on stderr, a per-method table at the end.",
    )
    run.add_argument(
        "--preset",
        choices=PRESET_NAMES,
        help="thesis: 500 cases; optimize, pc, pc-optimal, openloop, nn, "
        "nn-thesis, peg-delayed. stress: 256 cases at 4 sigma (the 128 corners of "
        "the Table 5.1 variables, then random draws inside them), dispersed "
        "atmosphere; optimize, pc, pc-optimal, nn",
    )
    run.add_argument("--cases", type=int, help="number of dispersed cases")
    run.add_argument("--seed", type=int, help="random seed (the draws depend on it and the index)")
    run.add_argument("--methods", metavar="M1,M2", help="comma-separated methods")
    run.add_argument("--kind", choices=("dispersion", "survey"), help="default: dispersion")
    run.add_argument("--name", help="a name for the campaign")
    run.add_argument("--workers", type=positive_int, help="pool processes (default: CPUs)")
    run.add_argument(
        "--requirements",
        metavar="FILE.json",
        help="a JSON list of requirements (default: the thesis')",
    )
    cli_verdicts.adaptive_options(run)
    _executor_option(run)
    _store_options(run)
    run.set_defaults(func=cmd_campaign_run)

    res = csub.add_parser("resume", help="run what is left of a stored campaign")
    res.add_argument("id", type=int)
    res.add_argument("--workers", type=positive_int)
    _executor_option(res)
    _store_options(res)
    res.set_defaults(func=cmd_campaign_resume)

    rer = csub.add_parser("rerun", help="re-fly one stored case alone and print its summary")
    rer.add_argument("id", type=int)
    rer.add_argument("--case", type=int, required=True, metavar="K")
    rer.add_argument("--method", metavar="M", help="one method (default: the campaign's)")
    _store_options(rer)
    rer.set_defaults(func=cmd_campaign_rerun)

    exp = csub.add_parser("export-case", help="write a stored case as a case file (ascent fly)")
    exp.add_argument("id", type=int)
    exp.add_argument("--case", type=int, required=True, metavar="K")
    exp.add_argument("--out", required=True, metavar="FILE.json")
    _store_options(exp)
    exp.set_defaults(func=cmd_campaign_export_case)

    rep = csub.add_parser("report", help="write the HTML report (thesis chapter 5 plots)")
    rep.add_argument("id", type=int)
    rep.add_argument("--out", required=True, metavar="DIR")
    _store_options(rep)
    rep.set_defaults(func=cmd_campaign_report)

    cmp_ = csub.add_parser("compare", help="two campaigns side by side, paired differences")
    cmp_.add_argument("first", type=int, metavar="ID1")
    cmp_.add_argument("second", type=int, metavar="ID2")
    _store_options(cmp_)
    cmp_.set_defaults(func=cmd_campaign_compare)

    cli_verdicts.add_verdict_commands(csub, _store_options, _executor_option)

    lst = csub.add_parser("list", help="list the stored campaigns")
    _store_options(lst)
    lst.set_defaults(func=cmd_campaign_list)

    wrk = subparsers.add_parser(
        "worker",
        help="process queued runs of any campaign",
        description="Long-running worker: claims queued runs of any "
        "campaign until interrupted (SIGINT/SIGTERM).",
    )
    wrk.add_argument("--workers", type=positive_int, help="pool processes (default: CPUs)")
    wrk.add_argument("--once", action="store_true", help="exit when no run is queued or running")
    _executor_option(wrk)
    _store_options(wrk)
    wrk.set_defaults(func=cmd_worker)
