"""`ascent fly` loads only what a flight needs: the command line's parser and a flight import no
database, web, plotting, dataframe, statistics or cluster library (those load inside the
commands that use them), so that a warm `ascent fly` starts in well under a second."""

import subprocess
import sys

HEAVY = (
    "alembic",
    "dask",
    "distributed",
    "fastapi",
    "matplotlib",
    "mcap",
    "psycopg",
    "pyarrow",
    "scipy",
    "sqlalchemy",
    "uvicorn",
)


def test_ascent_fly_imports_no_heavy_library():
    code = (
        "import contextlib, io, sys\n"
        "from service.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['fly', '--json', '--step-s', '10']) == 0\n"
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    loaded = set(out.stdout.split())
    assert "casadi" in loaded  # the check sees the flight's imports
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
