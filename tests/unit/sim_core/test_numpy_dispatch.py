"""Importing the package caps numpy's SIMD dispatch at x86-64-v3 (sim_core's docstring): a
process that imports worker (as a pool's and a cluster's do) and then numpy runs numpy's AVX2
code even on a CPU with AVX-512, whose exp gives other last bits."""

import subprocess
import sys

PROBE = (
    "import worker, numpy as np; "
    "f = np._core._multiarray_umath.__cpu_features__; "
    "print(any(f.get(k, False) for k in ('X86_V4', 'AVX512_SKX', 'AVX512_ICL')))"
)


def test_a_process_that_imports_the_package_first_runs_numpys_avx2_code():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
