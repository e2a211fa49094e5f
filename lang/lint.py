"""Score-level lint rules: one small class per rule, permanent codes, a one-line
rationale each. Rules see the AST (for spans, phrases, metadata) and the flat IR of the
score as written (for time and geometry).

Suppress a rule on one statement with a comment on its line or just above it:
``# lint: ignore LAB-L001`` (several codes separated by commas), or for the whole file
with ``# lint: ignore-file LAB-L001``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator

from laban.compiler import ir
from laban.compiler.lower import KNOWN_META_KEYS
from laban.compiler.pipeline import build, check_builds
from laban.lang import ast
from laban.lang.directions import Direction, Horizontal, Level, geodesic_angle
from laban.lang.errors import Diagnostic, Severity
from laban.lang.parser import parse
from laban.lang.sources import read_text
from laban.lang.spans import Span

__all__ = ["Rule", "RULES", "lint_document", "lint_source", "lint_files"]


@dataclass(frozen=True)
class LintContext:
    doc: ast.Document
    score_ast: ast.Score
    score: ir.Score | None  # None when the score does not build


@dataclass(frozen=True)
class Rule:
    code: str
    name: str
    rationale: str
    check: Callable[[LintContext], Iterator[tuple[str, Span | None]]]
    severity: Severity = Severity.WARNING


RULES: list[Rule] = []


def rule(code: str, name: str, rationale: str, severity: Severity = Severity.WARNING):
    def deco(fn):
        RULES.append(Rule(code, name, rationale, fn, severity))
        return fn
    return deco


def _seconds(score: ir.Score, t) -> float:
    return score.timing.to_seconds(t)


def _walk(node) -> Iterator[ast.Node]:
    yield node
    kids: list = []
    if isinstance(node, ast.Score):
        kids = node.items
    elif isinstance(node, ast.Block):
        kids = node.items
    elif isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)):
        kids = [node.body]
    elif isinstance(node, ast.Choose):
        kids = list(node.alternatives)
    elif isinstance(node, ast.Staff):
        kids = node.columns
    for k in kids:
        yield from _walk(k)


# ------------------------------------------------------------------------ rules

MIN_MOVE_S = 0.08
LONG_SYMBOL_S = 5.0
JUMP_DEG = 135.0
JUMP_WINDOW_S = 0.3
ELBOW_MAX_DEG = 150.0


def _moves(score):
    """(column, the value before, symbol) of every symbol of ``score``, in column order."""
    for col, syms in score.columns.items():
        prev = score.initial.get(col)
        for s in syms:
            yield col, prev, s
            prev = s.value


@rule("LAB-L001", "movement-too-short", f"a movement under {MIN_MOVE_S * 1000:.0f} ms is faster than robots and people can perform; the compiler will slow it down")
def _too_short(c: LintContext):
    if c.score is None:
        return
    for col, prev, s in _moves(c.score):
        if _seconds(c.score, s.duration) < MIN_MOVE_S and s.value != prev:
            yield f"'{col}' moves in {_seconds(c.score, s.duration) * 1000:.0f} ms (under {MIN_MOVE_S * 1000:.0f} ms)", s.span


@rule("LAB-L002", "implausible-jump", f"a segment swinging more than {JUMP_DEG:.0f} degrees in under {JUMP_WINDOW_S * 1000:.0f} ms reads as a glitch, not a gesture")
def _jump(c: LintContext):
    if c.score is None:
        return
    for col, prev, s in _moves(c.score):
        if isinstance(prev, Direction) and isinstance(s.value, Direction) and prev.is_defined and s.value.is_defined:
            ang = math.degrees(geodesic_angle(prev.vector(), s.value.vector()))
            if ang > JUMP_DEG and _seconds(c.score, s.duration) < JUMP_WINDOW_S:
                yield f"'{col}' turns {ang:.0f} degrees in {_seconds(c.score, s.duration) * 1000:.0f} ms", s.span


@rule("LAB-L003", "missing-concept", "without a concept the gesture engine can never choose this score")
def _no_concept(c: LintContext):
    if c.score is not None and c.score.meta.concept is None:
        yield f"score '{c.score_ast.name}' has no 'concept'", c.score_ast.name_span


@rule("LAB-L004", "missing-words", "the gesture engine matches a sentence against a score's words; a concept without words is only reachable by name")
def _no_words(c: LintContext):
    if c.score is not None and c.score.meta.concept is not None and not c.score.meta.words:
        from laban.stdlib_gestures import concept_words

        if c.score.meta.concept not in concept_words():
            yield (f"score '{c.score_ast.name}' has concept '{c.score.meta.concept}' but no 'words', "
                   "and the library's concept index does not know that concept"), c.score_ast.name_span


@rule("LAB-L005", "duplicate-gesture-name", "two scores with one name make 'use NAME' and the library ambiguous")
def _dup_names(c: LintContext):
    return iter(())  # cross-file: computed in lint_files


@rule("LAB-L006", "unused-phrase", "a phrase that is never played is dead notation; play it or remove it")
def _unused_phrase(c: LintContext):
    played = {n.name for n in _walk(c.score_ast) if isinstance(n, ast.Play)}
    for it in c.score_ast.items:
        if isinstance(it, ast.Phrase) and it.name not in played:
            yield f"phrase '{it.name}' is never played", it.span


def _touches_sides(node) -> bool:
    for n in _walk(node):
        if isinstance(n, (ast.Pose, ast.StartPose)):
            for a in n.assigns:
                if a.column.startswith(("left_", "right_")) or isinstance(a.symbol, ast.TurnSym) or _lateral(a.symbol):
                    return True
        if isinstance(n, ast.StaffColumn):
            if n.column.startswith(("left_", "right_")) or any(isinstance(e.symbol, ast.TurnSym) or _lateral(e.symbol) for e in n.entries):
                return True
        if isinstance(n, (ast.Play, ast.Use)):
            return True  # can't tell without resolving; assume it matters
    return False


def _lateral(sym) -> bool:
    return isinstance(sym, ast.DirectionSym) and sym.direction.horizontal.value.startswith(("left", "right"))


@rule("LAB-L007", "mirror-without-effect", "mirror swaps left and right; around symmetric material it changes nothing and misleads the reader")
def _mirror_noop(c: LintContext):
    for n in _walk(c.score_ast):
        if isinstance(n, ast.Mirror) and not _touches_sides(n.body):
            yield "this mirror changes nothing: its body has no left/right columns, sideways directions or turns", n.span


@rule("LAB-L008", "place-middle", "'place middle' has no direction for a limb; robots read it as the rest pose, which may not be what was meant")
def _place_middle(c: LintContext):
    pm = Direction(Horizontal.PLACE, Level.MIDDLE)
    for n in _walk(c.score_ast):
        syms = []
        if isinstance(n, (ast.Pose, ast.StartPose)):
            syms = [(a.symbol, a.span) for a in n.assigns]
        elif isinstance(n, ast.StaffColumn):
            syms = [(e.symbol, e.span) for e in n.entries]
        for s, sp in syms:
            if isinstance(s, ast.DirectionSym) and s.direction == pm:
                yield "'place middle' is ambiguous; use 'place low' (arm down) or 'place high' (arm up)", s.span or sp


@rule("LAB-L009", "unknown-metadata", "metadata keys outside the documented set are kept but nothing reads them; a typo loses information")
def _unknown_meta(c: LintContext):
    for it in c.score_ast.items:
        if isinstance(it, ast.Meta) and it.key not in KNOWN_META_KEYS:
            yield f"unknown metadata '{it.key}' (known: {', '.join(KNOWN_META_KEYS)})", it.span


@rule("LAB-L010", "elbow-hyperflexion", f"a forearm more than {ELBOW_MAX_DEG:.0f} degrees from its upper arm folds the elbow further than a human or robot elbow bends")
def _elbow(c: LintContext):
    if c.score is None:
        return
    from laban.compiler.ir import key_poses
    from laban.compiler.passes.timing import to_seconds

    for kp in key_poses(to_seconds(c.score)):
        for side in ("left", "right"):
            up, fo = kp.targets.get(f"{side}_arm"), kp.targets.get(f"{side}_forearm")
            if up and fo and up.vector and fo.vector and fo.arriving:
                ang = math.degrees(geodesic_angle(up.vector, fo.vector))
                if ang > ELBOW_MAX_DEG:
                    yield f"{side} elbow bends {ang:.0f} degrees at t={kp.time:.2f} s", fo.symbol.span if fo.symbol else None


@rule("LAB-L011", "missing-license", "a score that names a source should say under which license it may be used")
def _license(c: LintContext):
    if c.score is not None and c.score.meta.source and not c.score.meta.license:
        yield f"score '{c.score_ast.name}' names a source but no 'license'", c.score_ast.name_span


@rule("LAB-L012", "long-symbol", f"a single movement longer than {LONG_SYMBOL_S:.0f} s looks frozen; split it or hold explicitly")
def _long(c: LintContext):
    if c.score is None:
        return
    for col, syms in c.score.columns.items():
        for s in syms:
            if _seconds(c.score, s.duration) > LONG_SYMBOL_S:
                yield f"'{col}' takes {_seconds(c.score, s.duration):.1f} s for one movement", s.span


@rule("LAB-L013", "no-timing", "without 'timing' durations are read as milliseconds; saying so makes the score self-describing", Severity.NOTE)
def _timing(c: LintContext):
    if not any(isinstance(it, ast.TimingDecl) for it in c.score_ast.items):
        yield f"score '{c.score_ast.name}' does not declare its timing (milliseconds assumed)", c.score_ast.name_span


@rule("LAB-L014", "empty-phrase", "an empty phrase or block plays nothing")
def _empty(c: LintContext):
    for n in _walk(c.score_ast):
        if isinstance(n, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)) and not n.body.items:
            yield "this block is empty", n.span


RULES_BY_CODE = {r.code: r for r in RULES}

# ------------------------------------------------------------------------ engine

_IGNORE_RE = re.compile(r"lint:\s*ignore(-file)?\s+([A-Z0-9-]+(?:\s*,\s*[A-Z0-9-]+)*)")


def _suppressions(text: str) -> tuple[set[str], dict[int, set[str]]]:
    file_level: set[str] = set()
    per_line: dict[int, set[str]] = {}
    for i, line in enumerate(text.splitlines(), start=1):
        if "#" not in line:
            continue
        m = _IGNORE_RE.search(line[line.index("#"):])
        if not m:
            continue
        codes = {c.strip() for c in m.group(2).split(",")}
        if m.group(1):
            file_level |= codes
        else:
            per_line.setdefault(i, set()).update(codes)
            if line.strip().startswith("#"):
                per_line.setdefault(i + 1, set()).update(codes)
    return file_level, per_line


def _selected(code: str, select: Iterable[str] | None, ignore: Iterable[str] | None) -> bool:
    if select and not any(code.startswith(s) for s in select):
        return False
    if ignore and any(code.startswith(s) for s in ignore):
        return False
    return True


def lint_document(doc: ast.Document, *, select: Iterable[str] | None = None, ignore: Iterable[str] | None = None,
                  library="default") -> list[Diagnostic]:
    """Validation findings plus every lint rule, for every score of the document."""
    kw = {} if library == "default" else {"library": library}
    found, builds = check_builds(doc, **kw)  # one build per score serves validation and the rules
    diags = list(found)
    for s in doc.scores:
        res = builds.get(s.name) or build(doc, s.name, seed=None, **kw)
        score = res.score if res.ok else None
        ctx = LintContext(doc, s, score)
        for r in RULES:
            for msg, span in r.check(ctx):
                diags.append(Diagnostic(r.code, r.severity, msg, span, r.rationale, {"rule": r.name}))
    file_level, per_line = _suppressions(doc.source)
    out = []
    for d in diags:
        if d.code in file_level:
            continue
        if d.span and d.code in per_line.get(d.span.line, ()):
            continue
        if _selected(d.code, select, ignore):
            out.append(d)
    out.sort(key=lambda d: (d.span.line if d.span else 0, d.span.col if d.span else 0, d.code))
    return out


def lint_source(text: str, filename: str = "<string>", **kw) -> list[Diagnostic]:
    return lint_document(parse(text, filename), **kw)


def lint_files(paths: list[Path], *, select=None, ignore=None) -> dict[str, list[Diagnostic]]:
    """Lint many files; adds LAB-L005 for score names defined in more than one file.
    A file that does not parse reports its syntax error as its one diagnostic."""
    from laban.lang.errors import LabanError

    results: dict[str, list[Diagnostic]] = {}
    names: dict[str, list[tuple[str, Span | None]]] = {}
    for p in paths:
        try:
            doc = parse(read_text(p), str(p))
        except LabanError as e:
            results[str(p)] = e.diagnostics
            continue
        results[str(p)] = lint_document(doc, select=select, ignore=ignore)
        for s in doc.scores:
            names.setdefault(s.name, []).append((str(p), s.name_span))
    r = RULES_BY_CODE["LAB-L005"]
    if _selected(r.code, select, ignore):
        for name, where in names.items():
            files = sorted({f for f, _ in where})
            if len(files) > 1:
                for f, span in where:
                    others = ", ".join(x for x in files if x != f)
                    results[f].append(Diagnostic(r.code, r.severity, f"score '{name}' is also defined in {others}", span,
                                                 r.rationale, {"rule": r.name}))
    return results
