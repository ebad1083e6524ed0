"""JSON-safe values for the API's responses and the CLI's `--json`: JSON has no NaN."""

import math
from typing import Any


def finite(value: Any) -> Any:
    """`value` with every non-finite float (NaN: undefined statistic) replaced by None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value
