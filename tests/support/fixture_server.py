"""A local HTTP server on 127.0.0.1 serving one payload, misbehaving on request (fetch tests)."""

from __future__ import annotations

import re
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


class FixtureServer:
    """Serves ``payload`` at /``name`` (default /SchellingData.zip) with optional misbehaviour.

    cut_first_at : the first response stops after this many bytes of the file
    cut_every : every response sends at most this many bytes
    honour_range : answer Range requests with 206 (else always 200 from zero)
    """

    def __init__(self, payload: bytes, *, cut_first_at=None, cut_every=None, honour_range=True,
                 name="SchellingData.zip"):
        self.payload = payload
        self.cut_first_at = cut_first_at
        self.cut_every = cut_every
        self.honour_range = honour_range
        self.ranges: list[str | None] = []
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_GET(self):
                if self.path != f"/{name}":
                    self.send_error(404, "Not Found")
                    return
                asked = self.headers.get("Range")
                server.ranges.append(asked)
                total = len(server.payload)
                start = 0
                if asked and server.honour_range:
                    start = int(re.match(r"bytes=(\d+)-", asked).group(1))
                    if start >= total:
                        self.send_response(416)
                        self.send_header("Content-Range", f"bytes */{total}")
                        self.send_header("Content-Length", "0")
                        self.end_headers()
                        return
                    self.send_response(206)
                    self.send_header("Content-Range", f"bytes {start}-{total - 1}/{total}")
                else:
                    self.send_response(200)
                self.send_header("Content-Length", str(total - start))
                self.end_headers()
                body = server.payload[start:]
                if server.cut_first_at is not None and len(server.ranges) == 1:
                    body = body[: server.cut_first_at]
                if server.cut_every is not None:
                    body = body[: server.cut_every]
                self.wfile.write(body)
                self.wfile.flush()

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/{name}"
        self.thread = threading.Thread(
            target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True
        )
        self.thread.start()

    def close(self):
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)
