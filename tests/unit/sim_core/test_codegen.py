"""The compiled-code cache (sim_core.compiled.codegen): its key, corrupt files, the warm path."""

import casadi as ca
import pytest

from sim_core.compiled import codegen

pytestmark = pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")


def _square() -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("t_square", [x], [x * x])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ASCENT_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv(codegen.ONLY_ENV, raising=False)
    codegen._LOADED.clear()
    yield tmp_path
    codegen._LOADED.clear()


def test_key_covers_compiler_flags_name_and_key():
    base = codegen.library_key("lib", "k", compiler_id="gcc (Debian 12.2.0) 12.2.0")
    assert base == codegen.library_key("lib", "k", compiler_id="gcc (Debian 12.2.0) 12.2.0")
    assert base != codegen.library_key("lib", "k", compiler_id="gcc (Debian 13.1.0) 13.1.0")
    flags = ("-O2", *codegen.CFLAGS[1:])
    assert base != codegen.library_key(
        "lib", "k", compiler_id="gcc (Debian 12.2.0) 12.2.0", flags=flags
    )
    assert base != codegen.library_key("lib2", "k", compiler_id="gcc (Debian 12.2.0) 12.2.0")
    assert base != codegen.library_key("lib", "k2", compiler_id="gcc (Debian 12.2.0) 12.2.0")


def test_key_covers_the_real_compiler_identity():
    cc = codegen.compiler()
    assert codegen.compiler_identity(cc).strip()  # path and --version text
    assert codegen.library_key("lib") == codegen.library_key(
        "lib", compiler_id=codegen.compiler_identity(cc)
    )


def test_warm_library_loads_without_building(cache):
    f = codegen.compiled_function("t_square", _square)
    assert float(f(3.0)) == 9.0
    assert codegen.library_path("t_square").exists()
    codegen._LOADED.clear()  # as a new process

    def no_build() -> ca.Function:
        raise AssertionError("a cached library must load without building its graph")

    g = codegen.compiled_function("t_square", no_build)
    assert g.class_name() == "External" and float(g(4.0)) == 16.0


def _named(name: str):
    def build() -> ca.Function:
        x = ca.SX.sym("x")
        return ca.Function(name, [x], [x * x])

    return build


@pytest.mark.parametrize("kind", ["garbage", "truncated"])
def test_corrupt_library_is_rebuilt(cache, kind):
    # another process left a bad file (never loaded here: a loaded library is never rewritten)
    name = f"t_{kind}"
    if kind == "garbage":
        junk = b"not a shared object"
    else:
        codegen.compiled_function("t_whole", _named("t_whole"))
        junk = codegen.library_path("t_whole").read_bytes()[:1000]
    lib = codegen.library_path(name)
    lib.write_bytes(junk)
    f = codegen.compiled_function(name, _named(name))
    assert f.class_name() == "External" and float(f(5.0)) == 25.0
    assert lib.read_bytes()[:4] == b"\x7fELF" and lib.stat().st_size > len(junk)


def test_build_only_mode_leaves_other_libraries_to_the_vm(cache, monkeypatch):
    monkeypatch.setenv(codegen.ONLY_ENV, "something_else")
    f = codegen.compiled_function("t_square", _square)
    assert f.class_name() != "External" and float(f(2.0)) == 4.0
    assert not codegen.library_path("t_square").exists()
    assert codegen.STATUS["t_square"] == "skipped"


def test_skipped_libraries_are_compiled_in_this_process_from_the_probes_functions(
    cache, monkeypatch
):
    """`build_libraries` compiles what a probe of this process skipped from the functions
    the probe constructed, in parallel threads: no process of its own, no graph built again,
    every key of a name (as both target forms of an NLP), and the library is the one
    `compiled_function` would build (it loads and computes)."""
    import multiprocessing

    from worker.execution.build import build_libraries

    monkeypatch.setenv(codegen.ONLY_ENV, "")  # a probe: compile nothing
    names = ["t_probe_a", "t_probe_b", "t_probe_c"]
    for name in names:
        codegen.compiled_function(name, _named(name))
    codegen.compiled_function("t_probe_a", _named("t_probe_a"), key="round")
    assert all(codegen.STATUS[n] == "skipped" and n in codegen.SKIPPED for n in names)
    seen: list[str] = []
    out = build_libraries(
        dict.fromkeys(names, "no-such-trigger"), lambda k, n, b: seen.append(b.name), jobs=2
    )
    assert sorted(seen) == names and {b.status for b in out} == {"built"}
    assert not multiprocessing.active_children()
    monkeypatch.delenv(codegen.ONLY_ENV)
    codegen._LOADED.clear()  # as a new process

    def no_build() -> ca.Function:
        raise AssertionError("built: it must load")

    for name, key in [(n, "") for n in names] + [("t_probe_a", "round")]:
        f = codegen.compiled_function(name, no_build, key=key)
        assert f.class_name() == "External" and float(f(3.0)) == 9.0


def test_sources_digest_covers_code_and_tables_not_nn_models(tmp_path, monkeypatch):
    """A retrained NN model (weights only, never compiled) keeps the compiled code; a changed
    source or aero table does not."""
    (tmp_path / "data").mkdir()
    files = {"dynamics.py": "x = 1\n", "data/aero.csv": "1,2\n", "data/nn_model_default.json": "{}"}
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    monkeypatch.setattr(codegen, "_SIM_CORE", tmp_path)
    digest = codegen.sources_digest.__wrapped__
    base = digest()
    (tmp_path / "data/nn_model_default.json").write_text('{"w": [1.0]}')
    assert digest() == base
    (tmp_path / "data/aero.csv").write_text("1,3\n")
    assert digest() != base
    changed = digest()
    (tmp_path / "dynamics.py").write_text("x = 2\n")
    assert digest() != changed


def test_warm_pc_optimal_inner_loop_builds_no_graph():
    """pc-optimal's libraries are keyed like the others': a process whose libraries are
    cached builds no graph and generates no C (they were once keyed by their C, which had to
    be generated first)."""
    from sim_core.methods import pc_optimal
    from sim_core.methods.pc.aim import aim_of
    from sim_core.sim.case import Case

    pc_optimal.optimal_inner_loop()  # builds what is missing (nothing after `ascent build`)
    codegen._LOADED.clear()  # as a new process
    il = pc_optimal.OptimalInnerLoop(None, aim_of(Case()))
    assert "_graph" not in il.__dict__
    assert il.end.class_name() == "External"
