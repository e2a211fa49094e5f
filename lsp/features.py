"""Hover, completion, go to definition and document symbols, as plain data (the server
turns them into LSP types). Positions are 0-based (line, character) in characters; the
server converts to the client's encoding."""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from laban.lang import ast
from laban.lang.codes import lookup
from laban.lang.directions import Direction, Horizontal, Level
from laban.lang.errors import Diagnostic
from laban.lsp.analysis import Analysis
from laban.lsp.lexer import Token, token_at, tokens
from laban.lsp import vocabulary as V

__all__ = ["Hover", "Item", "Location", "Symbol", "hover", "complete", "definition", "symbols"]


@dataclass(frozen=True)
class Hover:
    markdown: str
    line: int
    start: int
    end: int


@dataclass(frozen=True)
class Item:
    label: str
    kind: str  # keyword | column | direction | gesture | phrase | value | snippet
    detail: str = ""
    documentation: str = ""
    insert_text: str | None = None


@dataclass(frozen=True)
class Location:
    path: str | None  # None = this document
    line: int  # 0-based
    start: int
    end_line: int
    end: int


@dataclass(frozen=True)
class Symbol:
    name: str
    kind: str  # score | phrase
    detail: str
    range: Location
    selection: Location
    children: tuple["Symbol", ...] = ()


def _offset(text: str, line: int, char: int) -> int:
    off = 0
    for i, ln in enumerate(text.splitlines(keepends=True)):
        if i == line:
            return off + min(char, len(ln.rstrip("\r\n")))
        off += len(ln)
    return len(text)


def _line_col(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset)
    return line, offset - (text.rfind("\n", 0, offset) + 1)


# ------------------------------------------------------------------ library access

@functools.lru_cache(maxsize=1)
def _library():
    from laban.stdlib_gestures import library

    return library()


def library_names() -> list[str]:
    lib = _library()
    return lib.names() if lib is not None else []


@functools.lru_cache(maxsize=512)
def _library_gesture(name: str) -> tuple[str | None, float, tuple[str, ...], str] | None:
    """(concept, duration [s], words, file) of a library gesture, or None."""
    lib = _library()
    if lib is None or lib.find(name) is None:
        return None
    try:
        score = lib.get(name, seed=None)
    except Exception:
        return None
    words = tuple(score.meta.words)
    if not words and score.meta.concept:  # the library keeps a concept's words in its index
        from laban.stdlib_gestures import concept_words

        words = concept_words().get(score.meta.concept, ())
    return (score.meta.concept, score.timing.to_seconds(score.duration), words, str(lib.path(name)))


def _file_gesture(analysis: Analysis, name: str) -> tuple[str | None, float | None] | None:
    if analysis.doc is None or not any(s.name == name for s in analysis.doc.scores):
        return None
    from laban.compiler.pipeline import build

    try:
        r = build(analysis.doc, name, seed=None)
    except Exception:
        return (None, None)
    if r.score is None:
        return (None, None)
    return (r.score.meta.concept, r.score.timing.to_seconds(r.score.duration))


# ------------------------------------------------------------------ hover

_WINDOW_LINES = 8  # hover and definition look this far around the cursor for context
_WINDOW_CHARS = 20_000  # completion looks this far back for the enclosing block


def _window(text: str, line: int) -> tuple[str, int, int]:
    """The text of a few lines around ``line``, its offset in ``text`` and its first line:
    hover and definition need the words next to the cursor, not the whole document (which
    may be huge)."""
    lines = text.splitlines(keepends=True)
    first = max(0, line - _WINDOW_LINES)
    base = sum(len(ln) for ln in lines[:first])
    return "".join(lines[first:line + _WINDOW_LINES + 1]), base, first


def hover(analysis: Analysis, text: str, line: int, char: int) -> Hover | None:
    win, base, first = _window(text, line)
    off = _offset(win, line - first, char)
    toks = tokens(win)
    i = token_at(toks, off)
    parts: list[str] = []
    rng: tuple[int, int] | None = None
    if i is not None:
        t = toks[i]
        md, rng = _hover_token(analysis, toks, i, line)
        if md:
            parts.append(md)
        rng = rng or (t.offset, t.end)
    for d in analysis.local():
        if d.span and _covers(d, line + 1, char + 1):
            info = lookup(d.code)
            if info and not any(f"**{info.code}**" in p for p in parts):
                parts.append(f"**{d.code}** ({info.severity}): {info.summary}\n\n{info.explanation}")
    if not parts:
        return None
    if rng is None:
        rng = (off, off)
    ln, c0 = _line_col(win, rng[0])
    _, c1 = _line_col(win, rng[1])
    return Hover("\n\n---\n\n".join(parts), ln + first, c0, c1 if c1 >= c0 else c0)


def _covers(d: Diagnostic, line: int, col: int) -> bool:
    s = d.span
    assert s is not None
    if (line, col) < (s.line, s.col):
        return False
    end = (s.end_line, max(s.end_col, s.col + 1)) if s.end_line > s.line or s.end_col > s.col else (s.line, s.col + 1)
    return (line, col) <= end


def _hover_token(analysis: Analysis, toks: list[Token], i: int, line: int) -> tuple[str | None, tuple[int, int] | None]:
    t = toks[i]
    prev = toks[i - 1].text if i > 0 else ""
    nxt = toks[i + 1].text if i + 1 < len(toks) else ""
    if t.kind == "code":
        info = lookup(t.text)
        if info is None:
            return f"**{t.text}**: not a laban diagnostic code", None
        return f"**{info.code}** ({info.severity}): {info.summary}\n\n{info.explanation}\n\n```\n{info.example}\n```", None
    if t.kind != "word":
        return None, None
    w = t.text
    if prev == "use":
        return _hover_gesture(analysis, w), None
    if prev == "play":
        return _hover_phrase(analysis, w, line), None
    if w in V.HORIZONTALS and nxt in V.LEVELS and prev != "turn":
        d = Direction(Horizontal(w), Level(nxt))
        return V.describe_direction(d), (t.offset, toks[i + 1].end)
    if w in V.LEVELS and prev in V.HORIZONTALS and i >= 2 and toks[i - 2].text != "turn":
        d = Direction(Horizontal(prev), Level(w))
        return V.describe_direction(d), (toks[i - 1].offset, t.end)
    if w in V.COLUMN_DOCS and nxt == ":":
        return f"**{w}**: {V.COLUMN_DOCS[w]}", None
    if w in V.KEYWORD_DOCS and prev not in ("score", "phrase"):
        return V.KEYWORD_DOCS[w], None
    return None, None


def _hover_gesture(analysis: Analysis, name: str) -> str:
    here = _file_gesture(analysis, name)
    if here is not None:
        concept, dur = here
        return (f"**{name}** (a score of this file): concept {f'`{concept}`' if concept else 'none'}"
                + (f", {dur:.2f} s" if dur is not None else ""))
    lib = _library_gesture(name)
    if lib is None:
        return f"**{name}**: no score of this name in this file or in the gesture library"
    concept, dur, words, path = lib
    shown = ", ".join(f'"{w}"' for w in words[:6]) + (", ..." if len(words) > 6 else "")
    return (f"**{name}** (gesture library): concept {f'`{concept}`' if concept else 'none'}, {dur:.2f} s as notated"
            + (f"\n\nwords: {shown}" if words else "") + f"\n\n{path}")


def _enclosing_score(doc: ast.Document | None, line: int) -> ast.Score | None:
    if doc is None:
        return None
    for s in doc.scores:
        if s.span and s.span.line <= line <= s.span.end_line:
            return s
    return None


def _hover_phrase(analysis: Analysis, name: str, line: int) -> str:
    s = _enclosing_score(analysis.doc, line + 1)
    ph = next((it for it in s.items if isinstance(it, ast.Phrase) and it.name == name), None) if s else None
    if ph is None:
        return f"**{name}**: no phrase of this name in this score"
    n = len(ph.body.items)
    return f"**phrase {name}** (line {ph.span.line if ph.span else '?'}): {n} item{'s' if n != 1 else ''}"


# ------------------------------------------------------------------ completion

def complete(analysis: Analysis, text: str, line: int, char: int) -> list[Item]:
    off = _offset(text, line, char)
    before = tokens(text[max(0, off - _WINDOW_CHARS):off])
    if before and before[-1].end == off and before[-1].kind in ("word", "number", "code"):
        before = before[:-1]  # the word being typed
    last = before[-1].text if before else ""
    last2 = before[-2].text if len(before) > 1 else ""
    if last == "use":
        return _gesture_items(analysis)
    if last == "play":
        return _phrase_items(analysis, text, line)
    if last == "turn" or last2 == "turn":
        return [Item(s, "keyword", "turn side") for s in ("left", "right")] if last == "turn" else []
    if last in V.HORIZONTALS:
        return [Item(lv, "value", f"{last} {lv}", V.describe_direction(Direction(Horizontal(last), Level(lv))))
                for lv in V.LEVELS]
    if last == ":" and last2 == "torso":
        return [Item("turn left 30", "snippet", "torso rotation"), Item("turn right 30", "snippet", "torso rotation"),
                Item("turn 0", "snippet", "facing forward"), Item("hold", "keyword", V.KEYWORD_DOCS["hold"])]
    if last == ":" and last2 in V.COLUMNS:
        return _direction_items()
    opener = _innermost_opener(before)
    if opener in ("pose", "start") and last in ("{", ","):
        return _column_items()
    if opener == "staff" and last in ("{", ","):
        return _column_items() + _direction_items()
    if last in ("timing",):
        return [Item("ms", "keyword", V.KEYWORD_DOCS["ms"]), Item("beats 120", "snippet", V.KEYWORD_DOCS["beats"])]
    at_score_level = opener == "score"
    return [Item(k, "keyword", "", V.KEYWORD_DOCS.get(k, "")) for k in V.KEYWORDS
            if at_score_level or k not in (*V.META_KEYS, "timing", "start", "phrase")] + _column_items()


def _innermost_opener(toks: list[Token]) -> str | None:
    """The keyword that opened the innermost unclosed ``{`` before the cursor."""
    depth = 0
    for j in range(len(toks) - 1, -1, -1):
        t = toks[j].text
        if t == "}":
            depth += 1
        elif t == "{":
            if depth == 0:
                k = j - 1
                while k >= 0 and toks[k].kind in ("number", "word") and toks[k].text not in V.KEYWORD_DOCS and k > j - 4:
                    k -= 1  # pose 500 {, score NAME {, repeat 2 {, phrase NAME {
                return toks[k].text if k >= 0 else None
            depth -= 1
    return None


def _column_items() -> list[Item]:
    return [Item(c, "column", "column", V.COLUMN_DOCS[c], f"{c}: ") for c in V.COLUMNS]


def _direction_items() -> list[Item]:
    out = [Item(str(d), "direction", "direction", V.describe_direction(d)) for d in V.DIRECTIONS]
    return out + [Item("hold", "keyword", "keep the previous direction", V.KEYWORD_DOCS["hold"])]


def _gesture_items(analysis: Analysis) -> list[Item]:
    here = [s.name for s in analysis.doc.scores] if analysis.doc else re.findall(r"\bscore\s+([A-Za-z_]\w*)", analysis.text)
    out = [Item(n, "gesture", "score of this file") for n in dict.fromkeys(here)]
    return out + [Item(n, "gesture", "gesture library") for n in library_names() if n not in here]


def _phrase_items(analysis: Analysis, text: str, line: int) -> list[Item]:
    s = _enclosing_score(analysis.doc, line + 1)
    if s is not None:
        names = [it.name for it in s.items if isinstance(it, ast.Phrase)]
    else:
        names = list(dict.fromkeys(re.findall(r"\bphrase\s+([A-Za-z_]\w*)", text)))
    return [Item(n, "phrase", "phrase") for n in names]


# ------------------------------------------------------------------ definition

def definition(analysis: Analysis, text: str, line: int, char: int) -> Location | None:
    win, _, first = _window(text, line)
    toks = tokens(win)
    i = token_at(toks, _offset(win, line - first, char))
    if i is None or i == 0 or toks[i].kind != "word":
        return None
    name, prev = toks[i].text, toks[i - 1].text
    if prev == "play":
        s = _enclosing_score(analysis.doc, line + 1)
        if s is not None:
            ph = next((it for it in s.items if isinstance(it, ast.Phrase) and it.name == name), None)
            if ph is not None and ph.span:
                return _name_location(text, ph.span.line, "phrase", name)
        m = re.search(rf"\bphrase\s+({re.escape(name)})\b", text)
        return _match_location(text, m) if m else None
    if prev == "use":
        m = re.search(rf"^\s*score\s+({re.escape(name)})\s*\{{", text, re.MULTILINE)
        if m:
            return _match_location(text, m)
        lib = _library()
        if lib is not None and lib.find(name) is not None:
            src, path = lib.find(name)  # type: ignore[misc]
            m = re.search(rf"^\s*score\s+({re.escape(name)})\s*\{{", src, re.MULTILINE)
            if m:
                loc = _match_location(src, m)
                return Location(path, loc.line, loc.start, loc.end_line, loc.end)
    return None


def _match_location(text: str, m: re.Match) -> Location:
    ln, c0 = _line_col(text, m.start(1))
    return Location(None, ln, c0, ln, c0 + len(m.group(1)))


def _name_location(text: str, line1: int, keyword: str, name: str) -> Location:
    row = text.splitlines()[line1 - 1]
    m = re.search(rf"\b{keyword}\s+({re.escape(name)})\b", row)
    c0 = m.start(1) if m else 0
    return Location(None, line1 - 1, c0, line1 - 1, c0 + len(name))


# ------------------------------------------------------------------ document symbols

def symbols(doc: ast.Document | None) -> list[Symbol]:
    if doc is None:
        return []
    out = []
    for s in doc.scores:
        if s.span is None or s.name_span is None:
            continue
        kids = tuple(_symbol(it.name, "phrase", "phrase", it.span, it.span) for it in s.items
                     if isinstance(it, ast.Phrase) and it.span)
        concept = next((str(m.values[0]) for m in s.items if isinstance(m, ast.Meta) and m.key == "concept" and m.values), "")
        out.append(_symbol(s.name, "score", f"concept {concept}" if concept else "score", s.span, s.name_span, kids))
    return out


def _symbol(name, kind, detail, span, sel, kids=()) -> Symbol:
    rng = Location(None, span.line - 1, span.col - 1, span.end_line - 1, span.end_col - 1)
    if sel is span:  # phrase: select its name on the first line
        sel_loc = Location(None, span.line - 1, span.col - 1 + len("phrase "), span.line - 1,
                           span.col - 1 + len("phrase ") + len(name))
    else:
        sel_loc = Location(None, sel.line - 1, sel.col - 1, sel.end_line - 1, sel.end_col - 1)
    return Symbol(name, kind, detail, rng, sel_loc, kids)
