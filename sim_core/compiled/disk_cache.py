"""What every process would otherwise recompute at start, computed once and kept on disk.

`cached(name, parts, compute, encode, decode)` returns `decode(bytes)` of the entry for `name`
and `parts` under `<ASCENT_CACHE_DIR>/results/` (beside the compiled code), or computes,
stores and returns the value. The entry's key is a content hash of what determines it: every
source and data file of `sim_core`, the CasADi (with its IPOPT) and NumPy versions, NumPy's
SIMD dispatch (its exp and log round differently per level: sim_core's docstring), the
machine, and the caller's `parts` (an aero table's digest, a step). An entry is written
atomically (a temporary file, fsync, rename: concurrent writers each leave a whole file) and
carries the SHA-256 of its payload: a truncated or corrupt entry is ignored and recomputed.
Used for the nominal optimum (`sim_core.methods.optimize.nominal_optimum`, seconds of IPOPT) and the
aero spline fit (`sim_core.models.aero`, ~1 s of CasADi per process).
"""

import contextlib
import hashlib
import importlib
import os
import platform
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import TypeVar

import casadi as ca
import numpy as np

from sim_core.compiled import codegen

T = TypeVar("T")
DIGEST_BYTES = 32  # the SHA-256 of the payload, at the head of each entry


def numpy_dispatch() -> str:
    """The SIMD levels numpy dispatches to in this process (e.g. 'X86_V3')."""
    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")
    except ImportError:  # numpy < 2
        umath = importlib.import_module("numpy.core._multiarray_umath")
    return " ".join(k for k in umath.__cpu_dispatch__ if umath.__cpu_features__.get(k))


@cache
def source_digest() -> str:
    """Hash of the sim_core sources and data files (codegen's), the library versions and
    numpy's dispatch."""
    versions = (
        f"casadi {ca.CasadiMeta.version()} numpy {np.__version__} [{numpy_dispatch()}] "
        f"{platform.machine()}"
    )
    return hashlib.sha256((codegen.sources_digest() + versions).encode()).hexdigest()


def entry_path(name: str, parts: tuple[object, ...]) -> Path:
    """Where the entry for `name` and `parts` lives."""
    key = hashlib.sha256(repr((source_digest(), name, parts)).encode()).hexdigest()[:20]
    return codegen.cache_dir() / "results" / f"{name}_{key}.bin"


def read_entry(path: Path) -> bytes | None:
    """The payload of an entry, or None if it is missing, truncated or corrupt."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    payload = data[DIGEST_BYTES:]
    return payload if hashlib.sha256(payload).digest() == data[:DIGEST_BYTES] else None


def write_entry(path: Path, payload: bytes) -> None:
    """Write an entry atomically (a reader sees the old file, none, or the whole new one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(hashlib.sha256(payload).digest() + payload)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp made it private: the cache may be shared
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def cached(
    name: str,
    parts: tuple[object, ...],
    compute: Callable[[], T],
    encode: Callable[[T], bytes],
    decode: Callable[[bytes], T],
) -> T:
    """The stored value for (`name`, `parts`), else `compute()` stored (best effort: an
    unwritable cache directory only costs the recomputation next time)."""
    path = entry_path(name, parts)
    payload = read_entry(path)
    if payload is not None:
        return decode(payload)
    value = compute()
    with contextlib.suppress(OSError):
        write_entry(path, encode(value))
    return value
