"""AST -> canonical .lab text.

Canonical layout: two-space indent; score header (metadata, timing, start) first in a
fixed order, then phrases and the body in the order written; pose columns in staff
order; one pose per line; one staff column per line; numbers in lowest terms; comments
kept where they were (above a statement, at the end of its line, or before a closing
brace); single blank lines between statements kept. Like black, :func:`format_source`
checks its own output: reparsing gives the same AST, and formatting again changes
nothing.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

from laban.lang.columns import COLUMNS
from laban.lang import ast
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.parser import parse

__all__ = ["format_document", "format_source", "canonicalize", "format_number", "format_symbol", "quote"]

INDENT = "  "
_META_ORDER = ("concept", "words", "source", "license", "author", "description")


def format_number(v: Fraction) -> str:
    """Integers as integers, finite decimals as decimals, other rationals as a/b."""
    if v.denominator == 1:
        return str(v.numerator)
    d = v.denominator
    while d % 2 == 0:
        d //= 2
    while d % 5 == 0:
        d //= 5
    if d == 1:
        digits = 0
        while (v * 10**digits).denominator != 1:
            digits += 1
        return f"{float(v):.{digits}f}" if digits <= 15 else f"{v.numerator}/{v.denominator}"
    return f"{v.numerator}/{v.denominator}"


def quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t") + '"'


def format_symbol(sym: ast.SymbolSyntax) -> str:
    if isinstance(sym, ast.DirectionSym):
        return str(sym.direction)
    if isinstance(sym, ast.HoldSym):
        return "hold"
    deg = sym.degrees
    if deg == 0:
        return "turn 0"
    return f"turn {'left' if deg > 0 else 'right'} {format_number(abs(deg))}"


def _col_key(name: str) -> tuple[int, str]:
    return (COLUMNS.index(name) if name in COLUMNS else len(COLUMNS), name)


def _assigns(assigns: list[ast.Assign]) -> str:
    return ", ".join(f"{a.column}: {format_symbol(a.symbol)}" for a in assigns)


def _meta_value(v: str | ast.Number, key: str) -> str:
    if isinstance(v, ast.Number):
        return format_number(v.value)
    if key == "concept" and v.isidentifier():
        return v
    return quote(v)


class _Writer:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def comments(self, node: ast.Node, depth: int) -> None:
        for c in node.comments:
            self.lines.append(INDENT * depth + c)

    def line(self, node: ast.Node | None, depth: int, text: str) -> None:
        trailing = f"  {node.trailing}" if node is not None and node.trailing else ""
        self.lines.append(INDENT * depth + text + trailing)

    def blank(self) -> None:
        if self.lines and self.lines[-1] != "":
            self.lines.append("")

    def footer(self, comments: list[str], depth: int) -> None:
        for c in comments:
            self.lines.append(INDENT * depth + c)


def format_document(doc: ast.Document) -> str:
    if not is_canonical(doc):
        doc = canonicalize(doc)
    w = _Writer()
    for i, s in enumerate(doc.scores):
        if i:
            w.blank()
        _score(w, s)
    if doc.footer:
        if w.lines:
            w.blank()
        w.footer(doc.footer, 0)
    return "\n".join(w.lines) + "\n" if w.lines else ""


def _header_key(it: ast.ScoreItem) -> tuple[int, int]:
    if isinstance(it, ast.Meta):
        return (0, _META_ORDER.index(it.key) if it.key in _META_ORDER else len(_META_ORDER))
    if isinstance(it, ast.TimingDecl):
        return (1, 0)
    return (2, 0)


_HEADER = (ast.Meta, ast.TimingDecl, ast.StartPose)


def canonicalize(doc: ast.Document) -> ast.Document:
    """The document in canonical order (header first, columns in staff order). The
    formatter prints this; "same AST after reparsing" means equal to this."""
    # Copy only the nodes whose child lists change order; leaves are shared, unchanged.
    return replace(doc, scores=[_canon_score(s) for s in doc.scores], comments=list(doc.comments))


def is_canonical(doc: ast.Document) -> bool:
    """``doc == canonicalize(doc)``, without building the copy: every list that
    canonicalize sorts is in order already (a stable sort leaves a list in order as it is,
    and two items of different keys are never equal: the key is part of the item)."""
    return all(_canon_score_ok(s) for s in doc.scores)


def _in_order(items: list, key) -> bool:
    keys = [key(it) for it in items]
    return all(a <= b for a, b in zip(keys, keys[1:]))


def _canon_score_ok(s: ast.Score) -> bool:
    n = 0
    for it in s.items:
        if not isinstance(it, _HEADER):
            break
        n += 1
    if any(isinstance(it, _HEADER) for it in s.items[n:]) or not _in_order(s.items[:n], _header_key):
        return False
    return all(_canon_ok(it) for it in s.items)


def _assign_key(a) -> tuple[int, str]:
    return _col_key(a.column)


def _canon_ok(node) -> bool:
    if isinstance(node, (ast.Pose, ast.StartPose)):
        return _in_order(node.assigns, _assign_key)
    if isinstance(node, ast.Staff):
        return _in_order(node.columns, _assign_key)
    if isinstance(node, ast.Block):
        return all(_canon_ok(it) for it in node.items)
    if isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)):
        return _canon_ok(node.body)
    if isinstance(node, ast.Choose):
        return all(_canon_ok(b) for b in node.alternatives)
    return True


def _canon_score(s: ast.Score) -> ast.Score:
    header = sorted((it for it in s.items if isinstance(it, _HEADER)), key=_header_key)
    items = header + [it for it in s.items if not isinstance(it, _HEADER)]
    return replace(s, items=[_canon(it) for it in items])


def _canon(node):
    if isinstance(node, (ast.Pose, ast.StartPose)):
        return replace(node, assigns=sorted(node.assigns, key=lambda a: _col_key(a.column)))
    if isinstance(node, ast.Staff):
        return replace(node, columns=sorted(node.columns, key=lambda c: _col_key(c.column)))
    if isinstance(node, ast.Block):
        return replace(node, items=[_canon(it) for it in node.items])
    if isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)):
        return replace(node, body=_canon(node.body))
    if isinstance(node, ast.Choose):
        return replace(node, alternatives=[_canon(b) for b in node.alternatives])
    return node


def _score(w: _Writer, s: ast.Score) -> None:
    w.comments(s, 0)
    w.line(None, 0, f"score {s.name} {{" + _opener(s))
    header = [it for it in s.items if isinstance(it, _HEADER)]
    rest = [it for it in s.items if not isinstance(it, _HEADER)]
    for it in header:
        _item(w, it, 1, first=True)
    for j, it in enumerate(rest):
        if header and j == 0 or it.blank_before and j > 0:
            w.blank()
        _item(w, it, 1)
    w.footer(s.footer, 1)
    w.line(s, 0, "}")


def _block(w: _Writer, b: ast.Block, depth: int, opener: str, node: ast.Node, closer_suffix: str = "") -> None:
    if not b.items and not b.footer and not b.opener:
        w.line(node if not closer_suffix else None, depth, f"{opener} {{}}{closer_suffix}")
        return
    w.line(None, depth, f"{opener} {{" + _opener(b))
    _block_body(w, b, depth + 1)
    w.line(node if not closer_suffix else None, depth, "}" + closer_suffix)


def _block_body(w: _Writer, b: ast.Block, depth: int) -> None:
    """A block's statements (single blank lines kept) and its closing comments."""
    for j, it in enumerate(b.items):
        if it.blank_before and j > 0:
            w.blank()
        _item(w, it, depth)
    w.footer(b.footer, depth)


def _item(w: _Writer, it, depth: int, first: bool = False) -> None:
    w.comments(it, depth)
    if isinstance(it, ast.Meta):
        w.line(it, depth, f"{it.key} " + ", ".join(_meta_value(v, it.key) for v in it.values))
    elif isinstance(it, ast.TimingDecl):
        w.line(it, depth, "timing ms" if it.unit == "ms" else f"timing beats {format_number(it.tempo.value) if it.tempo else ''}".rstrip())
    elif isinstance(it, ast.StartPose):
        w.line(it, depth, f"start {{ {_assigns(it.assigns)} }}" if it.assigns else "start {}")
    elif isinstance(it, ast.Pose):
        body = f" {_assigns(it.assigns)} " if it.assigns else ""
        w.line(it, depth, f"pose {format_number(it.duration.value)} {{{body}}}")
    elif isinstance(it, ast.Rest):
        w.line(it, depth, f"hold {format_number(it.duration.value)}")
    elif isinstance(it, ast.Staff):
        w.line(None, depth, "staff {" + _opener(it))
        for c in it.columns:
            w.comments(c, depth + 1)
            entries = ", ".join(_entry(e) for e in c.entries)
            w.line(c, depth + 1, f"{c.column}: {entries}")
        w.footer(it.footer, depth + 1)
        w.line(it, depth, "}")
    elif isinstance(it, ast.Play):
        w.line(it, depth, f"play {it.name}")
    elif isinstance(it, ast.Use):
        w.line(it, depth, f"use {it.name}")
    elif isinstance(it, ast.Repeat):
        _block(w, it.body, depth, f"repeat {format_number(it.count.value)}", it)
    elif isinstance(it, ast.Mirror):
        _block(w, it.body, depth, "mirror", it)
    elif isinstance(it, ast.Variation):
        opts = []
        if it.jitter is not None:
            opts.append(f"jitter {format_number(it.jitter.value)}%")
        if it.amplitude is not None:
            opts.append(f"amplitude {format_number(it.amplitude.value)}")
        _block(w, it.body, depth, " ".join(["variation", *opts]), it)
    elif isinstance(it, ast.Choose):
        _choose(w, it, depth)
    elif isinstance(it, ast.Phrase):
        _block(w, it.body, depth, f"phrase {it.name}", it)
    else:  # pragma: no cover - the parser produces nothing else
        raise TypeError(type(it).__name__)


def _opener(node) -> str:
    return f"  {node.opener}" if getattr(node, "opener", None) else ""


def _entry(e: ast.StaffEntry) -> str:
    at = f"@{format_number(e.at.value)} " if e.at is not None else ""
    return f"{at}{format_symbol(e.symbol)} {format_number(e.duration.value)}"


def _choose(w: _Writer, it: ast.Choose, depth: int) -> None:
    n = len(it.alternatives)
    for i, b in enumerate(it.alternatives):
        opener = "choose" if i == 0 else "} or"
        last = i == n - 1
        # Alternatives chain: `choose {` ... `} or {` ... `}`
        w.line(None, depth, f"{opener} {{" + _opener(b))
        _block_body(w, b, depth + 1)
        if last:
            w.line(it, depth, "}")


def format_source(text: str, filename: str = "<string>") -> str:
    """Format .lab text; raises :class:`LabanError` on a syntax error, or (LAB-E090) if
    the formatter would change the meaning or is not idempotent (a bug in laban)."""
    doc = parse(text, filename)
    out = format_document(doc)
    if out == text:
        # already formatted (every file of `fmt --check` on a clean tree): reparsing the
        # output would parse the same text again; parsing and formatting are pure, so the
        # checks below reduce to this one
        again_ok = is_canonical(doc)  # = (doc == canonicalize(doc))
    else:
        again = parse(out, filename)
        again_ok = again == canonicalize(doc) and format_document(again) == out
    if not again_ok:
        raise LabanError(Diagnostic("LAB-E090", Severity.ERROR,
                                    f"{filename}: formatting would change the score; file left as it is (please report this)"))
    return out
