"""`quadgen explore` serves the explorer folder and the scripts' folder beside it on 127.0.0.1 (the
browser tests load the page from it too)."""

import os
import re
import signal
import socket
import struct
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from quadgen.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_explore_serves_the_page_and_its_assets_on_localhost():
    server = subprocess.Popen([sys.executable, "-m", "quadgen.cli", "explore", "--port", "0", "--no-browser"],
                              cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        url = re.search(r"http://127\.0\.0\.1:\d+/explorer/index\.html", server.stdout.readline()).group(0)
        for name in ("index.html", "explorer-config.js", "explorer.js", "three.js", "../javascript/plus.js",
                     "../javascript/algorithms.js"):
            with urllib.request.urlopen(url.replace("index.html", name), timeout=10) as response:
                assert response.read() == (ROOT / "generated" / "explorer" / name).read_bytes(), name
        # Nothing else of the folder above the page is served.
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(url.replace("explorer/index.html", "MANIFEST.sha256"), timeout=10)
        assert refused.value.code == 404
    finally:
        server.terminate()
        server.wait(timeout=10)


def test_explore_without_a_page_says_where_it_looked(tmp_path, capsys):
    assert main(["explore", "--dir", str(tmp_path), "--no-browser"]) == 2
    assert f"no explorer page at {tmp_path / 'index.html'}" in capsys.readouterr().err


def test_explore_on_a_busy_port_is_one_line():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = subprocess.run([sys.executable, "-m", "quadgen.cli", "explore", "--port", str(port), "--no-browser"],
                              cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr == (f"quadgen: cannot serve on 127.0.0.1:{port}: Address already in use "
                           "(another server there? pass --port 0 for a free port)\n")


@pytest.mark.parametrize("port", ["70000", "-1"])
def test_a_port_out_of_range_is_one_line(port, capsys):
    assert main(["explore", "--port", port, "--no-browser"]) == 2
    assert capsys.readouterr().err == f"quadgen: --port: expected a port in 0 to 65535 (0: a free one), got {port}\n"


def request(port: int, path: str) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as connection:
        connection.sendall(f"GET {path} HTTP/1.0\r\n\r\n".encode())
        return b"".join(iter(lambda: connection.recv(65536), b""))


def test_hostile_clients_neither_hold_the_server_nor_print_tracebacks():
    """A NUL in the path is a 404; a client gone mid-response and 80 idle connections (more than
    the cap; each closed after the idle timeout, shortened here) leave the page served, and
    Ctrl-C stops it."""
    server = subprocess.Popen([sys.executable, "-m", "quadgen.cli", "explore", "--port", "0", "--no-browser"],
                              cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "QUADGEN_EXPLORE_IDLE_TIMEOUT": "0.5", "PYTHONFAULTHANDLER": "1"})
    try:
        port = int(re.search(r"127\.0\.0\.1:(\d+)/", server.stdout.readline()).group(1))
        assert request(port, "/explorer/%00").startswith(b"HTTP/1.0 404")
        gone = socket.create_connection(("127.0.0.1", port), timeout=10)
        gone.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # a reset, not a close
        gone.sendall(b"GET /explorer/three.js HTTP/1.0\r\n\r\n")
        gone.recv(16)
        gone.close()
        idle = [socket.create_connection(("127.0.0.1", port), timeout=10) for _ in range(80)]
        closed = [connection.recv(1) for connection in idle]  # each closed by the server: b""
        assert closed == [b""] * 80
        assert request(port, "/explorer/index.html").startswith(b"HTTP/1.0 200")
        server.send_signal(signal.SIGINT)
        try:
            code = server.wait(timeout=30)
        except subprocess.TimeoutExpired:  # where each thread is, for the report (PYTHONFAULTHANDLER)
            server.send_signal(signal.SIGABRT)
            server.wait(timeout=10)
            pytest.fail(f"explore still ran 30 s after Ctrl-C; its threads:\n{server.stderr.read()}")
        assert code == 0
        assert "Traceback" not in server.stderr.read()
    finally:
        for connection in locals().get("idle", []):
            connection.close()
        server.kill()
        server.wait(timeout=10)
