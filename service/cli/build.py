"""`ascent build`: build every compiled library the methods need (worker.build), once."""

import argparse
import sys
import time
from typing import Any

from service.cli.arg_types import positive_int
from service.cli.errors import UserError


def cmd_build(args: argparse.Namespace) -> int:
    """`ascent build`: build every compiled library the methods need (cached)."""
    from worker.build import build_all, progress_line

    t0 = time.perf_counter()
    out = build_all(
        lambda k, n, b: print(progress_line(k, n, b), file=sys.stderr, flush=True), args.jobs
    )
    failed = [b.name for b in out if b.status != "built"]
    if failed:
        raise UserError(f"could not build {', '.join(failed)} (is a C compiler installed?)")
    what = f"{len(out)} libraries built" if out else "compiled code up to date"
    print(f"ascent build: {what} in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def add_build_command(sub: Any) -> None:
    """Add `build` to the `ascent` parser."""
    b = sub.add_parser(
        "build",
        help="build every compiled library the methods need (once per install)",
        description="Generate and compile the C code of every method's CasADi functions into "
        "the cache (ASCENT_CACHE_DIR, default ~/.cache/ascent), one process per library. "
        "Nothing is done for what is already built.",
    )
    b.add_argument(
        "--jobs",
        type=positive_int,
        default=2,
        help="libraries built in parallel (default: %(default)s)",
    )
    b.set_defaults(func=cmd_build)
