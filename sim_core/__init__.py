"""sim_core: the 3-DOF physics and guidance of the TSTO upper-stage ascent (no web, no DB).

numpy picks its SIMD code at import from the CPU it runs on, and its exp, log and power give
different last bits on x86-64 CPUs with AVX-512 than without: the US76 tables and the
dispersed atmospheres, and so every flight, would then differ by machine. Importing sim_core
first caps numpy's dispatch at x86-64-v3 (AVX2) for this process and the processes it starts
(`NPY_DISABLE_CPU_FEATURES`, read by numpy at import; a value already set is kept), so that a
case flies the same bits on every x86-64-v3 machine, a pool's or a cluster's. A process that
imported numpy before sim_core keeps its own dispatch: import sim_core (or worker, service)
first, or set the variable in the environment of the cluster's workers.
"""

import os

os.environ.setdefault(
    "NPY_DISABLE_CPU_FEATURES",
    # numpy >= 2.4 names the AVX-512 level X86_V4; earlier releases name each feature
    "X86_V4 AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL "
    "AVX512_ICL AVX512_SPR",
)

from importlib.metadata import PackageNotFoundError, version  # noqa: E402

try:
    __version__ = version("ascent")  # the one source: pyproject.toml's `version`
except PackageNotFoundError:  # the sources imported without the package installed
    __version__ = "0+unknown"
