"""The live web map: one self-contained page, ``/api/state`` and Server-Sent Events.

* ``/`` — the page (``web_page.html``: inline CSS and JavaScript, no tile server, CDN or web
  font; it draws in local ENU metres: a metric grid, a scale bar and a north arrow, the fire
  map with its perimeter stretches by age, the leader's current view, each UAV with id, role,
  mode, heading and beacon age and a short trail, a side list of handovers and mode changes,
  and a banner when guidance is stale);
* ``/api/state`` — the same picture as JSON (``TeamPicture.snapshot``);
* ``/events`` — ``text/event-stream``: an ``event: state`` with the picture whenever it
  changed (at most ``max_hz``), a comment every 15 s so proxies keep the stream open, and
  ``retry: 1000`` so a browser reconnects a second after the bridge restarts.

Served with the standard library's ``ThreadingHTTPServer``: a handful of viewers on a local
network, one thread each, and no dependency to install; an asyncio server (aiohttp) would buy
nothing at this scale. The bridge hands the server each new snapshot with :meth:`publish`.
"""

from __future__ import annotations

import contextlib
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from ground.links import LinkError

__all__ = ["WebMap"]

_KEEPALIVE_S = 15.0


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    # SO_REUSEADDR: a restarted bridge rebinds past TIME_WAIT; two live listeners still clash
    allow_reuse_address = True


class WebMap:
    """The HTTP server of the live map.

    Parameters
    ----------
    host, port : where to listen (port 0 picks a free one; read :attr:`url`).

    Raises
    ------
    LinkError
        The address cannot be bound (a port already in use, an address not of this host).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8080) -> None:
        self._page = resources.files("ground").joinpath("web_page.html").read_bytes()
        self._state = b"{}"
        self._version = 0
        self._cond = threading.Condition()
        self._closed = False
        self.counts = {"requests": 0, "streams": 0, "published": 0}
        handler = _handler_for(self)
        try:
            self._server = _Server((host, port), handler)
        except OSError as exc:
            raise LinkError(f"--http {host}:{port}: cannot listen ({exc.strerror})") from None
        self._thread = threading.Thread(
            target=self._server.serve_forever, name="ground-web", daemon=True
        )

    @property
    def url(self) -> str:
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}/"

    def start(self) -> WebMap:
        self._thread.start()
        return self

    def publish(self, state_json: bytes) -> None:
        """The newest picture (JSON bytes): served at ``/api/state`` and pushed to streams."""
        with self._cond:
            self._state = state_json
            self._version += 1
            self.counts["published"] += 1
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        if self._thread.is_alive():  # shutdown() waits for serve_forever: only if it runs
            self._server.shutdown()
        self._server.server_close()

    # -- used by the handler ------------------------------------------------------------------

    def _wait(self, seen: int, timeout_s: float) -> tuple[int, bytes] | None:
        with self._cond:
            self._cond.wait_for(lambda: self._version != seen or self._closed, timeout_s)
            if self._closed:
                return None
            return self._version, self._state


def _handler_for(web: WebMap):
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *args) -> None:  # the bridge keeps its own counters
            pass

        def do_GET(self) -> None:
            web.counts["requests"] += 1
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html"):
                self._send(200, "text/html; charset=utf-8", web._page)
            elif path == "/api/state":
                self._send(200, "application/json", web._state)
            elif path == "/events":
                self._stream()
            else:
                self._send(404, "text/plain", b"not found\n")

        def _send(self, code: int, kind: str, body: bytes) -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _stream(self) -> None:
            web.counts["streams"] += 1
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            self.end_headers()
            seen = -1
            with contextlib.suppress(OSError):  # the viewer went away
                self.wfile.write(b"retry: 1000\n\n")
                while True:
                    got = web._wait(seen, _KEEPALIVE_S)
                    if got is None:
                        return
                    version, state = got
                    if version == seen:
                        self.wfile.write(b": keep-alive\n\n")
                    else:
                        seen = version
                        self.wfile.write(b"event: state\ndata: " + state + b"\n\n")
                    self.wfile.flush()
            self.close_connection = True

    return Handler
