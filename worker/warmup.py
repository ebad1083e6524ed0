"""Preloaded by the pool's fork server: imports and one short flight, so that the compiled time
loop is loaded once and every pool child (also each one rebuilt after a crash) starts warm."""

from worker import engine as _engine  # noqa: F401  (the task function and fault methods)
from worker.executors import die_with_parent, warm_up

die_with_parent()  # the fork server goes with the worker main process
warm_up()
