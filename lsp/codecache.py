"""A disk cache for the code that attrs generates while lsprotocol is imported.

Why: ``import lsprotocol.types`` defines about 550 attrs classes, and attrs writes and
compiles the source of each class's ``__init__``/``__eq__``/``__repr__``... at import
time. Python caches the bytecode of modules (``.pyc``), not of code built at run time, so
every server start paid ~45 % of that import in ``compile()`` alone: the largest single
cost between spawning ``laban lsp`` and the first diagnostics.

``compile()`` is a pure function of (source, filename, mode) for one interpreter, so its
results can be kept: during the import, attrs' module-level ``compile`` is shadowed by one
that looks the code object up in a marshal file keyed by a hash of the source and the
filename, compiling (and remembering) only what is not there. The file's name carries the
interpreter's cache tag and a fingerprint (size and mtime) of attrs' and lsprotocol's
source files, so an upgrade starts a new file (read from the files, not from
``importlib.metadata``, whose import alone costs ~25 ms of the start); it is written atomically (temp file + rename) and only when something was missed.
Anything unexpected (no cache directory, a corrupt file, an attrs that no longer calls
``compile`` this way) falls back to the plain import: the cache can make the start
faster, never wrong.
"""

from __future__ import annotations

import builtins
import hashlib
import marshal
import os
import sys
import tempfile
import importlib.util
from pathlib import Path
from types import CodeType, ModuleType

from laban.cachedir import cache_root

__all__ = ["cache_path", "import_lsprotocol_types", "stats"]

_MAGIC = b"laban-attrs-code-1\n"

stats = {"hits": 0, "misses": 0}
"""What the last cached import found: code objects taken from the file / compiled."""


def cache_path() -> Path | None:
    """Where the cache lives for this interpreter and these attrs/lsprotocol files."""
    try:
        stamps = [os.stat(_origin(name)) for name in ("attr._make", "lsprotocol.types")]
    except (OSError, ImportError, ValueError):
        return None
    fingerprint = hashlib.blake2b(repr([(st.st_size, st.st_mtime_ns) for st in stamps]).encode(),
                                  digest_size=8).hexdigest()
    tag = sys.implementation.cache_tag or "nocache"
    return cache_root() / f"lsprotocol-{tag}-{fingerprint}.marshal"


def _origin(module: str) -> str:
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.origin:
        raise ImportError(module)
    return spec.origin


def _load(path: Path) -> dict[bytes, CodeType]:
    try:
        blob = path.read_bytes()
    except OSError:
        return {}
    if not blob.startswith(_MAGIC):
        return {}
    try:
        table = marshal.loads(blob[len(_MAGIC):])
    except (EOFError, ValueError, TypeError):
        return {}
    return table if isinstance(table, dict) else {}


def _store(path: Path, table: dict[bytes, CodeType]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(_MAGIC + marshal.dumps(table))
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only home: the next start compiles again, nothing breaks


def _key(source: str, filename: str, mode: str) -> bytes:
    h = hashlib.blake2b(digest_size=20)
    h.update(mode.encode())
    h.update(b"\0")
    h.update(filename.encode("utf-8", "surrogatepass"))
    h.update(b"\0")
    h.update(source.encode("utf-8", "surrogatepass"))
    return h.digest()


def import_lsprotocol_types(path: Path | None = None) -> ModuleType:
    """Import ``lsprotocol.types`` with attrs' generated code taken from the cache."""
    if "lsprotocol.types" in sys.modules:
        return sys.modules["lsprotocol.types"]
    path = path if path is not None else cache_path()
    try:
        import attr._make as attrs_make
    except ImportError:
        attrs_make = None
    if path is None or attrs_make is None or "compile" in vars(attrs_make):
        import lsprotocol.types as types

        return types
    table = _load(path)
    missed: dict[bytes, CodeType] = {}
    real_compile = builtins.compile

    def cached_compile(source, filename, mode, *args, **kwargs):
        if args or kwargs or not isinstance(source, str) or not isinstance(filename, str):
            return real_compile(source, filename, mode, *args, **kwargs)
        key = _key(source, filename, mode)
        code = table.get(key)
        if code is None:
            code = missed[key] = real_compile(source, filename, mode)
            stats["misses"] += 1
        else:
            stats["hits"] += 1
        return code

    attrs_make.compile = cached_compile  # module global: shadows the builtin for attrs only
    try:
        import lsprotocol.types as types
    finally:
        del attrs_make.compile
    if missed:
        table.update(missed)
        _store(path, table)
    return types
