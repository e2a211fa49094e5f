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
_LIBRARY_SCORE_BOUND = 500  # `use`/`play` of a name not defined here: a library gesture


def expanded_symbols(doc: Any, name: str | None = None) -> tuple[int, Any]:
    """Upper bound of the symbols score ``name`` (default: the first) expands to, and the
    span of the node that contributes most (for the diagnostic)."""
    from laban.lang import ast

    scores = {s.name: s for s in doc.scores}
    if not doc.scores:
        return 0, None
    root = scores.get(name) if name else doc.scores[0]
    if root is None:
        return 0, None
    phrases: dict[str, list[Any]] = {}

    def collect(node: Any) -> None:
        if isinstance(node, ast.Phrase):
            phrases.setdefault(node.name, []).append(node.body)
        for child in _children(node):
            collect(child)

    for s in doc.scores:
        collect(s)
    memo: dict[str, int] = {}
    active: set[str] = set()
    worst: list[Any] = [None, 0]

    def named(n: str) -> int:
        if n in memo:
            return memo[n]
        if n in active:  # a cycle: the resolve pass reports it; count nothing here
            return 0
        active.add(n)
        if n in phrases:
            v = max(size(b) for b in phrases[n])
        elif n in scores:
            v = sum(size(i) for i in scores[n].items)
        else:
            v = _LIBRARY_SCORE_BOUND
        active.discard(n)
        memo[n] = v
        return v

    def size(node: Any) -> int:
        if isinstance(node, ast.Pose):
            return len(node.assigns)
        if isinstance(node, ast.Staff):
            return sum(len(c.entries) for c in node.columns)
        if isinstance(node, ast.Block):
            return sum(size(i) for i in node.items)
        if isinstance(node, ast.Repeat):
            n = max(int(node.count.value), 0)
            inner = size(node.body)
            v = n * inner
            if v > worst[1]:
                worst[0], worst[1] = node.span, v
            return v
        if isinstance(node, (ast.Mirror, ast.Variation)):
            return size(node.body)
        if isinstance(node, ast.Choose):
            return max((size(b) for b in node.alternatives), default=0)
        if isinstance(node, (ast.Play, ast.Use)):
            return named(node.name)
        return 0

    total = sum(size(i) for i in root.items)
    return total, worst[0] if worst[0] is not None else root.span


def _children(node: Any):
    from laban.lang import ast

    if isinstance(node, (ast.Score, ast.Block)):
        yield from node.items
    elif isinstance(node, (ast.Repeat, ast.Mirror, ast.Variation, ast.Phrase)):
        yield node.body
    elif isinstance(node, ast.Choose):
        yield from node.alternatives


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
