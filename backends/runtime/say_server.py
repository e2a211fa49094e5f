"""The edge's own local endpoint: ``POST /v1/say {"text", "word_times"?}`` (stdlib HTTP).

A dialogue manager on the robot's computer posts each sentence; the reply (the
performance: gesture, schedule, diagnostics) comes back as soon as the gesture is
compiled, and one player thread performs the sentences in order. Bad requests get the
same JSON errors as `laban serve`.
"""

from __future__ import annotations

import json
import queue
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from laban.lang.errors import LabanError

from .wire import error_body

__all__ = ["SayServer"]

MAX_BODY = 64 * 1024
QUEUE_SIZE = 64  # sentences waiting for the player; beyond, 503


class _Handler(BaseHTTPRequestHandler):
    """One request; ``self.server.say`` is the :class:`SayServer`."""

    protocol_version = "HTTP/1.1"

    def log_message(self, fmt: str, *args: Any) -> None:  # quiet: the edge logs performances
        pass

    def _reply(self, status: int, body: dict) -> None:
        data = json.dumps(body).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def do_GET(self) -> None:
        say = self.server.say
        if self.path == "/healthz":
            self._reply(200, {"status": "ok", "robot": say.runtime.robot.name, "queued": say.queue.qsize()})
        else:
            self._reply(404, error_body("RUN-H404", "Not Found", None))

    def _request(self) -> dict | None:
        """The body as a ``{"text", "word_times"?}`` object, or None after an error reply."""
        try:
            n = int(self.headers.get("Content-Length", "0"))
        except ValueError:
            n = -1
        if n < 0 or n > MAX_BODY:
            self.close_connection = True
            return self._reply(413, error_body("RUN-E101", f"request body over the limit of {MAX_BODY} bytes", "body"))
        try:
            req = json.loads(self.rfile.read(n) or b"null")
        except ValueError as e:
            return self._reply(422, error_body("RUN-E100", f"request body is not valid JSON: {e}", "body"))
        if not isinstance(req, dict):
            return self._reply(422, error_body("RUN-E100", "request body must be a JSON object", "body"))
        unknown = sorted(set(req) - {"text", "word_times"})
        if unknown:
            return self._reply(422, error_body("RUN-E100", f"unknown field {unknown[0]!r}", unknown[0]))
        if not isinstance(req.get("text"), str):
            return self._reply(422, error_body("RUN-E100", "text: a string is required", "text"))
        return req

    def do_POST(self) -> None:
        if self.path != "/v1/say":
            return self._reply(404, error_body("RUN-H404", "Not Found", None))
        req = self._request()
        if req is None:
            return None
        say = self.server.say
        try:
            p = say.runtime.perform(req["text"], word_times=req.get("word_times"))
        except LabanError as e:
            d = e.diagnostics[0] if e.diagnostics else None
            field = "word_times" if d is not None and d.code == "RUN-E002" else "text"
            return self._reply(422, error_body(d.code if d else "RUN-E100", d.message if d else str(e), field,
                                               e.diagnostics))
        try:
            say.queue.put_nowait(p)
        except queue.Full:
            return self._reply(503, error_body("RUN-E104", f"the robot is busy: {QUEUE_SIZE} sentences queued", None))
        self._reply(200, {"queued": True, **p.to_json()})


class SayServer:
    """``SayServer(runtime, driver, port=8701).serve_forever()``; ``port=0`` picks a free
    port (``.port`` tells which)."""

    def __init__(self, runtime: Any, driver: Any, host: str = "127.0.0.1", port: int = 8701,
                 on_performance: Any = None) -> None:
        self.runtime, self.driver = runtime, driver
        self.on_performance = on_performance
        self.queue: "queue.Queue[Any]" = queue.Queue(maxsize=QUEUE_SIZE)
        self.played: list[Any] = []
        self.httpd = ThreadingHTTPServer((host, port), _Handler)
        self.httpd.say = self
        self.httpd.daemon_threads = True
        self.port = self.httpd.server_address[1]
        self._player = threading.Thread(target=self._play_loop, name="laban-player", daemon=True)
        self._player.start()

    def _play_loop(self) -> None:
        while True:
            p = self.queue.get()
            if p is None:
                return
            try:
                self.runtime.play(p, self.driver)
                self.played.append(p)
                if self.on_performance is not None:
                    self.on_performance(p)
            except LabanError as e:  # refused by the limit check: never reaches the robot
                if self.on_performance is not None:
                    self.on_performance(e)
            finally:
                self.queue.task_done()

    def serve_forever(self) -> None:
        self.httpd.serve_forever(poll_interval=0.2)

    def shutdown(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.queue.put(None)
