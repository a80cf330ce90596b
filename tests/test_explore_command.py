"""`quadgen explore` serves the explorer folder and the scripts' folder beside it on 127.0.0.1 (the
browser tests load the page from it too)."""

import re
import socket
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
