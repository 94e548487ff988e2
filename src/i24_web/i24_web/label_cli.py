"""``i24-label CALIB --camera P10C03 [--direction eb] --frame IMAGE --out DIR``: label a
camera-side's correspondences in the browser (seed App. 1.5).

Serves (127.0.0.1:8025 by default) a page with the camera's frame on one side and the state
plane around the camera on the other (the roadway's median and lane lines, the side's
existing correspondences): click a pixel, then its point in the state plane, for each pair;
the page shows the fitted H's error of every pair as you go (the fit runs here, in
:class:`~i24_web.label_session.LabelSession`), a pair is removed from its row, and Save
writes the calibration with the side re-fitted to ``--out`` in the project's format.

    GET  /            the page            GET /frame    the frame (its bytes, as given)
    GET  /session     the side and what the state plane view draws
    POST /fit         {"pairs": [[u, v, x, y], ...]} -> H and each pair's error
    POST /save        the same pairs -> the calibration written to --out
"""

from __future__ import annotations

import argparse
import json
import mimetypes
import sys
import threading
from collections.abc import Sequence
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error
from i24_web.label_session import LabelSession
from i24_web.server import static_file

__all__ = ["LabelServer", "main"]

_PAGES = {"/": "label.html", "/label.js": "label.js", "/style.css": "style.css"}
_MAX_BODY = 1 << 20


class LabelServer(ThreadingHTTPServer):
    """The labeling page's HTTP server over one :class:`LabelSession` and frame."""

    daemon_threads = True

    def __init__(self, session: LabelSession, frame: Path, host: str, port: int) -> None:
        self.session, self.frame = session, frame
        self.lock = threading.Lock()
        super().__init__((host, port), _Handler)


class _Handler(BaseHTTPRequestHandler):
    server: LabelServer

    def log_message(self, format: str, *args: Any) -> None:   # quiet
        pass

    def _send(self, status: int, body: bytes, kind: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: int, doc: Any) -> None:
        self._send(status, json.dumps(doc).encode(), "application/json")

    def do_GET(self) -> None:
        path = self.path.split("?", 1)[0]
        if path in _PAGES:
            self._send(HTTPStatus.OK, *static_file(_PAGES[path]))
        elif path == "/frame":
            kind = mimetypes.guess_type(self.server.frame.name)[0] or "image/jpeg"
            self._send(HTTPStatus.OK, self.server.frame.read_bytes(), kind)
        elif path == "/session":
            self._json(HTTPStatus.OK, self.server.session.view())
        else:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    def do_POST(self) -> None:
        length = int(self.headers.get("Content-Length", "0"))
        if self.path not in ("/fit", "/save") or not 0 < length <= _MAX_BODY:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")
            return
        try:
            pairs = json.loads(self.rfile.read(length))["pairs"]
            with self.server.lock:
                self.server.session.set_pairs(pairs)
                result = (self.server.session.fit() if self.path == "/fit"
                          else self.server.session.save())
        except (I24Error, ValueError, KeyError, TypeError) as exc:
            self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})
            return
        self._json(HTTPStatus.OK, result)


def _main(argv: Sequence[str] | None) -> int:
    from i24_calib.calibration import Calibration

    p = argparse.ArgumentParser(prog="i24-label", description=__doc__.split("\n\n")[0])
    p.add_argument("calibration", type=Path, help="calibration folder (either layout)")
    p.add_argument("--camera", required=True, help="camera id, e.g. P10C03")
    p.add_argument("--direction", choices=("eb", "wb"), default="eb",
                   help="the camera-side (default: eb)")
    p.add_argument("--frame", type=Path, required=True, help="the camera's frame (JPEG/PNG)")
    p.add_argument("--out", type=Path, required=True, help="new folder to save into")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on")
    p.add_argument("--port", type=int, default=8025, help="TCP port (0: a free one)")
    args = p.parse_args(argv)
    if not args.frame.is_file():
        raise I24Error(f"{args.frame}: no such frame file")
    if args.out.exists():
        raise I24Error(f"{args.out} exists already: give a new folder for --out")
    session = LabelSession(Calibration.load(args.calibration), args.camera,
                           1 if args.direction == "eb" else -1, args.out)
    try:
        server = LabelServer(session, args.frame, args.host, args.port)
    except OSError as exc:
        raise I24Error(f"cannot serve on {args.host}:{args.port} ({exc})") from None
    print(f"i24-label: labeling {session.side.name} at "
          f"http://{args.host}:{server.server_address[1]}/ (Ctrl-C to stop)", flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli("i24-label", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
