"""`ascent build`: build every compiled library the methods need (worker.execution.build), once."""

import argparse
import sys
import time
from typing import Any

from service.cli.arg_types import positive_int
from service.cli.errors import UserError

NO_COMPILER_FIX = (
    "install a C compiler (e.g. `apt-get install gcc`, `dnf install gcc`, "
    "`xcode-select --install`) or set CC to one, then run `ascent build` again"
)


def no_compiler_message(reason: str) -> str:
    """What `ascent build` says when it can compile nothing (`codegen.no_compiler_reason`)."""
    from sim_core.compiled import codegen

    if reason.startswith(codegen.NO_COMPILE_ENV):
        fix = f"unset {codegen.NO_COMPILE_ENV}, then run `ascent build` again"
    else:
        fix = NO_COMPILER_FIX
    return (
        f"ascent build: nothing can be compiled: {reason}.\n"
        "  The methods will run on CasADi's virtual machine, about 20x slower.\n"
        f"  To compile: {fix}."
    )


def cmd_build(args: argparse.Namespace) -> int:
    """`ascent build`: build every compiled library the methods need (cached). Without a
    compiler it builds nothing and says so: the methods still run (exit 0), slower."""
    from sim_core.compiled import codegen
    from worker.execution.build import Built, build_all, progress_line

    reason = codegen.no_compiler_reason()
    if reason:
        print(no_compiler_message(reason), file=sys.stderr)
        return 0
    t0 = time.perf_counter()

    def progress(k: int, n: int, b: Built) -> None:
        print(progress_line(k, n, b), file=sys.stderr, flush=True)

    out = build_all(progress, args.jobs)
    if args.constant_aero:
        out += build_all(progress, args.jobs, ("constant-aero", "constant-aero-pc"))
    failed = [b.name for b in out if b.status != "built"]
    if failed:
        raise UserError(
            f"could not build {', '.join(failed)} with {codegen.compiler()} (does it compile C? "
            "set CC to a working compiler); those functions run on CasADi's virtual machine"
        )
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
        "Nothing is done for what is already built. Without a C compiler ($CC, else cc or gcc "
        "on PATH) or with ASCENT_NO_COMPILE=1 it builds nothing and says so (exit 0): the "
        "methods then run on CasADi's virtual machine, about 20x slower.",
    )
    b.add_argument(
        "--jobs",
        type=positive_int,
        default=2,
        help="libraries built in parallel (default: %(default)s)",
    )
    b.add_argument(
        "--constant-aero",
        action="store_true",
        help="also build every method's code for constant-aero vehicles (one structure for all "
        "of them; otherwise built by the first flight of one that needs it)",
    )
    b.set_defaults(func=cmd_build)
