"""`quadgen explore`: the explorer page served on 127.0.0.1, until interrupted.

The page (generated/explorer/, quadgen/_web/explorer/ in a wheel) loads the models' scripts from
the javascript target's folder beside it (../javascript/), so that each script exists once: the
server serves those two folders of their parent, and nothing else of it.
"""

from __future__ import annotations

import functools
import http.server
import threading
import webbrowser
from pathlib import Path

# The folder beside the page that holds the models' scripts and the shared algorithms.
SCRIPTS = "javascript"


class ServeError(Exception):
    """A page that is not there, or a port that cannot be served on: one line for the user."""


def explorer_folder() -> Path:
    """The explorer page: installed beside the package (a wheel), else this checkout's generated/."""
    here = Path(__file__).resolve().parent
    installed = here / "_web" / "explorer"
    return installed if installed.is_dir() else here.parents[1] / "generated" / "explorer"


class Handler(http.server.SimpleHTTPRequestHandler):
    """Files of the page's folder and of the scripts' folder beside it (`allowed`), from their parent."""

    allowed: frozenset[str] = frozenset()

    def send_head(self):
        top = self.path.split("?", 1)[0].split("#", 1)[0].lstrip("/").split("/", 1)[0]
        if top not in self.allowed:
            self.send_error(404, "not a file of the page")
            return None
        return super().send_head()

    def log_message(self, *args):  # a page and a few scripts per load: not worth a line each
        pass


def serve(folder: Path | None, port: int, open_browser: bool) -> None:
    """Serve the page in `folder` (default: explorer_folder()) on 127.0.0.1:`port` (0: a free one),
    print its address and open it in the browser (unless not `open_browser`), until Ctrl-C."""
    folder = Path(folder) if folder else explorer_folder()
    if not (folder / "index.html").is_file():
        raise ServeError(f"no explorer page at {folder / 'index.html'} (run `make generate`)")
    root = folder.resolve()
    handler = type("PageHandler", (Handler,), {"allowed": frozenset({root.name, SCRIPTS})})
    try:
        server = http.server.ThreadingHTTPServer(("127.0.0.1", port), functools.partial(handler, directory=str(root.parent)))
    except OSError as error:
        raise ServeError(f"cannot serve on 127.0.0.1:{port}: {error.strerror} "
                         "(another server there? pass --port 0 for a free port)") from None
    url = f"http://127.0.0.1:{server.server_address[1]}/{root.name}/index.html"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    print(f"serving {folder} at {url} (Ctrl-C stops)", flush=True)
    if open_browser:
        webbrowser.open(url)
    try:
        while thread.is_alive():
            thread.join(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        server.shutdown()
        server.server_close()
