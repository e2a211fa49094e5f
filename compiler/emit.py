"""Flat IR -> AST -> .lab text: how importers and ``laban notate`` write scores.

When every symbol of every column starts and ends on shared key times, the score is
written as one ``pose`` line per key time (``hold`` where nothing moves), which is how
a choreographer reads key poses; otherwise as one ``staff`` block, column by column.
Either way, parsing the text back gives the same IR (a property test checks this).
"""

from __future__ import annotations

from fractions import Fraction

from laban.compiler import ir
from laban.lang import ast
from laban.lang.formatter import format_document

__all__ = ["score_to_ast", "score_to_lab", "scores_to_lab"]


def _num(v) -> ast.Number:
    f = Fraction(v)
    return ast.Number(f, str(f))


def _sym(v: ir.Value) -> ast.SymbolSyntax:
    if isinstance(v, ir.Turn):
        return ast.TurnSym(Fraction(repr(float(v.degrees))))
    return ast.DirectionSym(v)


def _meta(meta: ir.Meta) -> list[ast.Meta]:
    out: list[ast.Meta] = []
    for key in ("concept", "source", "license", "author", "description"):
        val = getattr(meta, key)
        if val is not None:
            out.append(ast.Meta(key, [val]))
    if meta.words:
        out.append(ast.Meta("words", list(meta.words)))
    for key, val in meta.extra:
        out.append(ast.Meta(key, [val]))
    return out


def _on_key_times(score: ir.Score) -> list | None:
    bounds = sorted({0} | {s.start for syms in score.columns.values() for s in syms}
                    | {s.end for syms in score.columns.values() for s in syms})
    index = {b: i for i, b in enumerate(bounds)}
    for syms in score.columns.values():
        for s in syms:
            if index[s.end] != index[s.start] + 1:
                return None
    return bounds


def score_to_ast(score: ir.Score, comments: list[str] | None = None) -> ast.Score:
    items: list[ast.ScoreItem] = list(_meta(score.meta))
    tm = score.timing
    items.append(ast.TimingDecl("ms") if tm.unit == "ms" else ast.TimingDecl("beats", _num(tm.tempo_bpm)))
    if score.initial:
        items.append(ast.StartPose([ast.Assign(c, _sym(v)) for c, v in score.initial.items()]))
    bounds = _on_key_times(score)
    if bounds is not None:
        starts = {}
        for col, syms in score.columns.items():
            for s in syms:
                starts.setdefault(s.start, []).append((col, s))
        for a, b in zip(bounds, bounds[1:]):
            moving = starts.get(a, [])
            if moving:
                items.append(ast.Pose(_num(b - a), [ast.Assign(c, _sym(s.value)) for c, s in moving]))
            else:
                items.append(ast.Rest(_num(b - a)))
    else:
        cols = []
        for col, syms in score.columns.items():
            entries, now = [], 0
            for s in syms:
                if s.start > now:
                    entries.append(ast.StaffEntry(ast.HoldSym(), _num(s.start - now)))
                entries.append(ast.StaffEntry(_sym(s.value), _num(s.duration)))
                now = s.end
            cols.append(ast.StaffColumn(col, entries))
        items.append(ast.Staff(cols))
    return ast.Score(score.name, items, comments=list(comments or []))


def _comment_lines(lines: list[str]) -> list[str]:
    return [h if h.startswith("#") else f"# {h}" for h in lines]


def scores_to_lab(scores: list[ir.Score], header: list[str] | None = None,
                  comments: dict[str, list[str]] | None = None) -> str:
    """Several scores in one formatted file; ``header`` comment lines go on top,
    ``comments[name]`` just above score ``name``."""
    comments = comments or {}
    doc = ast.Document([score_to_ast(s, _comment_lines(comments.get(s.name, []))) for s in scores])
    if header and doc.scores:
        doc.scores[0].comments = _comment_lines(header) + doc.scores[0].comments
    return format_document(doc)


def score_to_lab(score: ir.Score, header: list[str] | None = None) -> str:
    return scores_to_lab([score], header)
