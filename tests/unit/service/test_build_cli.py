"""`ascent build`: builds what the methods need; with a warm cache it only checks."""

import subprocess
import sys

from worker.build import Built, progress_line, triggers
from worker.faults import FAULT_METHODS
from worker.methods import METHODS


def _ascent(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *args], capture_output=True, text=True, timeout=1800
    )


def test_every_registered_method_has_a_build_trigger():
    # the test-only fault methods (registered when enabled) compile nothing of their own
    assert set(triggers()) == set(METHODS) - set(FAULT_METHODS)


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
