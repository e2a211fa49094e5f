"""Fixes for diagnostics that have an obvious one: text edits computed from the
diagnostic (its code, span and hint) and the source it was found in.

The diagnostics come from the one rule engine (:mod:`laban.lang.lint`, the validator,
the parser); this module only turns a finding into edits, so ``laban lsp`` code actions
(and any future ``laban lint --fix``, which sits in the same top layer) share them. Each fixer returns zero or more
:class:`Fix`; a fixer that cannot find what it needs in the text returns none rather than
guess.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from typing import Callable

from laban.lang.errors import Diagnostic

__all__ = ["Edit", "Fix", "fixes_for", "FIXABLE", "apply_edits"]


@dataclass(frozen=True)
class Edit:
    """Replace the text from (line, col) to (end_line, end_col) -- 1-based lines and
    columns, end exclusive, as in :class:`laban.lang.spans.Span` -- with ``text``."""

    line: int
    col: int
    end_line: int
    end_col: int
    text: str


@dataclass(frozen=True)
class Fix:
    title: str
    edits: tuple[Edit, ...]
    preferred: bool = False


_Fixer = Callable[[Diagnostic, list[str]], list[Fix]]
_FIXERS: dict[str, _Fixer] = {}


def _fixer(code: str):
    def deco(fn: _Fixer) -> _Fixer:
        _FIXERS[code] = fn
        return fn
    return deco


def fixes_for(d: Diagnostic, source: str) -> list[Fix]:
    """The fixes of diagnostic ``d`` found in ``source`` (empty when it has none)."""
    fn = _FIXERS.get(d.code)
    if fn is None or d.span is None:
        return []
    try:
        return fn(d, source.splitlines(keepends=True))
    except (IndexError, ValueError):  # the text moved under the diagnostic: no fix
        return []


def apply_edits(source: str, edits: tuple[Edit, ...] | list[Edit]) -> str:
    """``source`` with ``edits`` applied (non-overlapping; any order)."""
    lines = source.splitlines(keepends=True)
    starts = [0]
    for ln in lines:
        starts.append(starts[-1] + len(ln))

    def offset(line: int, col: int) -> int:
        if line > len(lines):
            return len(source)
        return starts[line - 1] + col - 1

    out = source
    for e in sorted(edits, key=lambda e: (e.line, e.col), reverse=True):
        out = out[:offset(e.line, e.col)] + e.text + out[offset(e.end_line, e.end_col):]
    return out


def _text(lines: list[str], d: Diagnostic) -> str:
    s = d.span
    assert s is not None
    if s.line != s.end_line:
        raise ValueError("multi-line")
    return lines[s.line - 1][s.col - 1:s.end_col - 1]


def _replace(d: Diagnostic, text: str) -> Edit:
    s = d.span
    assert s is not None
    return Edit(s.line, s.col, s.end_line, s.end_col, text)


def _did_you_mean(hint: str | None) -> str | None:
    m = re.search(r"did you mean '([^']+)'", hint or "")
    return m.group(1) if m else None


@_fixer("LAB-L008")
def _place_middle(d: Diagnostic, lines: list[str]) -> list[Fix]:
    if not re.fullmatch(r"place\s+middle", _text(lines, d)):
        return []
    return [Fix("Replace with 'place low' (arm down)", (_replace(d, "place low"),), preferred=True),
            Fix("Replace with 'place high' (arm up)", (_replace(d, "place high"),))]


@_fixer("LAB-L009")
def _unknown_meta(d: Diagnostic, lines: list[str]) -> list[Fix]:
    from laban.compiler.lower import KNOWN_META_KEYS

    s = d.span
    assert s is not None
    m = re.match(r"[A-Za-z_][A-Za-z0-9_]*", lines[s.line - 1][s.col - 1:])
    if not m:
        return []
    close = difflib.get_close_matches(m.group(0), KNOWN_META_KEYS, n=1, cutoff=0.6)
    if not close:
        return []
    return [Fix(f"Rename '{m.group(0)}' to '{close[0]}'",
                (Edit(s.line, s.col, s.line, s.col + len(m.group(0)), close[0]),), preferred=True)]


@_fixer("LAB-L013")
def _no_timing(d: Diagnostic, lines: list[str]) -> list[Fix]:
    s = d.span  # the score's name
    assert s is not None
    row = lines[s.line - 1]
    brace = row.find("{", s.end_col - 1)
    if brace < 0:
        return []
    indent = re.match(r"\s*", row).group(0) + "  "  # type: ignore[union-attr]
    return [Fix("Declare 'timing ms' (the default it already uses)",
                (Edit(s.line, brace + 2, s.line, brace + 2, f"\n{indent}timing ms"),), preferred=True)]


def _remove_node(d: Diagnostic, lines: list[str]) -> Edit:
    """Delete the node at ``d.span``; whole lines when nothing else is on them."""
    s = d.span
    assert s is not None
    before = lines[s.line - 1][:s.col - 1]
    after = lines[s.end_line - 1][s.end_col - 1:]
    if not before.strip() and not after.strip():
        return Edit(s.line, 1, s.end_line + 1, 1, "")
    return Edit(s.line, s.col, s.end_line, s.end_col, "")


@_fixer("LAB-L006")
def _unused_phrase(d: Diagnostic, lines: list[str]) -> list[Fix]:
    m = re.search(r"phrase '([^']+)'", d.message)
    if not m or not lines[d.span.line - 1][d.span.col - 1:].startswith("phrase"):  # type: ignore[union-attr]
        return []
    return [Fix(f"Remove the unused phrase '{m.group(1)}'", (_remove_node(d, lines),))]


@_fixer("LAB-L014")
def _empty_block(d: Diagnostic, lines: list[str]) -> list[Fix]:
    return [Fix("Remove the empty block", (_remove_node(d, lines),))]


@_fixer("LAB-L007")
def _mirror_noop(d: Diagnostic, lines: list[str]) -> list[Fix]:
    """Unwrap: keep the body, drop ``mirror {`` and its ``}``."""
    s = d.span
    assert s is not None
    row = lines[s.line - 1]
    m = re.match(r"mirror\s*\{[ \t]*", row[s.col - 1:])
    last = lines[s.end_line - 1]
    if not m or last[s.end_col - 2] != "}":
        return []
    open_end = s.col + m.end()
    if (s.end_line > s.line + 1 and not row[:s.col - 1].strip() and not row[open_end - 1:].strip()
            and last.strip() == "}"):
        # `mirror {` and `}` on lines of their own: keep the body lines, one level less indented
        cut = len(re.match(r"[ \t]*", lines[s.line]).group(0)) - (s.col - 1)  # type: ignore[union-attr]
        body = [ln[cut:] if cut > 0 and ln[:cut].strip() == "" else ln for ln in lines[s.line:s.end_line - 1]]
        return [Fix("Remove the mirror (it changes nothing)", (Edit(s.line, 1, s.end_line + 1, 1, "".join(body)),))]
    edits = [Edit(s.end_line, s.end_col - 1, s.end_line, s.end_col, ""),
             Edit(s.line, s.col, s.line, open_end, "")]
    if s.end_line == s.line:
        edits = [Edit(s.line, s.col, s.line, s.end_col, row[open_end - 1:s.end_col - 2].rstrip())]
    return [Fix("Remove the mirror (it changes nothing)", tuple(edits))]


@_fixer("LAB-E101")
@_fixer("LAB-E008")
def _did_you_mean_fix(d: Diagnostic, lines: list[str]) -> list[Fix]:
    """Unknown column or direction word: take the hint's closest name."""
    new = _did_you_mean(d.hint)
    s = d.span
    assert s is not None
    if new is None:
        return []
    m = re.match(r"[A-Za-z_][A-Za-z0-9_]*", lines[s.line - 1][s.col - 1:])
    if not m:
        return []
    return [Fix(f"Replace '{m.group(0)}' with '{new}'", (Edit(s.line, s.col, s.line, s.col + len(m.group(0)), new),),
                preferred=True)]


FIXABLE: tuple[str, ...] = tuple(sorted(_FIXERS))
"""The codes that have a fix."""
