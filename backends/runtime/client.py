"""A small HTTP client for `laban serve` (stdlib only: the edge needs no HTTP library).

One persistent keep-alive connection, a hard timeout per request; every failure (refused,
timeout, 5xx, malformed reply) is one exception, :class:`ServerUnavailable`, so the edge
has one place to fall back to its local engine.
"""

from __future__ import annotations

import http.client
import json
import socket
import threading
from typing import Any
from urllib.parse import urlsplit

__all__ = ["GestureClient", "ServerUnavailable", "ServerRejected", "ScoreNotBuilt"]


class ServerUnavailable(Exception):
    """The server did not give a usable answer (timeout, refused, 5xx, bad JSON)."""


class ServerRejected(ServerUnavailable):
    """The server answered 4xx: the request itself is bad (retrying will not help)."""

    def __init__(self, status: int, body: Any):
        self.status, self.body = status, body
        super().__init__(f"server rejected the request ({status}): {body}")


class ScoreNotBuilt(Exception):
    """``/v1/compile`` answered ``{"built": false, "error": {...}}``: the request was good,
    the score does not build. ``error``: code, message, field, line, col, hint, diagnostics."""

    def __init__(self, error: dict[str, Any]):
        self.error = error
        where = f" (line {error['line']}, col {error['col']})" if error.get("line") is not None else ""
        super().__init__(f"{error.get('code')}: {error.get('message')}{where}")


class GestureClient:
    """``GestureClient("http://127.0.0.1:8700", timeout=0.3, token=None).gesture("Hello")``.

    ``token``: sent as ``Authorization: Bearer`` (``laban serve --token-file``); it is
    kept out of the client's repr and of every message it raises."""

    def __init__(self, url: str, timeout: float = 0.3, token: str | None = None) -> None:
        u = urlsplit(url if "://" in url else "http://" + url)
        if u.scheme not in ("http", "https") or not u.hostname:
            raise ValueError(f"server URL must be http://HOST[:PORT], got {url!r}")
        self.url, self.timeout = url, float(timeout)
        self._scheme, self._host = u.scheme, u.hostname
        self._port = u.port or (443 if u.scheme == "https" else 80)
        self._prefix = u.path.rstrip("/")
        self._conn: http.client.HTTPConnection | None = None
        self._lock = threading.Lock()
        self._headers = {"Content-Type": "application/json", "Accept": "application/json"}
        if token:
            self._headers["Authorization"] = f"Bearer {token.strip()}"

    def __repr__(self) -> str:
        return f"GestureClient({self.url!r}, timeout={self.timeout:g}{', token=<set>' if 'Authorization' in self._headers else ''})"

    def _connection(self) -> http.client.HTTPConnection:
        if self._conn is None:
            cls = http.client.HTTPSConnection if self._scheme == "https" else http.client.HTTPConnection
            self._conn = cls(self._host, self._port, timeout=self.timeout)
        return self._conn

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    def request(self, method: str, path: str, body: Any = None) -> Any:
        data = None if body is None else json.dumps(body).encode()
        headers = self._headers
        with self._lock:
            for attempt in (0, 1):  # a kept-alive connection the server closed: reconnect once
                conn = self._connection()
                try:
                    conn.request(method, self._prefix + path, body=data, headers=headers)
                    resp = conn.getresponse()
                    raw = resp.read()
                    status = resp.status
                    break
                except (socket.timeout, TimeoutError) as e:
                    self._drop()
                    raise ServerUnavailable(f"no answer from {self.url} within {self.timeout:g} s") from e
                except (http.client.HTTPException, OSError) as e:
                    self._drop()
                    if attempt:
                        raise ServerUnavailable(f"cannot reach {self.url}: {e}") from e
        try:
            payload = json.loads(raw) if raw else None
        except ValueError as e:
            raise ServerUnavailable(f"{self.url}{path} answered {status} with non-JSON") from e
        if status == 401:
            raise ServerRejected(status, f"{self.url} refused the token" if "Authorization" in self._headers
                                 else f"{self.url} needs a token (--token-file or $LABAN_TOKEN)")
        if 400 <= status < 500:
            raise ServerRejected(status, payload)
        if status != 200:
            raise ServerUnavailable(f"{self.url}{path} answered {status}")
        return payload

    def _drop(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def gesture(self, text: str, seed: int | None = None) -> dict[str, Any]:
        """``POST /v1/gesture``; the reply checked for the fields the edge uses."""
        body: dict[str, Any] = {"text": text}
        if seed is not None:
            body["seed"] = seed
        reply = self.request("POST", "/v1/gesture", body)
        if not isinstance(reply, dict):
            raise ServerUnavailable("gesture reply is not a JSON object")
        for key, types in (("concept", str), ("gesture", str), ("score_lab", str), ("trigger_word", (str, type(None)))):
            if not isinstance(reply.get(key), types):
                raise ServerUnavailable(f"gesture reply has no valid {key!r}")
        return reply

    def compile(self, *, score_lab: str | None = None, gesture: str | None = None, **options: Any) -> dict[str, Any]:
        """``POST /v1/compile`` with exactly one of ``score_lab`` and ``gesture`` (``options``:
        robot, format ``json``/``naoqi``, seed, rate, duration): the trajectory's JSON, or
        :class:`ScoreNotBuilt` with the score's diagnostics."""
        if (score_lab is None) == (gesture is None):
            raise ValueError("give exactly one of score_lab and gesture")
        if options.get("format", "json") not in ("json", "naoqi"):
            raise ValueError("this client reads JSON: format 'json' or 'naoqi'")
        body: dict[str, Any] = {"score_lab": score_lab} if score_lab is not None else {"gesture": gesture}
        reply = self.request("POST", "/v1/compile", {**body, **options})
        if not isinstance(reply, dict):
            raise ServerUnavailable("compile reply is not a JSON object")
        if reply.get("built") is False:
            raise ScoreNotBuilt(reply.get("error") or {})
        return reply
