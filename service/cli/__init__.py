"""The `ascent` command line: fly one case, run campaigns, serve the API (`ascent serve`).

One module per command (`fly`, `build`, `nn`, `serve`); the campaign commands by job:
`campaign_parser` (their arguments), `campaign_commands` and `verdict_commands` (what they
do), `tables` (the text they print), `store` (the database they work on). Errors in what the
user gave (a bad case file, an unreadable aero table, an out-of-range option) end with one
line on stderr naming the field and exit code 2, never a traceback (`errors.UserError`).
"""

import argparse
import sys
from collections.abc import Sequence

from service.cli.build import add_build_command
from service.cli.errors import UserError
from service.cli.fly import add_fly_command


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The `ascent` parser; `only` ('fly' or 'build'): that command alone, so that a quick
    command does not import the campaign and service modules (and scipy.stats)."""
    parser = argparse.ArgumentParser(
        prog="ascent",
        description="Monte Carlo ascent guidance analysis for a TSTO upper stage "
        "(staging to MECO, 50 x 100 nmi target).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    if only == "build":
        add_build_command(sub)
        return parser
    add_fly_command(sub)
    if only == "fly":
        return parser
    from service.cli.campaign_parser import add_campaign_commands
    from service.cli.nn import add_nn_commands
    from service.cli.serve import add_serve_command

    add_campaign_commands(sub)
    add_serve_command(sub)
    add_nn_commands(sub)
    add_build_command(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `ascent` command."""
    argv = list(sys.argv[1:] if argv is None else argv)
    first = argv[0] if argv else None
    args = build_parser(first if first in ("fly", "build") else None).parse_args(argv)
    try:
        return int(args.func(args))
    except UserError as exc:
        print(f"ascent: error: {exc}", file=sys.stderr)
        return 2
