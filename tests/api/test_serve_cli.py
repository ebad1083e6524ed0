"""`ascent serve` refuses a database it cannot open with one line, exit code 2."""

import subprocess
import sys

from servers import REPO, free_port, server_env


def test_unreachable_database_is_one_line_exit_2():
    url = "postgresql+psycopg://nobody@127.0.0.1:1/none"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "service.cli",
            "serve",
            "--port",
            str(free_port()),
            "--database-url",
            url,
        ],
        cwd=REPO,
        env=server_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    assert p.stderr.startswith(f"ascent: error: database {url}: OperationalError")
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
