"""What a process pays at start: the campaign model, the store and the API import neither
scipy.stats nor scipy.signal (about 0.7 s and 0.9 s of imports: every `ascent` command, worker
and server would pay them before doing anything). The analyses that need them import them
when they run."""

import subprocess
import sys

import pytest

HEAVY = ("scipy.stats", "scipy.signal")
STARTS = ("worker.campaign", "worker.store.listing", "worker.execution.loop", "service.api.app")


@pytest.mark.parametrize("module", STARTS)
def test_starting_a_process_does_not_import_scipy_stats_or_signal(module):
    probe = f"import sys, {module}; print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", f"{module} imports {out.stdout.strip()} at import"
