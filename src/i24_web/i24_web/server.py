"""The page's server: HTTP for the shipped files, a WebSocket for the live data (ROS-free).

:class:`LiveServer` runs an asyncio loop in a thread of its own: ``GET /`` and the files of
``i24_web/static`` over HTTP (nothing else: no directory listing, no file outside the
folder), and ``/ws``, a WebSocket that gets the whole time-space history on connecting and
then a :meth:`~i24_web.live_state.LiveState.frame` every ``1 / rate_hz`` seconds (the page's
rate is bounded here, whatever the graph's).  It binds ``host`` (127.0.0.1 unless told
otherwise); ``port`` 0 takes a free one (:attr:`LiveServer.port` tells which).  With
``nice`` the thread lowers its own scheduling priority to that niceness (the process's
other threads, and nodes composed beside it, keep theirs).
"""

from __future__ import annotations

import asyncio
import json
import os
import threading
from http import HTTPStatus
from importlib import resources
from typing import Any

from websockets.asyncio.server import Server, ServerConnection, broadcast, serve
from websockets.http11 import Request, Response

from i24_msgs_py.errors import I24Error
from i24_web.live_state import LiveState

__all__ = ["STATIC_FILES", "LiveServer", "static_file"]

_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8"}
#: the live page's paths -> files in i24_web/static
STATIC_FILES = {"/": "index.html", "/index.html": "index.html", "/app.js": "app.js",
                "/style.css": "style.css"}
_WS_PATH = "/ws"


def static_file(name: str) -> tuple[bytes, str]:
    """A file of ``i24_web/static`` and its content type (the pages' only sources)."""
    data = resources.files("i24_web").joinpath("static", name).read_bytes()
    return data, _TYPES[name[name.rindex("."):]]


class LiveServer:
    """Serves ``state`` to browsers (see the module's docstring)."""

    def __init__(self, state: LiveState, host: str = "127.0.0.1", port: int = 8024,
                 rate_hz: float = 10.0, nice: int = 0) -> None:
        self.state, self.host, self.rate_hz, self.nice = state, host, rate_hz, nice
        self.port = port
        self.frames_sent = 0
        self.clients: set[ServerConnection] = set()
        self._loop = asyncio.new_event_loop()
        self._server: Server | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="i24-web", daemon=True)

    def start(self, timeout_s: float = 10.0) -> LiveServer:
        """Start serving; a port in use (or any failure to bind) is an I24Error naming it."""
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise I24Error(f"i24-web: the server did not start in {timeout_s:.0f} s")
        if self._error is not None:
            raise I24Error(f"i24-web: cannot serve on {self.host}:{self.port} "
                           f"({self._error})") from None
        return self

    def stop(self) -> None:
        if self._server is not None and self._loop.is_running():
            self._loop.call_soon_threadsafe(self._server.close)
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        if self.nice:        # this thread only (Linux): the graph's nodes come first
            tid = threading.get_native_id()
            os.setpriority(os.PRIO_PROCESS, tid,
                           max(self.nice, os.getpriority(os.PRIO_PROCESS, tid)))
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._main())
        except BaseException as exc:      # reported by start(): the bind failed
            self._error = exc
            self._ready.set()

    async def _main(self) -> None:
        async with serve(self._client, self.host, self.port,
                         process_request=self._http) as server:
            self._server = server
            self.port = next(iter(server.sockets)).getsockname()[1]
            self._ready.set()
            pusher = asyncio.create_task(self._push())
            await server.wait_closed()
            pusher.cancel()

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        if request.path == _WS_PATH:
            return None                                   # the WebSocket handshake
        name = STATIC_FILES.get(request.path.split("?", 1)[0])
        if name is None:
            return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")
        data, kind = static_file(name)
        response = connection.respond(HTTPStatus.OK, data.decode())
        del response.headers["Content-Type"]
        response.headers["Content-Type"] = kind
        response.headers["Cache-Control"] = "no-store"
        return response

    async def _client(self, connection: ServerConnection) -> None:
        self.clients.add(connection)
        try:
            await connection.send(json.dumps(self.state.history()))
            await connection.wait_closed()
        finally:
            self.clients.discard(connection)

    async def _push(self) -> None:
        period = 1.0 / self.rate_hz
        while True:
            await asyncio.sleep(period)
            frame: dict[str, Any] = self.state.frame()
            frame["clients"] = len(self.clients)
            if self.clients:
                broadcast(self.clients, json.dumps(frame))
                self.frames_sent += 1
