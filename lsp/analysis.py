"""One analysis of one document: its AST (when it parses) and every diagnostic of
``laban lint`` for it, computed by the same functions (:func:`laban.lang.lint.lint_document`).

Pure: no LSP types, so it is tested and benchmarked without a server. Never raises: a
document that is too large for live analysis, or that trips a bug in laban, becomes one
diagnostic (LAB-W091, LAB-E091) so the server keeps running.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from laban.lang import ast
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.spans import Span

__all__ = ["Analysis", "analyze", "MAX_LIVE_BYTES"]

MAX_LIVE_BYTES = 2_000_000
"""Documents larger than this are not analysed as you type (a 2 MB score is ~40 000
lines; ``laban lint`` still checks it)."""


@dataclass(frozen=True)
class Analysis:
    text: str
    filename: str
    doc: ast.Document | None
    diagnostics: list[Diagnostic] = field(default_factory=list)

    def local(self) -> list[Diagnostic]:
        """Diagnostics located in this document (or with no location)."""
        return [d for d in self.diagnostics if d.span is None or d.span.file == self.filename]


def analyze(text: str, filename: str, *, library="default", previous: Analysis | None = None) -> Analysis:
    """Parse and lint ``text`` exactly as ``laban lint FILE`` would. ``previous``: the
    analysis of the text before an edit, whose tree is reused when only one statement
    changed (:mod:`laban.lsp.incremental`)."""
    from laban.lang.lint import lint_document
    from laban.lang.parser import parse
    from laban.lsp.incremental import reparse

    if len(text) > MAX_LIVE_BYTES:
        return Analysis(text, filename, None, [Diagnostic(
            "LAB-W091", Severity.WARNING,
            f"document too large for live diagnostics ({len(text):,} characters; the limit is {MAX_LIVE_BYTES:,})",
            Span(filename, 1, 1, 1, 2), f"run `laban lint {filename}` to check it")])
    try:
        doc = None
        if previous is not None and previous.doc is not None and previous.filename == filename:
            doc = reparse(previous.doc, previous.text, text, filename)
        if doc is None:
            doc = parse(text, filename)
    except LabanError as e:
        return Analysis(text, filename, None, list(e.diagnostics))
    except RecursionError:
        return Analysis(text, filename, None, [Diagnostic(
            "LAB-E091", Severity.ERROR, "the document is nested too deeply to analyse", Span(filename, 1, 1, 1, 2))])
    except Exception as e:  # a bug in laban's parser: report it, keep serving
        return Analysis(text, filename, None, [_internal(e, filename)])
    try:
        diags = lint_document(doc, **({} if library == "default" else {"library": library}))
    except LabanError as e:
        diags = list(e.diagnostics)
    except RecursionError:
        diags = [Diagnostic("LAB-E091", Severity.ERROR, "the document is nested too deeply to analyse",
                            Span(filename, 1, 1, 1, 2))]
    except Exception as e:
        diags = [_internal(e, filename)]
    return Analysis(text, filename, doc, diags)


def _internal(e: Exception, filename: str) -> Diagnostic:
    print(f"laban lsp: internal error analysing {filename}: {type(e).__name__}: {e}", file=sys.stderr)
    return Diagnostic("LAB-E091", Severity.ERROR, f"internal error while analysing: {type(e).__name__}: {e} (please report this)",
                      Span(filename, 1, 1, 1, 2))
