"""The door of `laban serve`: a pure ASGI middleware in front of the FastAPI app.

In order, for every HTTP request:

1. **token** (when one is set): ``Authorization: Bearer TOKEN`` compared in constant time
   (``hmac.compare_digest``), on every path but the public ones (``/healthz`` and the
   documentation's static pages); 401 with ``WWW-Authenticate: Bearer`` otherwise. The
   token is never logged nor echoed.
2. **size**: a ``Content-Length`` over the limit is a 413 before any byte is read;
   streamed bodies are counted as they arrive (413 as soon as they pass it).
3. **media type**: a JSON-body route gets ``application/json`` or a 415.
4. **slow clients**: the whole body must arrive within ``body_timeout`` [s] (408, and
   the connection is closed), so a client trickling bytes holds nothing for long; a
   slow client costs the event loop nothing while it waits.
5. **timeout**: the handler must start its answer within ``timeout`` [s]; otherwise 503
   with ``Retry-After``.

Every answer past the token check carries ``Server-Timing: app;dur=MS``: the
milliseconds from the request reaching the guard to its answer starting (the W3C
header browsers' developer tools show; benchmarks/bench_serve.py splits a client's
latency with it into the service's time and the wait before it). Both deadlines are
``asyncio.timeout`` scopes on the request's own task (``wait_for`` would start a task
per deadline, two per request).

Every refusal has the error model of ``runtime.contract``.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import time
from dataclasses import dataclass, field
from typing import Any, Awaitable, Callable

from .wire import error_body

__all__ = ["GuardConfig", "guard"]

ASGIApp = Callable[[dict, Callable[[], Awaitable[dict]], Callable[[dict], Awaitable[None]]], Awaitable[None]]


@dataclass(frozen=True)
class GuardConfig:
    """``max_body`` [bytes]; ``timeout`` [s] to start an answer; ``body_timeout`` [s] to
    receive a body; ``token``: the bearer token (None: no authentication); ``public``:
    paths (exact) and prefixes (ending in ``/``) open without a token; ``json_routes``:
    (METHOD, path) pairs whose body must be JSON."""

    max_body: int = 64 * 1024
    timeout: float = 10.0
    body_timeout: float = 5.0
    token: str | None = None
    public: frozenset[str] = frozenset({"/healthz"})
    json_routes: frozenset[tuple[str, str]] = field(default_factory=frozenset)


async def send_error(send: Callable[[dict], Awaitable[None]], status: int, body: dict,
                     headers: list[tuple[bytes, bytes]] = (), close: bool = False) -> None:
    data = json.dumps(body).encode()
    hs = [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode()), *headers]
    if close:
        hs.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": hs})
    await send({"type": "http.response.body", "body": data})


def _is_public(path: str, public: frozenset[str]) -> bool:
    return path in public or any(p.endswith("/") and path.startswith(p) for p in public)


def _bearer(headers: list[tuple[bytes, bytes]]) -> bytes | None:
    for k, v in headers:
        if k == b"authorization":
            scheme, _, cred = v.strip().partition(b" ")
            return cred.strip() if scheme.lower() == b"bearer" else None
    return None


def _is_json(media: bytes) -> bool:
    m = media.split(b";", 1)[0].strip().lower()
    return m == b"application/json" or (m.startswith(b"application/") and m.endswith(b"+json"))


def _length_and_media(headers: Any) -> tuple[int | None, bytes | None]:
    """The declared ``Content-Length`` (-1 when it is not a number) and ``Content-Type``."""
    length, media = None, None
    for k, v in headers:
        if k == b"content-length":
            try:
                length = int(v)
            except ValueError:
                length = -1
        elif k == b"content-type":
            media = v
    return length, media


def guard(app: ASGIApp, cfg: GuardConfig) -> ASGIApp:
    """``app`` behind the checks of the module docstring."""
    token = cfg.token.encode() if cfg.token else None
    unauthorized = error_body("RUN-E106", "this service needs `Authorization: Bearer TOKEN`", "Authorization")
    wrong = error_body("RUN-E106", "the bearer token is not the service's", "Authorization")
    challenge = [(b"www-authenticate", b'Bearer realm="laban"')]

    async def guarded(scope: dict, receive: Callable[[], Awaitable[dict]], send: Callable[[dict], Awaitable[None]]) -> None:
        if scope["type"] != "http":
            return await app(scope, receive, send)
        t0 = time.perf_counter()
        headers = scope.get("headers", ())
        if token is not None and not _is_public(scope["path"], cfg.public):
            given = _bearer(headers)
            if given is None or not hmac.compare_digest(given, token):
                return await send_error(send, 401, unauthorized if given is None else wrong, challenge)
        length, media = _length_and_media(headers)
        if length is not None and (length < 0 or length > cfg.max_body):
            return await send_error(send, 413, error_body(
                "RUN-E101", f"request body is {length if length >= 0 else 'of no valid'} bytes; the limit is "
                            f"{cfg.max_body}", "body"), close=True)
        if (scope["method"], scope["path"]) in cfg.json_routes and media is not None and not _is_json(media):
            return await send_error(send, 415, error_body(
                "RUN-E108", f"the body must be application/json, not {media.decode('latin-1')[:60]!r}", "body"),
                close=True)
        try:
            async with asyncio.timeout(cfg.body_timeout):
                body = await _read_body(receive, cfg.max_body)
        except TimeoutError:
            return await send_error(send, 408, error_body(
                "RUN-E107", f"the request body did not arrive within {cfg.body_timeout:g} s", "body"), close=True)
        except _TooLarge:
            return await send_error(send, 413, error_body(
                "RUN-E101", f"request body over the limit of {cfg.max_body} bytes", "body"), close=True)
        if body is None:
            return  # the client went away
        await _answer_in_time(app, scope, body, receive, send, cfg.timeout, t0)

    return guarded


async def _answer_in_time(app: ASGIApp, scope: dict, body: bytes, receive: Callable[[], Awaitable[dict]],
                          send: Callable[[dict], Awaitable[None]], timeout: float, t0: float) -> None:
    """Run ``app`` on the already read ``body``; a 503 with ``Retry-After`` if it has not
    started its answer within ``timeout`` [s]. The answer says its time since ``t0``
    (``time.perf_counter``) in ``Server-Timing``."""
    replay_receive = replay(body, receive)
    started = False

    async def tracking_send(msg: dict) -> None:
        nonlocal started
        if msg["type"] == "http.response.start":
            started = True
            msg = {**msg, "headers": [*msg.get("headers", ()), _timing(t0)]}
        await send(msg)

    try:
        async with asyncio.timeout(timeout):
            await app(scope, replay_receive, tracking_send)
    except TimeoutError:
        if not started:
            retry = str(max(1, round(timeout))).encode()
            await send_error(send, 503, error_body("RUN-E102", f"request took longer than {timeout:g} s", None),
                             [(b"retry-after", retry), _timing(t0)])


def replay(body: bytes, receive: Callable[[], Awaitable[dict]]) -> Callable[[], Awaitable[dict]]:
    """An ASGI ``receive`` that gives the already read ``body`` as the request's one
    message, then whatever ``receive`` gives (a disconnect)."""
    sent = False

    async def again() -> dict:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return again


def _timing(t0: float) -> tuple[bytes, bytes]:
    return b"server-timing", b"app;dur=%.3f" % ((time.perf_counter() - t0) * 1000)


class _TooLarge(Exception):
    pass


async def _read_body(receive: Callable[[], Awaitable[dict]], limit: int) -> bytes | None:
    """The whole body (at most ``limit`` bytes, chunked or not); None if the client left."""
    chunks, seen = [], 0
    while True:
        msg = await receive()
        if msg["type"] != "http.request":
            return None
        chunk = msg.get("body", b"")
        seen += len(chunk)
        if seen > limit:
            raise _TooLarge
        chunks.append(chunk)
        if not msg.get("more_body", False):
            return b"".join(chunks)
