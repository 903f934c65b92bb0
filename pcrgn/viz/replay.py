"""The report's HTML page: one self-contained file (pictures as data URIs, the script inline),
so it opens from disk or a plain file server with no network.

`replay.html` beside this module is the page; its script draws the tables, the plots and a
replay viewer per run from the JSON that `write_page` puts in it.
"""

from __future__ import annotations

import functools
import json
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

TEMPLATE = Path(__file__).with_name("replay.html")
PLACEHOLDER = "/*REPORT_DATA*/"


def write_page(path: Path, data: dict) -> Path:
    """Write the page with `data` (title, columns, rows, plots, categories, maps, runs) in it."""
    # "</" would end the script element early; "<\/" means the same inside a JSON string.
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    path.write_text(TEMPLATE.read_text().replace(PLACEHOLDER, payload))
    return path


def local_server(folder: Path, port: int = 8000) -> ThreadingHTTPServer:
    """An HTTP server of `folder` on 127.0.0.1 only (`port` 0 picks a free one); the caller runs it."""
    handler = functools.partial(QuietHandler, directory=str(folder))
    return ThreadingHTTPServer(("127.0.0.1", port), handler)


class QuietHandler(SimpleHTTPRequestHandler):
    """Serves files without a log line per request."""

    def log_message(self, format: str, *args: object) -> None:
        pass
