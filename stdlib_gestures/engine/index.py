"""The concept index: concepts, their words and phrases, label aliases, gestures.

Parsed from ``stdlib_gestures/concepts.toml`` and validated like a score: every problem
is a diagnostic pointing at ``concepts.toml:LINE:COL``.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Iterable

from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.spans import Span

from .errors import engine_error
from .text import normalize

__all__ = ["Concept", "ConceptIndex", "KINDS", "DEFAULT_INDEX_PATH", "parse_index", "load_index",
           "check_gestures", "normalize_label"]

KINDS = ("deictic", "expressive", "beat")
DEFAULT_INDEX_PATH = Path(__file__).resolve().parents[1] / "concepts.toml"
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_LIST_KEYS = ("gestures", "words", "weak", "phrases", "openers", "things", "aliases", "paper_words")
_KEYS = ("kind",) + _LIST_KEYS


@dataclass(frozen=True)
class Concept:
    """One concept. ``words``/``weak`` are normalised single words; ``phrases`` are
    normalised word tuples (a ``words`` entry that normalises to several words, like
    ``cannot`` -> ``can not``, is a phrase). ``paper_words`` stay verbatim."""

    name: str
    kind: str
    gestures: tuple[str, ...]
    words: tuple[str, ...] = ()
    weak: tuple[str, ...] = ()
    phrases: tuple[tuple[str, ...], ...] = ()
    weak_phrases: tuple[tuple[str, ...], ...] = ()
    openers: tuple[tuple[str, ...], ...] = ()
    compounds: tuple[tuple[str, ...], ...] = ()  # `words` entries that normalise to several words
    # words naming a thing, place or occasion of the concept ("coffee", "restaurant"): they
    # are words of the concept too, but after a determiner, possessive or preposition they
    # name the sentence's topic, not its point ("the coffee machine is broken")
    things: tuple[str, ...] = ()
    aliases: tuple[str, ...] = ()
    paper_words: tuple[str, ...] = ()
    span: Span | None = field(default=None, compare=False)

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind,
            "gestures": list(self.gestures),
            "words": list(self.words),
            "weak": list(self.weak),
            "phrases": [" ".join(p) for p in self.phrases],
            "weak_phrases": [" ".join(p) for p in self.weak_phrases],
            "openers": [" ".join(p) for p in self.openers],
            "compounds": [" ".join(p) for p in self.compounds],
            "things": list(self.things),
            "aliases": list(self.aliases),
            "paper_words": list(self.paper_words),
        }


def normalize_label(label: str) -> str:
    """``"Deictic Me"``, ``"deictic-me"`` -> ``"deictic_me"``."""
    return re.sub(r"[\s\-]+", "_", label.strip().lower()).strip("_")


@dataclass(frozen=True)
class ConceptIndex:
    concepts: dict[str, Concept]
    source: str = "<index>"

    def __post_init__(self) -> None:
        labels: dict[str, str] = {}
        for c in self.concepts.values():
            labels[c.name] = c.name
            for a in c.aliases:
                labels.setdefault(a, c.name)
        object.__setattr__(self, "_labels", labels)

    def names(self) -> list[str]:
        return list(self.concepts)

    def __iter__(self):
        return iter(self.concepts.values())

    def __len__(self) -> int:
        return len(self.concepts)

    def __getitem__(self, name: str) -> Concept:
        return self.concepts[self.resolve(name)]

    @property
    def labels(self) -> dict[str, str]:
        """Every accepted label (concept names and aliases) -> concept name."""
        return dict(self._labels)  # type: ignore[attr-defined]

    @property
    def beat(self) -> Concept:
        return next(c for c in self.concepts.values() if c.kind == "beat")

    def resolve(self, label: str, span: Span | None = None) -> str:
        """The concept a label names (``deictic_me`` -> ``me``); LabanError listing close
        labels otherwise."""
        key = normalize_label(label)
        labels: dict[str, str] = self._labels  # type: ignore[attr-defined]
        if key in labels:
            return labels[key]
        close = difflib.get_close_matches(key, list(labels), n=4, cutoff=0.6)
        hint = (f"did you mean {', '.join(close)}?" if close else
                "run `laban library` for the concepts and their aliases")
        raise engine_error("ENG-E010", f"unknown concept label {label!r}", span=span, hint=hint)

    def gestures(self) -> set[str]:
        return {g for c in self.concepts.values() for g in c.gestures}


def _header_spans(text: str, filename: str) -> dict[str, Span]:
    spans: dict[str, Span] = {}
    for i, line in enumerate(text.splitlines(), 1):
        m = re.match(r"\s*\[\s*concept\.([^\]\s]+)\s*\]", line)
        if m:
            spans.setdefault(m.group(1).strip('"'), Span(filename, i, m.start(1) + 1, i, m.end(1) + 1))
    return spans


def _key_span(text: str, filename: str, after: Span | None, key: str) -> Span | None:
    """The span of ``key = ...`` inside the table that starts at ``after``."""
    if after is None:
        return None
    lines = text.splitlines()
    for i in range(after.line, len(lines)):
        line = lines[i]
        if re.match(r"\s*\[", line):
            break
        m = re.match(rf"\s*({re.escape(key)})\s*=", line)
        if m:
            return Span(filename, i + 1, m.start(1) + 1, i + 1, m.end(1) + 1)
    return after


def parse_index(text: str, filename: str = "<index>") -> ConceptIndex:
    """Parse and validate a concept index; raises LabanError with every problem found."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+), column (\d+)", str(e))
        span = Span(filename, int(m.group(1)), int(m.group(2)), int(m.group(1)), int(m.group(2)) + 1) if m else None
        raise LabanError(Diagnostic("ENG-E001", Severity.ERROR, f"not valid TOML: {str(e).split(' (at')[0]}", span=span,
                                    hint="see the schema in the comment at the top of stdlib_gestures/concepts.toml"),
                         sources={filename: text})
    spans = _header_spans(text, filename)
    diags: list[Diagnostic] = []

    def err(code: str, msg: str, span: Span | None, hint: str | None = None) -> None:
        diags.append(Diagnostic(code, Severity.ERROR, msg, span=span, hint=hint))

    for key in data:
        if key not in ("version", "concept"):
            err("ENG-E002", f"unknown top-level key {key!r}", None, "expected `version` and `[concept.NAME]` tables")
    raw = data.get("concept", {})
    if not isinstance(raw, dict) or not raw:
        err("ENG-E003", "no [concept.NAME] tables", None)
        raw = {}
    concepts: dict[str, Concept] = {}
    owner: dict[str, str] = {}
    for name, table in raw.items():
        span = spans.get(name)
        if not _NAME.match(name):
            err("ENG-E003", f"concept name {name!r} must be lowercase letters, digits and underscores", span)
        if not isinstance(table, dict):
            err("ENG-E003", f"concept {name!r} must be a table", span)
            continue
        for key in table:
            if key not in _KEYS:
                close = difflib.get_close_matches(key, _KEYS, n=1)
                err("ENG-E002", f"unknown key {key!r} in concept {name!r}", _key_span(text, filename, span, key),
                    f"did you mean {close[0]!r}?" if close else f"keys are {', '.join(_KEYS)}")
        kind = table.get("kind")
        if kind not in KINDS:
            err("ENG-E003", f"concept {name!r}: kind must be one of {', '.join(KINDS)} (got {kind!r})",
                _key_span(text, filename, span, "kind"))
        lists: dict[str, list[str]] = {}
        for key in _LIST_KEYS:
            value = table.get(key, [])
            if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
                err("ENG-E003", f"concept {name!r}: {key} must be a list of non-empty strings",
                    _key_span(text, filename, span, key))
                value = []
            lists[key] = value
        if not lists["gestures"]:
            err("ENG-E003", f"concept {name!r} has no gestures", _key_span(text, filename, span, "gestures"),
                "list at least one library gesture: gestures = [\"name\"]")
        for g in lists["gestures"]:
            if not _NAME.match(g):
                err("ENG-E003", f"concept {name!r}: gesture name {g!r} must be lowercase with underscores",
                    _key_span(text, filename, span, "gestures"))
        words: list[str] = []
        weak: list[str] = []
        phrases: list[tuple[str, ...]] = []
        weak_phrases: list[tuple[str, ...]] = []
        openers: list[tuple[str, ...]] = []
        compounds: list[tuple[str, ...]] = []
        for key, dest, pdest in (("words", words, compounds), ("weak", weak, weak_phrases),
                                 ("phrases", None, phrases), ("openers", None, openers)):
            for entry in lists[key]:
                norm = tuple(normalize(entry).split())
                if not norm:
                    err("ENG-E003", f"concept {name!r}: {key} entry {entry!r} has no letters",
                        _key_span(text, filename, span, key))
                elif dest is None and len(norm) < 2 and key == "phrases":
                    err("ENG-E003", f"concept {name!r}: phrase {entry!r} is a single word",
                        _key_span(text, filename, span, key), "move it to `words`")
                elif len(norm) > 1 or dest is None:
                    if norm not in pdest:
                        pdest.append(norm)
                elif norm[0] not in dest:
                    dest.append(norm[0])
        things: list[str] = []
        for entry in lists["things"]:
            norm = normalize(entry).split()
            if len(norm) != 1:
                err("ENG-E003", f"concept {name!r}: things entry {entry!r} must be one word",
                    _key_span(text, filename, span, "things"))
                continue
            if norm[0] not in things:
                things.append(norm[0])
            if norm[0] not in words and norm[0] not in weak:
                words.append(norm[0])
        aliases = []
        for a in lists["aliases"]:
            na = normalize_label(a)
            if not _NAME.match(na):
                err("ENG-E003", f"concept {name!r}: alias {a!r} must be a label like deictic_me",
                    _key_span(text, filename, span, "aliases"))
                continue
            aliases.append(na)
        for label in [name, *aliases]:
            if label in owner and owner[label] != name:
                err("ENG-E004", f"label {label!r} of concept {name!r} already names concept {owner[label]!r}",
                    _key_span(text, filename, span, "aliases") if label != name else span)
            owner.setdefault(label, name)
        concepts[name] = Concept(
            name=name, kind=kind if kind in KINDS else "expressive", gestures=tuple(lists["gestures"]),
            words=tuple(words), weak=tuple(w for w in weak if w not in words), phrases=tuple(phrases), compounds=tuple(p for p in compounds if p not in phrases),
            weak_phrases=tuple(p for p in weak_phrases if p not in phrases), openers=tuple(openers),
            things=tuple(things), aliases=tuple(aliases), paper_words=tuple(lists["paper_words"]), span=span)
    beats = [c.name for c in concepts.values() if c.kind == "beat"]
    if concepts and len(beats) != 1:
        err("ENG-E006", f"the index needs exactly one concept of kind \"beat\" (found {len(beats)}: {', '.join(beats) or 'none'})",
            None, "the beat concept is the fallback when no concept matches")
    if diags:
        raise LabanError(diags, sources={filename: text})
    return ConceptIndex(concepts, source=filename)


def load_index(path: str | Path | None = None) -> ConceptIndex:
    """The concept index at ``path`` (default: the bundled ``concepts.toml``)."""
    if path is None:
        return _default_index()
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise engine_error("ENG-E003", f"cannot read concept index {str(p)!r}: {e.strerror}")
    return parse_index(text, str(p))


@lru_cache(maxsize=1)
def _default_index() -> ConceptIndex:
    return parse_index(DEFAULT_INDEX_PATH.read_text(encoding="utf-8"), "stdlib_gestures/concepts.toml")


def check_gestures(index: ConceptIndex, library_names: Iterable[str]) -> list[Diagnostic]:
    """ENG-E005 for every gesture the index names that ``library_names`` lacks."""
    known = set(library_names)
    out = []
    for c in index:
        for g in c.gestures:
            if g not in known:
                close = difflib.get_close_matches(g, sorted(known), n=3)
                out.append(Diagnostic("ENG-E005", Severity.ERROR,
                                      f"concept {c.name!r} names gesture {g!r}, which is not in the library",
                                      span=c.span, hint=f"did you mean {', '.join(close)}?" if close else None))
    return out
