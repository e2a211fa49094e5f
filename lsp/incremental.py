"""Reparse only the statement an edit touched, as you type.

Most keystrokes change one line of one statement (a pose, a staff, a ``use``). When the
edit keeps the number of lines and stays inside one statement that owns its lines, that
statement's lines are parsed again by the same parser (inside a stand-in score, padded
with newlines so every span keeps its line and column) and spliced into the previous
tree; everything else is shared. Anything less certain -- a line added or removed, an
edit across statements, a fragment that does not parse or that parses into something its
place does not accept -- returns None and the caller parses the whole text.

Only the parse is incremental: validation and every lint rule run on the whole spliced
document, so the findings are those of ``laban lint``. tests/test_lsp_incremental.py
checks that on random edits (the spliced tree lints exactly like a full parse).
"""

from __future__ import annotations

from dataclasses import replace

from laban.lang import ast
from laban.lang.errors import LabanError

__all__ = ["reparse"]

_FRAGMENT = "__laban_fragment__"
_BODY = (ast.Pose, ast.Rest, ast.Staff, ast.Play, ast.Use, ast.Repeat, ast.Mirror, ast.Variation, ast.Choose)


def reparse(old: ast.Document, old_text: str, text: str, filename: str) -> ast.Document | None:
    """``text`` parsed by reparsing one statement of ``old`` (the tree of ``old_text``),
    or None when that is not certain to equal a full parse."""
    from laban.lang.parser import parse

    if text == old_text:
        return old
    a_lines, b_lines = old_text.splitlines(keepends=True), text.splitlines(keepends=True)
    if len(a_lines) != len(b_lines) or not a_lines or not old_text.endswith("\n") or not text.endswith("\n"):
        return None
    first = next(i for i, (x, y) in enumerate(zip(a_lines, b_lines)) if x != y) + 1
    last = len(a_lines) - next(i for i, (x, y) in enumerate(zip(reversed(a_lines), reversed(b_lines))) if x != y)
    for k, score in enumerate(old.scores):
        if score.span and score.span.line < first and last < score.span.end_line:
            found = _locate(score.items, first, last, a_lines)
            if found is None:
                return None
            path, node = found
            s = node.span
            fragment = (f"score {_FRAGMENT} {{" + "\n" * (s.line - 1) + "".join(b_lines[s.line - 1:s.end_line]) + "}\n")
            try:
                parsed = parse(fragment, filename)
            except (LabanError, RecursionError):
                return None
            if len(parsed.scores) != 1:
                return None
            items = parsed.scores[0].items
            if len(path) > 1 and not all(isinstance(it, _BODY) for it in items):
                return None  # a block takes body items only; let the full parse say so
            scores = list(old.scores)
            scores[k] = _splice(score, path, items)
            return replace(old, scores=scores, source=text)
    return None


def _owns_lines(node, lines: list[str]) -> bool:
    """``node`` alone occupies its lines (whitespace before it, whitespace or a comment after)."""
    s = node.span
    if s is None or s.line < 2:
        return False
    before = lines[s.line - 1][:s.col - 1]
    after = lines[s.end_line - 1][s.end_col - 1:].strip()
    return not before.strip() and (not after or after.startswith("#"))


def _children(node) -> list[tuple[int, list]] | None:
    """The item lists directly inside ``node`` (index 0 for a body, i for choose's i-th)."""
    if isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)):
        return [(0, node.body.items)]
    if isinstance(node, ast.Choose):
        return [(i, b.items) for i, b in enumerate(node.alternatives)]
    return None


def _locate(items: list, first: int, last: int, lines: list[str]):
    """(path, node): the innermost statement owning lines ``first..last``; ``path`` is a
    list of (item index, child list index) from the score down to it."""
    for i, it in enumerate(items):
        s = it.span
        if s is None or not (s.line <= first and last <= s.end_line):
            continue
        for j, kids in _children(it) or []:
            inner = _locate(kids, first, last, lines)
            if inner is not None:
                path, node = inner
                return [(i, j)] + path, node
        if _owns_lines(it, lines):
            return [(i, None)], it
        return None
    return None


def _splice(node, path: list[tuple[int, int | None]], new_items: list):
    """A copy of ``node`` (a score or a block owner) with the statement at ``path``
    replaced by ``new_items``."""
    (i, j), rest = path[0], path[1:]
    items = node.items if isinstance(node, (ast.Score, ast.Block)) else None
    assert items is not None
    if not rest:
        out = items[:i] + list(new_items) + items[i + 1:]
    else:
        child = items[i]
        out = list(items)
        out[i] = _splice_child(child, j, rest, new_items)
    return replace(node, items=out)


def _splice_child(child, j, rest, new_items):
    if isinstance(child, ast.Choose):
        alts = list(child.alternatives)
        alts[j] = _splice(alts[j], rest, new_items)
        return replace(child, alternatives=alts)
    return replace(child, body=_splice(child.body, rest, new_items))
