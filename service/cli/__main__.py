"""`python -m service.cli`: the `ascent` command (as the worker child of `ascent serve` runs it)."""

import sys

from service.cli import main

sys.exit(main())
