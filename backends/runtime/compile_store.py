"""Compiled answers on disk, so that a restarted `laban serve` answers the compiles it
answered before without waiting for its compile process to warm up.

A compile is a pure function of its request (score or library gesture, robot, format,
seed, rate, duration) and of the code and data that run it. An entry's key is the
SHA-256 of the request and of a **fingerprint** of all of that code and data:

- every file of the installed ``laban`` package (its sources, the gesture library, the
  bundled robots' descriptions and models), by relative path and content, skipping only
  what a compile never reads (``tests/``, ``docs/``, ``benchmarks/``, bytecode caches);
- the name and version of every installed distribution on ``sys.path`` (placo,
  pinocchio, MuJoCo, numpy, example-robot-data, ...: their ``*.dist-info`` folder names);
- the Python version and the machine.

So any change of laban, of a dependency's version or of Python misses every entry: the
store is never asked for an answer that a fresh compile would give differently. Robots
given as a ``robot.toml`` path (``laban studio --robot``) are not stored (their files are
outside the fingerprint). What a dependency's files hold beyond its version (an edited
site-packages) is not seen: ``--no-compile-cache`` (or deleting the folder) covers that.

Entries are files ``KEY`` (the media type, a newline, the body), written atomically; at
most ``max_entries`` are kept (the least recently used go first: a hit touches its file).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import tempfile
import threading
from pathlib import Path

from laban.cachedir import cache_root

__all__ = ["CompileStore", "code_fingerprint", "default_dir"]

# folders of the package a compile never reads
_SKIP_DIRS = frozenset({"tests", "docs", "benchmarks", "__pycache__", ".git", ".venv", ".pytest_cache",
                        ".hypothesis", "build", "dist", "out", "node_modules"})
_FORMAT = "1"  # of the entries' files and of the key


def default_dir() -> Path:
    """``compiled/`` in laban's cache folder (:func:`laban.cachedir.cache_root`)."""
    return cache_root() / "compiled"


def _package_root() -> Path:
    # this file is <package>/backends/runtime/compile_store.py (importing `laban` itself
    # from here would go up a layer: tests/test_layers.py)
    return Path(__file__).resolve().parents[2]


def code_fingerprint(root: Path | None = None, paths: list[str] | None = None) -> str:
    """The SHA-256 (hex) of everything a compile's result depends on besides its request:
    the files under ``root`` (default: the laban package) but those in :data:`_SKIP_DIRS`
    and ``*.pyc``, the ``*.dist-info``/``*.egg-info`` names in ``paths`` (default
    ``sys.path``), the Python version and the machine."""
    root = Path(root) if root is not None else _package_root()
    h = hashlib.sha256(f"laban-compile-store {_FORMAT}\n".encode())
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d not in _SKIP_DIRS and not d.startswith("."))
        for name in sorted(filenames):
            if name.endswith((".pyc", ".pyo")):
                continue
            path = os.path.join(dirpath, name)
            try:
                with open(path, "rb") as f:
                    data = f.read()
            except OSError:  # a dangling link, a file gone meanwhile: part of the state, by name
                data = b"\0unreadable"
            rel = os.path.relpath(path, root).replace(os.sep, "/")
            h.update(f"{rel}\0{len(data)}\0".encode())
            h.update(data)
    dists: set[str] = set()
    for entry in (paths if paths is not None else sys.path):
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        dists.update(n for n in names if n.endswith((".dist-info", ".egg-info")))
    h.update("\n".join(sorted(dists)).encode())
    h.update(f"\n{sys.version}\n{platform.machine()}\n".encode())
    return h.hexdigest()


class CompileStore:
    """``get(request)`` / ``put(request, (body, media_type))`` under ``root``; ``request``
    is a JSON-able tuple (the service's compile key). Thread-safe; a damaged or
    unreadable entry is a miss, a full or read-only disk a store that keeps nothing."""

    def __init__(self, root: str | os.PathLike, max_entries: int = 512, fingerprint: str | None = None) -> None:
        self.root = Path(root)
        self.max_entries = max_entries
        self._fingerprint = fingerprint
        self._lock = threading.Lock()
        self._puts = 0
        self.hits = 0

    def prime(self) -> threading.Thread:
        """Compute the fingerprint on a thread now (reading the package's files, ~10 ms
        of CPU), so the first lookup need not."""
        th = threading.Thread(target=self.fingerprint, name="laban-compile-store", daemon=True)
        th.start()
        return th

    def fingerprint(self) -> str:
        with self._lock:
            if self._fingerprint is None:
                self._fingerprint = code_fingerprint()
            return self._fingerprint

    def key(self, request: tuple) -> str:
        return hashlib.sha256(json.dumps([self.fingerprint(), list(request)]).encode()).hexdigest()

    def get(self, request: tuple) -> tuple[bytes, str] | None:
        path = self.root / self.key(request)
        try:
            with open(path, "rb") as f:
                data = f.read()
            os.utime(path)  # recently used
        except OSError:
            return None
        media, sep, body = data.partition(b"\n")
        if not sep or not media:
            return None
        self.hits += 1
        return body, media.decode()

    def put(self, request: tuple, answer: tuple[bytes, str]) -> None:
        body, media = answer
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=self.root)
            with os.fdopen(fd, "wb") as f:
                f.write(media.encode() + b"\n" + body)
            os.replace(tmp, self.root / self.key(request))
        except OSError:
            return
        with self._lock:
            self._puts += 1
            prune = self._puts % 32 == 1
        if prune:
            self.prune()

    def prune(self) -> int:
        """Delete the least recently used entries beyond ``max_entries``; the number deleted."""
        try:
            entries = [e for e in os.scandir(self.root) if e.is_file() and not e.name.startswith(".")]
        except OSError:
            return 0
        if len(entries) <= self.max_entries:
            return 0
        entries.sort(key=lambda e: e.stat().st_mtime_ns)
        gone = 0
        for e in entries[: len(entries) - self.max_entries]:
            try:
                os.unlink(e.path)
                gone += 1
            except OSError:
                pass
        return gone

    def __repr__(self) -> str:
        return f"CompileStore({str(self.root)!r}, max_entries={self.max_entries})"

