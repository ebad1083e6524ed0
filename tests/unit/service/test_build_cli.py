"""`ascent build`: builds what the methods need; with a warm cache it only checks."""

import os
import subprocess

import pytest
from cli import ascent

from worker.execution.build import Built, progress_line, triggers
from worker.execution.methods import METHODS


def _ascent(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return ascent(*args, env=env)


@pytest.mark.parametrize("cc", [None, "/nowhere/cc"])
def test_build_without_a_compiler_says_nothing_can_be_compiled_and_how_to_fix(tmp_path, cc):
    # a PATH with no compiler on it (the interpreter is run by its full path)
    env = {k: v for k, v in os.environ.items() if k not in ("CC", "ASCENT_NO_COMPILE")}
    env["PATH"] = str(tmp_path)
    if cc:
        env["CC"] = cc
    out = _ascent("build", env=env)
    assert out.returncode == 0, out.stderr  # usable, if slower
    assert "nothing can be compiled: no working C compiler found" in out.stderr
    assert (f"CC={cc} is not an executable" if cc else "neither cc nor gcc is on PATH") in (
        out.stderr
    )
    assert "virtual machine, about 20x slower" in out.stderr
    assert "install a C compiler" in out.stderr and "set CC" in out.stderr
    assert "up to date" not in out.stderr and "Traceback" not in out.stderr


def test_build_with_compiling_switched_off_says_so():
    out = _ascent("build", env=os.environ | {"ASCENT_NO_COMPILE": "1"})
    assert out.returncode == 0, out.stderr
    assert "nothing can be compiled: ASCENT_NO_COMPILE=1 is set" in out.stderr
    assert "unset ASCENT_NO_COMPILE" in out.stderr and "up to date" not in out.stderr


def test_every_registered_method_has_a_build_trigger():
    # but the tests' poison methods (a plug-in, registered when another test directory loaded
    # it into this process), which compile nothing of their own
    assert {"openloop", "optimize", "pc", "nn", "peg"} <= set(triggers())
    assert all(name.startswith("fault_") for name in set(METHODS) - set(triggers()))


def test_build_on_a_built_cache_is_up_to_date():
    # `make test` ran `ascent build` first: everything is there, nothing is rebuilt
    out = _ascent("build")
    assert out.returncode == 0, out.stderr
    assert "compiled code up to date" in out.stderr
    assert "built" not in out.stderr.replace("up to date", "")


def test_build_refuses_a_bad_jobs_value_in_one_line():
    out = _ascent("build", "--jobs", "0")
    assert out.returncode == 2
    assert "--jobs" in out.stderr and "Traceback" not in out.stderr


def test_progress_line():
    assert progress_line(3, 7, Built("pc_predict", "built", 12.34)) == (
        "built 3/7 pc_predict in 12.3 s"
    )
    assert progress_line(1, 2, Built("x", "failed", 1.0)).startswith("FAILED to build 1/2 x")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["centaur-gto", "simple-vacuum"])
def test_after_the_constant_aero_build_a_definitions_first_flight_builds_nothing(name):
    """`ascent build --constant-aero` builds every library a constant-aero definition's
    methods fly on, both target forms (a GTO's ellipse, a circle's round form): its first
    flight by any method finds nothing to build (`missing_for`)."""
    from sim_core.definition import load
    from sim_core.sim.case import Case
    from worker.definitions import DEFINITION_METHODS
    from worker.execution.build import missing_for

    out = _ascent("build", "--constant-aero")
    assert out.returncode == 0, out.stderr
    assert missing_for(Case.nominal(load(name).definition), DEFINITION_METHODS) == {}
