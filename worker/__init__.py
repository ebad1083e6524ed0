"""worker: case execution, trajectory logs, process pool and Dask executors."""

import sim_core  # noqa: F401  (first: it caps numpy's SIMD dispatch, see its docstring)
