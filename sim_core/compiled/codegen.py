"""Compile CasADi functions to C with the machine's compiler, cached on disk.

`compiled_function(name, build, key)` is the fast path: the library's file name is a hash of
what determines its code (`code_identity`: sim_core's sources and data files, the CasADi
version, the compiler's identity and flags; plus `key`, e.g. an aero digest), so a process
whose library is present loads it with `casadi.external` without building any graph or
generating any C. `build()` (the CasADi functions to put in the library) is called only to
build it. The library lives under the cache directory (ASCENT_CACHE_DIR, default
~/.cache/ascent); a file that does not load (corrupt, truncated) is rebuilt.

Without a C compiler ($CC, else `cc` or `gcc` on PATH; `no_compiler_reason` says why there is
none) or with ASCENT_NO_COMPILE=1 it returns build()'s function itself, which CasADi's
virtual machine runs ~10-50x slower. Concurrent processes are safe:
one builds a library (a lock file beside it) to a private temporary name and renames; the
others wait and load it.
`worker.execution.build.build_all` builds every library ahead of use (`ascent build`).
"""

import fcntl
import hashlib
import os
import shutil
import signal
import struct
import subprocess
import tempfile
import threading
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

import casadi as ca

CFLAGS = ("-O3", "-fPIC", "-shared", "-march=x86-64-v2")
BIG_SOURCE_BYTES = 1_000_000  # larger sources (NLP Hessians) build at -O1: minutes -> seconds
_SIM_CORE = Path(__file__).resolve().parent.parent
# set by worker.execution.build: compile only this library, leave the others to the virtual machine
ONLY_ENV = "ASCENT_BUILD_ONLY"


def cache_dir() -> Path:
    """Where compiled libraries live."""
    return Path(os.environ.get("ASCENT_CACHE_DIR", Path.home() / ".cache" / "ascent"))


NO_COMPILE_ENV = "ASCENT_NO_COMPILE"  # "1": compile nothing (every function on the VM)
COMPILERS = ("cc", "gcc")  # looked for on PATH, in this order, when $CC is not set


def compiler() -> str | None:
    """The C compiler to use ($CC if it names an executable, else the first of COMPILERS on
    PATH), or None when compilation is off or there is none (`no_compiler_reason`)."""
    if os.environ.get(NO_COMPILE_ENV) == "1":
        return None
    cc = os.environ.get("CC")
    if cc:
        return cc if shutil.which(cc) else None
    return next((path for c in COMPILERS if (path := shutil.which(c))), None)


def no_compiler_reason() -> str:
    """Why `compiler()` is None, in one line ('' when there is a compiler)."""
    if os.environ.get(NO_COMPILE_ENV) == "1":
        return f"{NO_COMPILE_ENV}=1 is set"
    if compiler() is not None:
        return ""
    cc = os.environ.get("CC")
    if cc:
        return f"no working C compiler found: CC={cc} is not an executable"
    names = " nor ".join(COMPILERS)
    return f"no working C compiler found: CC is not set and neither {names} is on PATH"


@cache
def compiler_identity(cc: str) -> str:
    """The compiler's path and `--version` text ('' parts if it does not answer)."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        version = out.stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    return f"{shutil.which(cc) or cc}\n{version}"


@cache
def sources_digest() -> str:
    """SHA-256 of sim_core's Python sources and data files (names and contents), but the
    neural-network model files (`nn_*.json`: weights, never compiled, with their own content
    hash), so that a retrained model keeps the compiled code and the cached results."""
    h = hashlib.sha256()
    for p in sorted(_SIM_CORE.rglob("*")):
        if p.suffix == ".json" and p.name.startswith("nn_"):
            continue
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc", ".so"):
            h.update(p.relative_to(_SIM_CORE).as_posix().encode() + b"\0")
            h.update(p.read_bytes())
    return h.hexdigest()


def code_identity(compiler_id: str, flags: Sequence[str] = CFLAGS) -> str:
    """Everything that determines a library's code, but its own name and key: sim_core's
    sources and data, the CasADi version, the compiler identity and the flags."""
    return "\n".join((sources_digest(), ca.CasadiMeta.version(), compiler_id, " ".join(flags)))


def library_key(
    name: str, key: str = "", compiler_id: str | None = None, flags: Sequence[str] = CFLAGS
) -> str:
    """The cache key of library `name` (20 hex digits)."""
    if compiler_id is None:
        cc = compiler()
        compiler_id = compiler_identity(cc) if cc else ""
    text = "\n".join((code_identity(compiler_id, flags), name, key))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def library_path(name: str, key: str = "") -> Path:
    """Where library `name` (with `key`) is cached."""
    return cache_dir() / f"{name}_{library_key(name, key)}.so"


_LOADED: dict[str, ca.Function] = {}
# what became of each library this process asked for: cached, built, skipped or failed
STATUS: dict[str, str] = {}
# the libraries skipped here (ONLY_ENV naming another, "" in a probe): name -> path ->
# (functions, symbol), every key of that name (e.g. both target forms of an NLP), for
# `build_skipped` to compile without constructing the graphs again
SKIPPED: dict[str, dict[Path, tuple[list[ca.Function], str]]] = {}
# C generation one thread at a time (CasADi's code generator is not known to be thread
# safe); the compilers it starts run in parallel
_GENERATING = threading.Lock()


def _load(symbol: str, lib: Path) -> ca.Function | None:
    """The function `symbol` of a cached library, or None if absent or unloadable (a
    corrupt file is removed so that it is rebuilt)."""
    tag = f"{lib}:{symbol}"
    if tag in _LOADED:
        return _LOADED[tag]
    if not lib.exists():
        return None
    try:
        if not _whole_elf(lib):  # dlopen of a truncated file crashes (SIGBUS), not raises
            raise RuntimeError(f"{lib}: not a whole shared object")
        f = ca.external(symbol, str(lib))
    except (OSError, RuntimeError):
        lib.unlink(missing_ok=True)
        return None
    _LOADED[tag] = f
    return f


def _whole_elf(lib: Path) -> bool:
    """True if lib is a 64-bit ELF file whose headers and loaded segments lie inside it."""
    data = lib.read_bytes()
    if len(data) < 64 or data[:4] != b"\x7fELF" or data[4] != 2:
        return False
    order = "<" if data[5] == 1 else ">"
    phoff, shoff = struct.unpack_from(order + "QQ", data, 0x20)
    phentsize, phnum, shentsize, shnum = struct.unpack_from(order + "HHHH", data, 0x36)
    if phoff + phentsize * phnum > len(data) or shoff + shentsize * shnum > len(data):
        return False
    for i in range(phnum):
        offset, _, _, filesz = struct.unpack_from(order + "QQQQ", data, phoff + i * phentsize + 8)
        if offset + filesz > len(data):
            return False
    return True


def _skip(name: str) -> bool:
    """True when a build process for another library is running (worker.execution.build)."""
    only = os.environ.get(ONLY_ENV)
    return only is not None and only != name


def _build(fns: Sequence[ca.Function], lib: Path, cc: str) -> bool:
    """Generate C for fns into one library at `lib`; False if the compiler fails.

    One process at a time builds a given library (an exclusive lock on `lib`.lock): the
    others wait for it and load its result instead of compiling the same source again."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    with open(lib.with_suffix(".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if lib.exists() and _whole_elf(lib):
            return True
        return _compile(fns, lib, cc)


def _compile(fns: Sequence[ca.Function], lib: Path, cc: str) -> bool:
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        with _GENERATING:
            cgen = ca.CodeGenerator(fns[0].name() + ".c", {"with_header": False})
            for g in fns:
                cgen.add(g)
            src_path = Path(cgen.generate(tmp + os.sep))
        flags = list(CFLAGS)
        if src_path.stat().st_size > BIG_SOURCE_BYTES:
            flags[0] = "-O1"
        tmp_lib = Path(tmp) / "lib.so"
        for fl in (flags, [f for f in flags if not f.startswith("-march")]):  # older compilers
            if _run_compiler([cc, *fl, str(src_path), "-o", str(tmp_lib), "-lm"]):
                os.replace(tmp_lib, lib)
                return True
    return False


def _run_compiler(cmd: list[str], timeout_s: float = 3600.0) -> bool:
    """Run the compiler in its own process group; on timeout the whole group is killed
    (killing `cc` alone leaves its `cc1` running on)."""
    try:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
    except OSError:
        return False
    try:
        return proc.wait(timeout=timeout_s) == 0
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return False


def compiled_function(
    name: str,
    build: Callable[[], ca.Function | Sequence[ca.Function]],
    key: str = "",
    symbol: str | None = None,
    compile: bool = True,
) -> ca.Function:
    """Function `symbol` (default: name) of library `name`: loaded from the cache if there,
    else built from build() (its first function is the one returned; the others, e.g. its
    derivatives, go into the same library). Without a compiler, or with compile=False (a
    rare fallback that `ascent build` does not build and no run should wait minutes for):
    build()'s first function. `key`: what else determines the code (e.g. an aero digest, a
    step count)."""
    cc = compiler() if compile else None
    if cc is None:
        return _first(build())
    lib = library_path(name, key)
    f = _load(symbol or name, lib)
    if f is not None:
        STATUS.setdefault(name, "cached")
        return f
    fns = build()
    fns = [fns] if isinstance(fns, ca.Function) else list(fns)
    if _skip(name):
        STATUS[name] = "skipped"
        SKIPPED.setdefault(name, {})[lib] = (fns, symbol or name)
        return fns[0]
    f = _load(symbol or name, lib) if _build(fns, lib, cc) else None
    STATUS[name] = "failed" if f is None else "built"
    return f or fns[0]


def build_skipped(name: str) -> bool:
    """Compile library `name` (each of its keys) that this process skipped (`SKIPPED`: a
    probe constructed its functions), from those functions: the C `compiled_function` would
    generate, without a process of its own. Safe in threads (one generates C at a time, the
    compilers run in parallel). True if every key is built (or was, by another process)."""
    cc = compiler()
    built = cc is not None
    for lib, (fns, symbol) in SKIPPED.pop(name).items():
        built = built and cc is not None and _build(fns, lib, cc)
        built = built and _load(symbol, lib) is not None
    STATUS[name] = "built" if built else "failed"
    return built


def _first(fns: ca.Function | Sequence[ca.Function]) -> ca.Function:
    return fns if isinstance(fns, ca.Function) else fns[0]


class LazyFunction:
    """A function built on its first call (e.g. one evaluated once per process)."""

    def __init__(self, build: Callable[[], ca.Function]) -> None:
        self._build = build
        self._fn: ca.Function | None = None

    def __call__(self, *args: Any) -> Any:
        if self._fn is None:
            self._fn = self._build()
        return self._fn(*args)


NlpBuilder = Callable[[], dict[str, Any]]


NLP_PARTS = ("fg", "grad_f", "jac_g", "hess_l")
"""The libraries of one `compiled_nlpsol` NLP, each named `name`_part."""


def compiled_nlpsol(
    name: str,
    nlp: NlpBuilder,
    opts: dict[str, Any],
    key: str = "",
    hess_nlp: NlpBuilder | None = None,
    compile: bool = True,
    jac_g_of: str | None = None,
) -> tuple[ca.Function, Any]:
    """IPOPT on compiled code: the NLP's f/g (with its reverse derivative), gradient,
    constraint Jacobian and Lagrangian Hessian as C (`compiled_function`), ~6x faster than
    CasADi's virtual machine. Returns the solver and the Lagrangian-gradient function
    (x, p, lam_f, lam_g) -> (f, g, grad_x, grad_p), evaluated by the virtual machine (it
    serves once per process: not worth a library).

    `nlp`: a function returning the NLP dict, called only if a library is missing: a warm
    process builds no graph and generates no C. The libraries are named `name`_fg,
    `name`_grad_f, `name`_jac_g, `name`_hess_l and keyed by `key` (what else determines the
    NLP, e.g. an aero digest). `hess_nlp`: the same NLP built another way, for its Lagrangian
    Hessian only (through a step function, whose second derivatives are small C, while the
    first derivatives keep the graph they are bit for bit from). compile=False: CasADi's
    virtual machine (`compiled_function`). `jac_g_of`: the name of another NLP with the same
    x, p and g (only f differs), whose constraint-Jacobian library this one loads rather
    than compiling the same C again."""
    made: dict[str, Any] = {}

    def nlp_dict() -> dict[str, Any]:
        if "nlp" not in made:
            made["nlp"] = nlp()
        return made["nlp"]

    def base() -> ca.Function:
        if "base" not in made:
            made["base"] = ca.nlpsol(name, "ipopt", nlp_dict(), opts)
        return made["base"]

    grad = LazyFunction(lambda: base().get_function("nlp_grad"))
    if not compile or compiler() is None:
        return base(), grad

    def fg() -> tuple[ca.Function, ca.Function]:
        d = nlp_dict()
        f = ca.Function(name + "_fg", [d["x"], d["p"]], [d["f"], d["g"]], ["x", "p"], ["f", "g"])
        return f, f.reverse(1)

    def hess_base() -> ca.Function:
        if hess_nlp is None:
            return base()
        if "hess" not in made:
            made["hess"] = ca.nlpsol(name + "_hess", "ipopt", hess_nlp(), opts)
        return made["hess"]

    def derived(
        part: str, solver: Callable[[], ca.Function] = base, owner: str = name
    ) -> ca.Function:
        fn_name = "nlp_" + part
        return compiled_function(
            f"{owner}_{part}", lambda: solver().get_function(fn_name), key, fn_name
        )

    fg_c = compiled_function(name + "_fg", fg, key)
    parts = {
        "grad_f": derived("grad_f"),
        "jac_g": derived("jac_g", owner=jac_g_of or name),
        "hess_lag": derived("hess_l", hess_base),
    }
    solver = ca.nlpsol(name + "_c", "ipopt", fg_c, opts | parts | {"calc_lam_p": False})
    return solver, grad
