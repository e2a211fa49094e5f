"""Diagnostics and the one root error class.

Every finding, from a syntax error to an unreachable pose on a robot, is a
:class:`Diagnostic` with a permanent code, a severity and (when it comes from a score)
the span of the symbol that caused it. ``render`` prints it the way compilers do::

    hello.lab:4:22: LAB-E001 error: unexpected '}'; expected a duration
      pose 500 { head: forward }
                       ^
Codes are permanent: LAB-E0xx syntax, LAB-E1xx validation errors, LAB-W1xx validation
warnings, LAB-L0xx lint rules, LAB-I0xx import/export, ROB-xxxx robot backends,
VER-xxxx verification, ENG-xxxx gesture engine.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Iterable

from laban.lang.spans import Span

__all__ = ["Severity", "Diagnostic", "LabanError", "render", "render_all", "render_from_files", "excerpt"]


class Severity(str, Enum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True)
class Diagnostic:
    """One finding: a permanent code, a severity, a message, where, and a hint."""

    code: str
    severity: Severity
    message: str
    span: Span | None = None
    hint: str | None = None
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def with_span(self, span: Span | None) -> "Diagnostic":
        return replace(self, span=span)

    def to_json(self) -> dict:
        d = {
            "code": self.code,
            "severity": self.severity.value,
            "message": self.message,
            "file": self.span.file if self.span else None,
            "line": self.span.line if self.span else None,
            "col": self.span.col if self.span else None,
        }
        if self.hint:
            d["hint"] = self.hint
        d.update(self.extra)
        return d


class LabanError(Exception):
    """The root error of laban. Carries one or more diagnostics; ``str()`` renders them
    (with source excerpts when ``sources`` maps file names to text)."""

    def __init__(self, diagnostics: Diagnostic | Iterable[Diagnostic], sources: dict[str, str] | None = None):
        diags = [diagnostics] if isinstance(diagnostics, Diagnostic) else list(diagnostics)
        self.diagnostics: list[Diagnostic] = diags
        self.sources: dict[str, str] = dict(sources or {})
        super().__init__(render_all(diags, self.sources))


def excerpt(text: str, line: int, col: int, end_col: int | None = None) -> str:
    """The source line with a caret (or carets) under the span."""
    lines = text.splitlines()
    if not 1 <= line <= len(lines):
        return ""
    src = lines[line - 1].expandtabs(1)
    width = 1 if end_col is None or end_col <= col else end_col - col
    width = max(1, min(width, max(1, len(src) - col + 1)))
    return f"  {src}\n  {' ' * (col - 1)}{'^' * width}"


def render(d: Diagnostic, source: str | None = None) -> str:
    """``file:line:col: CODE severity: message`` plus an excerpt and hint."""
    loc = f"{d.span}: " if d.span else ""
    out = f"{loc}{d.code} {d.severity.value}: {d.message}"
    if d.span and source is not None:
        end_col = d.span.end_col if d.span.end_line == d.span.line else None
        ex = excerpt(source, d.span.line, d.span.col, end_col)
        if ex:
            out += "\n" + ex
    if d.hint:
        out += f"\n  hint: {d.hint}"
    return out


def render_all(diags: Iterable[Diagnostic], sources: dict[str, str] | None = None) -> str:
    sources = sources or {}
    return "\n".join(render(d, sources.get(d.span.file) if d.span else None) for d in diags)


def render_from_files(diags: Iterable[Diagnostic], *, excerpts: bool = True) -> str:
    """Render diagnostics, reading each named source file once for the caret excerpt
    (a file that cannot be read just loses its excerpt)."""
    sources: dict[str, str] = {}
    if excerpts:
        for d in diags:
            f = d.span.file if d.span else None
            if f and f not in sources:
                try:
                    with open(f, encoding="utf-8") as fh:
                        sources[f] = fh.read()
                except (OSError, UnicodeDecodeError):
                    sources[f] = None  # type: ignore[assignment]
    return render_all(diags, {k: v for k, v in sources.items() if v is not None})
