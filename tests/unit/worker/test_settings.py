"""Settings: every ASCENT_* variable typed and validated at start (a bad one is one line naming
it, no traceback), and the case limit (ASCENT_MAX_CASES) applied by the CLI as by the API."""

import os
import subprocess
import sys

import pytest
from pydantic import ValidationError

from worker.campaign import definition_error, make_definition
from worker.settings import Settings, settings_error


def _ascent(args: list[str], tmp_path, **env: str) -> subprocess.CompletedProcess[str]:
    keep = ("ASCENT_CACHE_DIR", "ASCENT_NO_COMPILE")  # sim_core's, not settings
    base = {k: v for k, v in os.environ.items() if not k.startswith("ASCENT_") or k in keep}
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *args, "--data-dir", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=base | env,
    )


def test_settings_from_the_environment_and_overrides(monkeypatch):
    monkeypatch.setenv("ASCENT_WORKERS", "3")
    monkeypatch.setenv("ASCENT_LEASE_S", "2.5")
    monkeypatch.setenv("ASCENT_DATABASE_URL", "")  # empty: the default
    s = Settings.from_env(lease_s=None, poll_s=0.25)
    assert (s.workers, s.lease_s, s.poll_s) == (3, 2.5, 0.25)
    assert s.url.startswith("sqlite:///") and s.url.endswith("ascent.db")


def test_a_bad_variable_is_named(monkeypatch):
    monkeypatch.setenv("ASCENT_WORKERS", "abc")
    with pytest.raises(ValidationError) as exc:
        Settings()
    msg = settings_error(exc.value)
    assert msg.startswith("field workers (ASCENT_WORKERS): ") and "'abc'" in msg


def test_cli_refuses_a_bad_variable_without_traceback(tmp_path):
    p = _ascent(["worker", "--once"], tmp_path, ASCENT_WORKERS="abc")
    assert p.returncode == 2
    assert "ASCENT_WORKERS" in p.stderr and "valid integer" in p.stderr
    assert "Traceback" not in p.stderr


def test_the_case_limit_is_the_settings_one(monkeypatch):
    assert make_definition(cases=7, max_cases=7).cases == 7
    with pytest.raises(ValidationError) as exc:
        make_definition(cases=8, max_cases=7)
    assert definition_error(exc.value) == (
        "field cases: at most 7 cases per campaign (ASCENT_MAX_CASES)"
    )
    monkeypatch.setenv("ASCENT_MAX_CASES", "4")
    with pytest.raises(ValidationError):
        make_definition()  # the default 500 cases count too
    assert make_definition(kind="survey").kind == "survey"  # its 27 cases are the design


def test_cli_applies_the_case_limit(tmp_path):
    p = _ascent(
        ["campaign", "run", "--cases", "6", "--methods", "openloop"], tmp_path, ASCENT_MAX_CASES="5"
    )
    assert p.returncode == 2
    assert "field cases: at most 5 cases per campaign (ASCENT_MAX_CASES)" in p.stderr
    assert "Traceback" not in p.stderr
