"""Size limits for scores that come over the network.

A few bytes of ``.lab`` can ask for millions of symbols (``repeat 1000000000 { ... }``)
or hours of motion (``pose 999999999 { ... }``). The service and the edge refuse those
*before* building them: :func:`check_source` parses the text (fast, bounded by the body
size) and bounds the expanded symbol count from the syntax tree; :func:`check_score`
bounds the built score's duration. Both raise LabanError RUN-E02x with the span.
"""

from __future__ import annotations

from typing import Any

from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["MAX_SYMBOLS", "MAX_DURATION", "MAX_SAMPLES", "check_source", "check_score", "expanded_symbols"]

MAX_SYMBOLS = 2000  # symbols after repeat expansion (a library gesture has < 100)
MAX_DURATION = 120.0  # [s] of motion
MAX_SAMPLES = 60000  # trajectory samples (duration x rate)
_LIBRARY_SCORE_BOUND = 500  # `use` of a score not defined here: a library gesture


def expanded_symbols(doc: Any, name: str | None = None) -> tuple[int, Any]:
    """Upper bound of the symbols score ``name`` (default: the first) expands to, and the
    span of the node that contributes most (for the diagnostic): the compiler's
    :func:`~laban.compiler.passes.size.expanded_size` on the lowered scores of ``doc``, a
    ``use`` of a score not in ``doc`` (a library gesture) counted as
    ``_LIBRARY_SCORE_BOUND`` symbols."""
    from laban.compiler.lower import lower_score
    from laban.compiler.passes.context import PassContext
    from laban.compiler.passes.size import expanded_size

    first: dict[str, Any] = {}
    for s in doc.scores:
        first.setdefault(s.name, s)
    root = first.get(name) if name else (doc.scores[0] if doc.scores else None)
    if root is None:
        return 0, None
    trees: dict[str, Any] = {}

    def lookup(n: str) -> Any:
        if n not in trees and n in first:
            trees[n] = lower_score(first[n])[0]
        return trees.get(n)

    total, culprit = expanded_size(lookup(root.name), PassContext(seed=None, lookup=lookup),
                                   unknown_score=_LIBRARY_SCORE_BOUND)
    return total, getattr(culprit, "span", None) or root.span


def check_source(text: str, filename: str = "<request>", name: str | None = None) -> Any:
    """Parse ``text`` and refuse it when it expands past :data:`MAX_SYMBOLS`. Returns the
    parsed document. Syntax errors raise the parser's LabanError (with line and col)."""
    from laban.lang.parser import parse

    doc = parse(text, filename)
    n, span = expanded_symbols(doc, name)
    if n > MAX_SYMBOLS:
        raise LabanError(Diagnostic("RUN-E020", Severity.ERROR,
                                    f"score expands to {n} symbols; the runtime accepts at most {MAX_SYMBOLS}",
                                    span, "lower the repeat counts"), {filename: text})
    return doc


def check_score(score: Any, *, rate: float = 50.0, target_duration: float | None = None) -> None:
    """Refuse a built score longer than :data:`MAX_DURATION` or with more trajectory
    samples than :data:`MAX_SAMPLES` at ``rate``."""
    dur = score.timing.to_seconds(score.duration) if target_duration is None else float(target_duration)
    n = sum(len(v) for v in score.columns.values())
    if n > MAX_SYMBOLS:
        raise LabanError(Diagnostic("RUN-E020", Severity.ERROR,
                                    f"score has {n} symbols; the runtime accepts at most {MAX_SYMBOLS}", score.span))
    if dur > MAX_DURATION:
        raise LabanError(Diagnostic("RUN-E021", Severity.ERROR,
                                    f"score lasts {dur:.1f} s; the runtime accepts at most {MAX_DURATION:g} s", score.span,
                                    "shorten the durations (ms) or raise the tempo"))
    if dur * rate > MAX_SAMPLES:
        raise LabanError(Diagnostic("RUN-E022", Severity.ERROR,
                                    f"{dur:.1f} s at {rate:g} Hz is {dur * rate:.0f} samples; at most {MAX_SAMPLES}",
                                    score.span, "lower the rate"))
