"""The disk cache of what every process would recompute at start (sim_core.compiled.disk_cache): an
entry is read back instead of recomputed, a truncated or corrupt one is recomputed and rewritten,
and a second process gets the nominal optimum and the aero spline from it without solving or
fitting."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from sim_core.compiled import disk_cache
from sim_core.methods import optimize
from sim_core.models.aero import standin_tables


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("ASCENT_CACHE_DIR", str(tmp_path))
    return tmp_path


DAMAGE = {
    "truncated": lambda d: d[: len(d) // 2],
    "one bit flipped": lambda d: d[:-3] + bytes([d[-3] ^ 1]) + d[-2:],
    "digest only": lambda d: d[: disk_cache.DIGEST_BYTES],
    "empty": lambda d: b"",
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_an_entry_is_read_back_and_a_damaged_one_recomputed(cache_dir, damage):
    calls: list[int] = []

    def compute() -> bytes:
        calls.append(1)
        return b"the value %d" % len(calls)

    def get() -> bytes:
        return disk_cache.cached("t", ("a", 1.0), compute, lambda b: b, lambda b: b)

    assert get() == b"the value 1"
    assert get() == b"the value 1" and len(calls) == 1  # read, not recomputed
    path = disk_cache.entry_path("t", ("a", 1.0))
    assert path.parent == cache_dir / "results"
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left
    path.write_bytes(DAMAGE[damage](path.read_bytes()))
    assert disk_cache.read_entry(path) is None
    assert get() == b"the value 2"  # recomputed ...
    assert disk_cache.read_entry(path) == b"the value 2"  # ... and rewritten whole
    assert disk_cache.entry_path("t", ("a", 2.0)) != path


def test_an_unwritable_cache_only_costs_the_recomputation(cache_dir):
    (cache_dir / "results").write_text("a file where the directory should be")
    assert disk_cache.cached("t", (), lambda: 7, lambda v: b"%d" % v, int) == 7


def test_a_second_process_reads_the_nominal_optimum_and_aero_fit_without_solving():
    nom = optimize.nominal_optimum()  # solved or read here: its entry exists now
    assert disk_cache.read_entry(disk_cache.entry_path("nominal_optimum", ("standin", 10.0)))
    code = (
        "import json, sys, numpy as np\n"
        "import sim_core.models.aero as aero, sim_core.methods.optimize as o\n"
        "o._solve_nominal = aero._fit = None  # a solve or a fit here would raise\n"
        "n = o.nominal_optimum()\n"
        "c = aero.standin_tables().function()(np.array([[900.0], [3.0], [12.0]]))\n"
        "json.dump([n.controls.alpha_table_deg, n.controls.meco_velocity_fps, n.weight_lb,\n"
        "           n.z.tolist(), n.p.tolist(), n.dweight_dp.tolist(), n.bias_1s.tolist(),\n"
        "           np.asarray(c).ravel().tolist()], sys.stdout)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=os.environ, timeout=120
    )
    assert out.returncode == 0, out.stderr
    alpha, v_meco, weight, z, p, dw, bias, coefficients = json.loads(out.stdout)
    assert tuple(alpha) == nom.controls.alpha_table_deg
    assert v_meco == nom.controls.meco_velocity_fps and weight == nom.weight_lb
    for got, want in ((z, nom.z), (p, nom.p), (dw, nom.dweight_dp), (bias, nom.bias_1s)):
        assert np.array_equal(got, want)
    here = standin_tables().function()(np.array([[900.0], [3.0], [12.0]]))
    assert np.array_equal(coefficients, np.asarray(here).ravel())


def test_an_entry_is_keyed_by_numpys_simd_dispatch():
    """numpy's exp and log round differently per SIMD level: a process dispatching to another
    level (here: AVX2 disabled) reads and writes other entries than this one."""
    if not disk_cache.numpy_dispatch():
        pytest.skip("numpy dispatches to no SIMD level above its baseline here")
    probe = (
        "import sim_core; from sim_core.compiled import disk_cache as d; "
        "print(d.numpy_dispatch(), '|', d.entry_path('t', ()))"
    )
    env = os.environ | {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX2 FMA3 AVX512F AVX512_SKX"}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    dispatch, path = (s.strip() for s in out.stdout.split("|"))
    assert dispatch != disk_cache.numpy_dispatch()
    assert path != str(disk_cache.entry_path("t", ()))
