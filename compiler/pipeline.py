"""The front end, end to end: text -> AST -> structural IR -> passes -> flat IR.

``STRUCTURAL_PASSES`` is the one ordered tuple of tree passes; ``flatten`` and
``validate`` follow. Everything here is pure Python (no numpy, no robotics).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

from laban.compiler import ir
from laban.compiler import tree as t
from laban.compiler.lower import lower_score
from laban.compiler.passes.context import PassContext
from laban.compiler.passes.flatten import flatten
from laban.compiler.passes.resolve import resolve
from laban.compiler.passes.size import check_size
from laban.compiler.passes.structure import apply_mirror, expand_repeats
from laban.compiler.passes.validate import validate
from laban.compiler.passes.variation import apply_variation
from laban.compiler.sources import ScoreSource, default_library
from laban.lang import ast
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.gcpause import gc_paused
from laban.lang.parser import parse
from laban.lang.sources import looks_like_path, read_text

__all__ = [
    "STRUCTURAL_PASSES", "ScoreSource", "BuildResult", "build", "check_document", "check_builds",
    "score_from_document", "score_from_source", "load_score", "read_source",
]

STRUCTURAL_PASSES = (check_size, resolve, expand_repeats, apply_mirror, apply_variation)


@dataclass(frozen=True)
class BuildResult:
    score: ir.Score | None
    diagnostics: list[Diagnostic]

    @property
    def ok(self) -> bool:
        return self.score is not None and not any(d.is_error for d in self.diagnostics)


def _default_library() -> ScoreSource | None:
    return default_library()  # the gesture library, registered by laban/__init__.py


_USE_DEFAULT = object()


@functools.lru_cache(maxsize=512)
def _lowered_text(text: str, filename: str) -> tuple[dict[str, tuple[t.ScoreTree, tuple[Diagnostic, ...]]], str]:
    doc = parse(text, filename)
    return {s.name: (lambda r: (r[0], tuple(r[1])))(lower_score(s)) for s in doc.scores}, filename


class _LoweredDoc:
    """name -> (lowered tree, lowering diagnostics) of a document's scores (the first of a
    name), each lowered when first asked for: building one score of a file of k scores
    lowers that score and the ones it uses, not all k (k builds of a file were k^2
    lowerings)."""

    def __init__(self, doc: ast.Document):
        self._ast: dict[str, ast.Score] = {}
        for s in doc.scores:
            self._ast.setdefault(s.name, s)
        self._done: dict[str, tuple[t.ScoreTree, list[Diagnostic]]] = {}

    def __contains__(self, name: object) -> bool:
        return name in self._ast

    def __iter__(self):
        return iter(self._ast)

    def __getitem__(self, name: str) -> tuple[t.ScoreTree, list[Diagnostic]]:
        hit = self._done.get(name)
        if hit is None:
            hit = self._done[name] = lower_score(self._ast[name])
        return hit


def _lowered_doc(doc: ast.Document) -> _LoweredDoc:
    return _LoweredDoc(doc)


def _context(trees: dict, library, seed) -> PassContext:
    def lookup(name: str) -> t.ScoreTree | None:
        if name in trees:
            return trees[name][0]
        if library is not None:
            found = library.find(name)
            if found is not None:
                lowered, _ = _lowered_text(*found)
                if name in lowered:
                    return lowered[name][0]
        return None

    def known() -> list[str]:
        return list(trees) + (list(library.names()) if library is not None else [])

    return PassContext(seed=seed, lookup=lookup, known_names=known)


@gc_paused  # see laban.lang.gcpause: the trees it builds stay alive until it returns
def build(doc: ast.Document, name: str | None = None, *, seed: int | None = 0, library=_USE_DEFAULT) -> BuildResult:
    """Build one score of a parsed document into flat IR, collecting all findings."""
    if library is _USE_DEFAULT:
        library = _default_library()
    if not doc.scores:
        return BuildResult(None, [Diagnostic("LAB-E119", Severity.ERROR, f"{doc.filename}: no score in this file",
                                             None, "a file holds one or more 'score NAME { ... }' blocks")])
    trees = _lowered_doc(doc)
    if name is None:
        name = doc.scores[0].name
    if name not in trees:
        import difflib

        close = difflib.get_close_matches(name, list(trees), n=3)
        return BuildResult(None, [Diagnostic("LAB-E110", Severity.ERROR, f"no score '{name}' in {doc.filename}", None,
                                             ("did you mean " + ", ".join(close) + "?") if close else "scores here: " + ", ".join(trees))])
    tree, lower_diags = trees[name]
    ctx = _context(trees, library, seed)
    ctx.diagnostics.extend(lower_diags)
    for p in STRUCTURAL_PASSES:
        tree = p(tree, ctx)
    score = flatten(tree, ctx)
    diags = list(ctx.diagnostics)
    had_errors = any(d.is_error for d in diags)
    reported = {d.code for d in diags}
    for d in validate(score):
        if had_errors and d.code == "LAB-W122":
            continue  # "no movement" is only news when nothing else went wrong
        if d.code in reported and d.code == "LAB-E104":
            continue  # already reported at the literal by lowering
        diags.append(d)
    return BuildResult(score, _dedupe(diags))


def _dedupe(diags: list[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for d in diags:
        key = (d.code, d.message, d.span)
        if key not in seen:
            seen.add(key)
            out.append(d)
    return out


def check_document(doc: ast.Document, *, library=_USE_DEFAULT) -> list[Diagnostic]:
    """All findings of every score in a document (the score as written: seed None)."""
    return check_builds(doc, library=library)[0]


def check_builds(doc: ast.Document, *, library=_USE_DEFAULT) -> tuple[list[Diagnostic], dict[str, BuildResult]]:
    """:func:`check_document`'s findings and the build (seed None) of each score name it
    made, so a caller that needs the built scores as well (the linter) builds them once."""
    if library is _USE_DEFAULT:
        library = _default_library()
    diags: list[Diagnostic] = []
    builds: dict[str, BuildResult] = {}
    for s in doc.scores:
        if s.name in builds:
            diags.append(Diagnostic("LAB-E118", Severity.ERROR, f"score '{s.name}' is defined twice in this file", s.name_span))
            continue
        builds[s.name] = build(doc, s.name, seed=None, library=library)
        diags.extend(builds[s.name].diagnostics)
    if not doc.scores:
        diags.append(Diagnostic("LAB-E119", Severity.ERROR, f"{doc.filename}: no score in this file", None,
                                "a file holds one or more 'score NAME { ... }' blocks"))
    return _dedupe(diags), builds


def score_from_document(doc: ast.Document, name: str | None = None, *, seed: int | None = 0, library=_USE_DEFAULT) -> ir.Score:
    r = build(doc, name, seed=seed, library=library)
    errors = [d for d in r.diagnostics if d.is_error]
    if errors or r.score is None:
        raise LabanError(errors or r.diagnostics, {doc.filename: doc.source})
    return r.score


def score_from_source(text: str, filename: str = "<string>", name: str | None = None, *, seed: int | None = 0,
                      library=_USE_DEFAULT) -> ir.Score:
    """Parse and build one score; raises :class:`LabanError` on any error.

    A fixed ``seed`` gives the same score every time, so it is built once per (text,
    file, name, seed, library): the IR is immutable (frozen dataclasses, pure passes) and
    compiling a library gesture no longer parses its file again. ``seed=None`` (a random
    variation) is built anew."""
    try:
        hash(library)
    except TypeError:  # an unhashable score source: no cache
        cacheable = False
    else:
        cacheable = seed is not None
    if not cacheable:
        return score_from_document(parse(text, filename), name, seed=seed, library=library)
    return _built_score(text, filename, name, seed, library)


@functools.lru_cache(maxsize=256)
def _built_score(text: str, filename: str, name: str | None, seed: int, library) -> ir.Score:
    return score_from_document(parse(text, filename), name, seed=seed, library=library)


def read_source(path_or_name: str | Path) -> tuple[str, str, str | None]:
    """(text, filename, score name or None) for a .lab path or a library gesture name."""
    p = Path(path_or_name)
    if looks_like_path(str(path_or_name), ".lab"):
        return read_text(p), str(p), None
    lib = _default_library()
    found = lib.find(str(path_or_name)) if lib is not None else None
    if found is None:
        import difflib

        names = lib.names() if lib is not None else []
        close = difflib.get_close_matches(str(path_or_name), names, n=3)
        hint = ("did you mean " + ", ".join(close) + "?") if close else "give a .lab file, or see `laban library` for gesture names"
        raise LabanError(Diagnostic("LAB-E022", Severity.ERROR, f"'{path_or_name}' is neither a file nor a library gesture", None, hint))
    text, filename = found
    return text, filename, str(path_or_name)


def load_score(path_or_name: str | Path, *, seed: int | None = 0, name: str | None = None) -> ir.Score:
    """Build a score from a .lab path or a bundled library gesture name."""
    text, filename, lib_name = read_source(path_or_name)
    return score_from_source(text, filename, name or lib_name, seed=seed)
