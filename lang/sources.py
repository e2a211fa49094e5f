"""Reading score files: the one place a .lab (or an imported score's) file is read.

A file that is not UTF-8 is bad input like any other: a located error (the line and
column of the first byte that does not decode, LAB-E026), never a traceback.

>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "x.lab"
>>> _ = p.write_bytes(b"score x {\\n  pose 500 { head: forward \\xff high }\\n}\\n")
>>> try:
...     read_text(p)
... except Exception as e:
...     print(e.diagnostics[0].code, e.diagnostics[0].span.line, e.diagnostics[0].span.col)
LAB-E026 2 28
"""

from __future__ import annotations

import os
from pathlib import Path

from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.spans import Span

__all__ = ["read_text", "decode", "looks_like_path"]


def decode(data: bytes, filename: str, encoding: str = "utf-8") -> str:
    """``data`` as text; LabanError LAB-E026 at the first byte that does not decode."""
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as e:
        before = data[: e.start]
        line = before.count(b"\n") + 1
        col = len(before[before.rfind(b"\n") + 1:].decode(encoding, errors="replace")) + 1
        span = Span(filename, line, col, line, col + 1)
        raise LabanError(Diagnostic(
            "LAB-E026", Severity.ERROR, f"{filename} is not {encoding.upper().removesuffix('-SIG')} text: byte 0x{data[e.start]:02x} "
            f"at line {line}, column {col} does not decode", span,
            hint="save the file as UTF-8 (e.g. `iconv -f latin1 -t utf-8`)")) from None


def read_text(path: str | Path, encoding: str = "utf-8") -> str:
    """The text of a score file; LabanError LAB-E020 (missing), LAB-E021 (unreadable) or
    LAB-E026 (not ``encoding``, located)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise LabanError(Diagnostic("LAB-E020", Severity.ERROR, f"no such file: {p}")) from None
    except OSError as e:
        raise LabanError(Diagnostic("LAB-E021", Severity.ERROR, f"cannot read {p}: {e}")) from None
    return decode(data, str(path), encoding)


def looks_like_path(s: str, suffix: str) -> bool:
    """The one rule for "is this argument a path?" (a score, a robot description):
    it ends in ``suffix``, has a path separator, or names an existing file or folder."""
    return s.endswith(suffix) or "/" in s or os.sep in s or os.path.exists(s)
