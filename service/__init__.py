"""service: the user's side: CLI, REST API, dashboard, exports."""

import sim_core  # noqa: F401  (first: it caps numpy's SIMD dispatch, see its docstring)
