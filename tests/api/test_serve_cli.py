"""`ascent serve` refuses a database it cannot open, and with --api-workers a port in use,
with one line, exit code 2."""

import socket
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


def test_a_port_in_use_with_api_workers_is_one_line_exit_2(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        p = subprocess.run(
            [sys.executable, "-m", "service.cli", "serve", "--port", str(port)]
            + ["--api-workers", "2", "--data-dir", str(tmp_path / "data")],
            cwd=REPO,
            env=server_env(),
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert p.returncode == 2, p.stderr
    errors = [line for line in p.stderr.splitlines() if "error" in line.lower()]
    assert errors == [f"ascent: error: cannot serve on 127.0.0.1:{port}: Address already in use"]
    assert "Traceback" not in p.stderr
