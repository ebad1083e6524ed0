"""What the `campaign` commands and `ascent worker` do (their arguments: campaign_parser).

`campaign run` creates a campaign and runs it in this process, `resume` runs what is left of
one, `rerun` re-flies one stored case alone, `export-case` writes a case file, `report` the
HTML report, `compare` two campaigns' tables, `list` the stored campaigns; `ascent worker`
processes the queued runs of any campaign until stopped.
"""

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from service.cli import running, store
from service.cli.errors import UserError
from service.cli.tables import compare_table, list_table


def read_requirements(path: str) -> list[Any]:
    """A JSON list of requirements (worker.requirements) from a file; one-line errors."""
    from worker.requirements import Requirement

    try:
        raw = json.loads(Path(path).read_text())
    except OSError as exc:
        raise UserError(f"--requirements {path}: cannot read ({exc.strerror})") from None
    except json.JSONDecodeError as exc:
        raise UserError(f"--requirements {path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    try:
        return TypeAdapter(list[Requirement]).validate_python(raw)
    except ValidationError as exc:
        e = exc.errors()[0]
        field = ".".join(str(x) for x in e["loc"])
        raise UserError(f"--requirements {path}: field {field}: {e['msg']}") from None


def cmd_campaign_run(args: argparse.Namespace) -> int:
    """Create a campaign and run it in this process."""
    from worker.campaign import definition_error, make_definition
    from worker.prepare import create_campaign

    methods = args.methods.split(",") if args.methods else None
    reqs = read_requirements(args.requirements) if args.requirements else None
    settings = store.settings(args)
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
        raise UserError(f"campaign definition: {definition_error(exc)}") from None
    max_cases = running.max_cases(args, d.cases) if args.until_decided else 0
    engine = store.engine(settings)
    cid = create_campaign(engine, d)
    print(
        f"ascent: campaign {cid}: {d.kind}, {len(d.methods)} method(s) x cases, seed "
        f"{d.seed}, data in {settings.data_dir}",
        file=sys.stderr,
    )
    if not args.until_decided:
        return running.run_and_report(engine, settings, cid, args.workers)
    running.run_adaptive(engine, settings, cid, args.workers, max_cases)
    running.final_report(engine, cid)
    return 0


def cmd_campaign_resume(args: argparse.Namespace) -> int:
    from worker import queue

    settings, engine = store.open_store(args)
    store.campaign_or_error(engine, args.id)
    queue.requeue_campaign(engine, args.id)
    return running.run_and_report(engine, settings, args.id, args.workers)


def cmd_campaign_rerun(args: argparse.Namespace) -> int:
    """Re-fly one stored case alone (nothing is stored) and print its summary."""
    from worker.methods import RunFailed, run_method
    from worker.prepare import load_definition

    _, engine = store.open_store(args)
    store.campaign_or_error(engine, args.id)
    d = load_definition(engine, args.id)
    case = store.case_or_error(engine, args.id, args.case)
    methods = [args.method] if args.method else d.methods
    for m in methods:
        if m not in d.methods:
            raise UserError(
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


def cmd_campaign_export_case(args: argparse.Namespace) -> int:
    _, engine = store.open_store(args)
    store.campaign_or_error(engine, args.id)
    case = store.case_or_error(engine, args.id, args.case)
    try:
        Path(args.out).write_text(case.model_dump_json(indent=1) + "\n")
    except OSError as exc:
        raise UserError(f"--out {args.out}: cannot write ({exc.strerror})") from None
    print(f"case {args.case} of campaign {args.id}: {args.out}", file=sys.stderr)
    return 0


def cmd_campaign_report(args: argparse.Namespace) -> int:
    """`ascent campaign report ID --out DIR`: the HTML report with the thesis' plots."""
    from service.report import build_report

    settings, engine = store.open_store(args)
    store.campaign_or_error(engine, args.id)
    index = build_report(engine, args.id, Path(settings.data_dir), Path(args.out))
    print(f"report: {index}")
    return 0


def cmd_campaign_compare(args: argparse.Namespace) -> int:
    """`ascent campaign compare ID1 ID2`: both tables and the paired differences."""
    _, engine = store.open_store(args)
    for cid in (args.first, args.second):
        store.campaign_or_error(engine, cid)
    print(compare_table(engine, args.first, args.second))
    return 0


def cmd_campaign_list(args: argparse.Namespace) -> int:
    """`ascent campaign list`: every stored campaign, with its runs done (worker.listing)."""
    from worker.listing import list_campaigns

    _, engine = store.open_store(args)
    print(list_table(list_campaigns(engine)[1]))
    return 0


def cmd_worker(args: argparse.Namespace) -> int:
    settings, engine = store.open_store(args)
    st = running.run_worker(engine, settings, args.workers, None, once=args.once, progress=None)
    print(
        f"ascent worker: {st.done} done, {st.failed} failed, {st.refused} stale results "
        f"refused, {st.pool_breaks} pool rebuilds, {st.timeouts} timeouts",
        file=sys.stderr,
    )
    return 0
