"""Text -> AST. The grammar lives in ``laban.lark``; this module holds the one
transformer that knows its rule names, the comment attacher, and the translation of
lark's exceptions into diagnostics that say what was expected."""

from __future__ import annotations

import difflib
import functools
import threading
from fractions import Fraction
from pathlib import Path

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from laban.lang import ast
from laban.lang.directions import Direction, Horizontal, Level
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.lalr import FastLalr
from laban.lang.spans import Span

__all__ = ["parse", "parse_file", "GRAMMAR_PATH"]

GRAMMAR_PATH = Path(__file__).with_name("laban.lark")


# The transformer runs inside the LALR parser (no intermediate tree; spans come from the
# tokens, hence keep_all_tokens) and comments are collected by a lexer callback. Both are
# bound when the parser is built, so one parse runs at a time (the lock) with the file
# name and the comment sink swapped in.
_COMMENT_SINK: list = []
_LOCK = threading.Lock()


@functools.lru_cache(maxsize=1)
def _parser() -> tuple[Lark, "_ToAst"]:
    # cache=True: lark keeps the analysed grammar in the temp directory (keyed on the
    # grammar and the options): 0.165 s -> 0.014 s per fresh process once it is there.
    transformer = _ToAst("<string>")
    lark = Lark.open(str(GRAMMAR_PATH), parser="lalr", keep_all_tokens=True, maybe_placeholders=False,
                     transformer=transformer, lexer_callbacks={"COMMENT": _COMMENT_SINK.append}, cache=True)
    return lark, transformer


@functools.lru_cache(maxsize=1)
def _fast() -> FastLalr:
    lark, transformer = _parser()
    return FastLalr(lark, transformer)


MAX_NESTING = 64  # blocks (repeat, mirror, variation, phrase, choose) inside each other, at most


def parse(text: str, filename: str = "<string>") -> ast.Document:
    """Parse .lab source. Raises :class:`LabanError` with a located diagnostic."""
    lark, transformer = _parser()
    with _LOCK:
        _COMMENT_SINK.clear()
        transformer.f = filename
        try:
            fast = _fast().parse(text)  # lark's tables, less overhead; None: let lark itself say what is wrong
            if fast is not None:
                doc, comments = fast
                _COMMENT_SINK.extend(comments)
            else:
                doc = lark.parse(text)
        except UnexpectedInput as e:
            raise LabanError(_syntax_diagnostic(e, text, filename), {filename: text}) from None
        except VisitError as e:
            if isinstance(e.orig_exc, LabanError):
                raise LabanError(e.orig_exc.diagnostics, {filename: text}) from None
            if isinstance(e.orig_exc, RecursionError):
                raise LabanError(_too_deep(None, text, filename), {filename: text}) from None
            raise
        except RecursionError:
            raise LabanError(_too_deep(None, text, filename), {filename: text}) from None
        comments = list(_COMMENT_SINK)
        _COMMENT_SINK.clear()
    doc.filename = filename
    doc.source = text
    deep = _too_deep_node(doc)
    if deep is not None:
        raise LabanError(_too_deep(deep.span, text, filename), {filename: text})
    _attach_comments(doc, comments, text.splitlines())
    return doc


def _too_deep_node(doc: ast.Document):
    """The first block nested deeper than MAX_NESTING, or None (an iterative walk: the
    passes after the parser recurse once per level and must not meet a deeper tree)."""
    stack = [(n, 0) for n in _children(doc)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation, ast.Choose, ast.Block)):
            depth += 1
            if depth > MAX_NESTING:
                return node
        stack += [(c, depth) for c in _children(node)]
    return None


def _too_deep(span: Span | None, text: str, filename: str) -> Diagnostic:
    if span is None:  # the grammar's own recursion gave out: point at the deepest brace
        depth, at = 0, 0
        for k, ch in enumerate(text):
            if ch == "{":
                depth += 1
                if depth > MAX_NESTING:
                    at = k
                    break
            elif ch == "}":
                depth -= 1
        line = text.count("\n", 0, at) + 1
        col = at - (text.rfind("\n", 0, at) + 1) + 1
        span = Span(filename, line, col, line, col + 1)
    return Diagnostic("LAB-E027", Severity.ERROR, f"blocks nested more than {MAX_NESTING} deep", span,
                      hint="flatten the score: a phrase can be defined once and used (`use NAME`) or repeated")


def parse_file(path: str | Path) -> ast.Document:
    from laban.lang.sources import read_text

    return parse(read_text(path), str(path))


# --------------------------------------------------------------------------- transformer


_VALUE_TOKENS = frozenset({"NAME", "NUMBER", "STRING", "PERCENT", "HORIZONTAL", "LEVEL", "SIDE", "TIMING_UNIT",
                           "JITTER", "AMPLITUDE"})


def _start_of(x) -> tuple[int, int] | None:
    if isinstance(x, Token):
        return (x.line, x.column)
    if isinstance(x, tuple):
        return _start_of(x[0])
    s = getattr(x, "span", None)
    return (s.line, s.col) if s else None


def _end_of(x) -> tuple[int, int] | None:
    if isinstance(x, Token):
        return (x.end_line, x.end_column)
    if isinstance(x, tuple):
        return _end_of(x[-1])
    s = getattr(x, "span", None)
    return (s.end_line, s.end_col) if s else None


def _tok_span(filename: str, tok: Token) -> Span:
    return Span(filename, tok.line, tok.column, tok.end_line or tok.line, tok.end_column or tok.column + len(tok))


_FRACTIONS: dict[str, Fraction] = {}  # number text -> value (Fractions are immutable; parsing one is slow)
_DIRECTIONS: dict[tuple[str, str], Direction] = {}  # (horizontal, level) words -> Direction (frozen)


def _fraction(text: str) -> Fraction:
    v = _FRACTIONS.get(text)
    if v is None:
        v = Fraction(text)
        if len(_FRACTIONS) < 4096:
            _FRACTIONS[text] = v
    return v


def _number(filename: str, tok: Token) -> ast.Number:
    text = str(tok)
    return ast.Number(_fraction(text), text, _tok_span(filename, tok))


class _ToAst(Transformer):
    def __init__(self, filename: str):
        super().__init__()
        self.f = filename

    def _num(self, tok: Token) -> ast.Number:
        return _number(self.f, tok)

    def _split(self, raw: list) -> tuple[Span | None, list]:
        """(span from the first to the last token, children without punctuation)."""
        if not raw:
            return None, []
        first, last = _start_of(raw[0]), _end_of(raw[-1])
        sp = Span(self.f, first[0], first[1], last[0], last[1]) if first and last else None
        return sp, [c for c in raw if not (isinstance(c, Token) and c.type not in _VALUE_TOKENS)]

    def start(self, raw):
        sp, scores = self._split(raw)
        return ast.Document(list(scores), span=sp)

    def score(self, raw):
        sp, children = self._split(raw)
        name, *items = children
        return ast.Score(str(name), list(items), span=sp, name_span=_tok_span(self.f, name))

    def meta(self, raw):
        sp, children = self._split(raw)
        key, *vals = children
        values: list[str | ast.Number] = []
        for v in vals:
            if v.type == "STRING":
                values.append(_unquote(str(v)))
            elif v.type == "NUMBER":
                values.append(self._num(v))
            else:
                values.append(str(v))
        return ast.Meta(str(key), values, span=sp)

    def timing(self, raw):
        sp, children = self._split(raw)
        unit = str(children[0])
        tempo = self._num(children[1]) if len(children) > 1 else None
        return ast.TimingDecl(unit, tempo, span=sp)

    def start_pose(self, raw):
        sp, assigns = self._split(raw)
        return ast.StartPose(list(assigns), span=sp)

    def phrase(self, raw):
        sp, children = self._split(raw)
        name, body = children
        return ast.Phrase(str(name), body, span=sp)

    def pose(self, raw):
        sp, children = self._split(raw)
        dur, *assigns = children
        return ast.Pose(self._num(dur), list(assigns), span=sp)

    def rest(self, raw):
        sp, children = self._split(raw)
        return ast.Rest(self._num(children[0]), span=sp)

    def assign(self, raw):  # NAME ":" symbol
        col, _, sym = raw
        end = _end_of(sym)
        return ast.Assign(str(col), sym, span=Span(self.f, col.line, col.column, end[0], end[1]))

    def direction(self, raw):  # HORIZONTAL LEVEL: the most frequent node, built directly
        h, lvl = raw
        key = (str(h), str(lvl))
        d = _DIRECTIONS.get(key)
        if d is None:
            d = _DIRECTIONS[key] = Direction(Horizontal(key[0]), Level(key[1]))
        return ast.DirectionSym(d, Span(self.f, h.line, h.column, lvl.end_line, lvl.end_column))

    def turn(self, raw):
        sp, children = self._split(raw)
        if len(children) == 2:
            side, deg = children
            value = Fraction(str(deg))
            value = value if str(side) == "left" else -value
        else:
            value = Fraction(str(children[0]))
        return ast.TurnSym(value, sp)

    def hold(self, raw):
        sp, children = self._split(raw)
        return ast.HoldSym(sp)

    def staff(self, raw):
        sp, columns = self._split(raw)
        return ast.Staff(list(columns), span=sp)

    def staff_column(self, raw):
        sp, children = self._split(raw)
        col, *entries = children
        return ast.StaffColumn(str(col), list(entries), span=sp)

    def staff_entry(self, raw):
        sp, children = self._split(raw)
        at = None
        if isinstance(children[0], ast.Number):
            at, children = children[0], children[1:]
        sym, dur = children
        return ast.StaffEntry(sym, self._num(dur), at, span=sp)

    def at(self, raw):
        sp, kids = self._split(raw)
        n = self._num(kids[0])
        return ast.Number(n.value, n.text, sp)

    def play(self, raw):
        sp, children = self._split(raw)
        return ast.Play(str(children[0]), span=sp)

    def use(self, raw):
        sp, children = self._split(raw)
        return ast.Use(str(children[0]), span=sp)

    def repeat(self, raw):
        sp, children = self._split(raw)
        n, body = children
        return ast.Repeat(self._num(n), body, span=sp)

    def mirror(self, raw):
        sp, children = self._split(raw)
        return ast.Mirror(children[0], span=sp)

    def variation(self, raw):
        sp, children = self._split(raw)
        *opts, body = children
        jitter = amplitude = None
        for kind, value in opts:
            if kind == "jitter":
                jitter = value
            else:
                amplitude = value
        return ast.Variation(jitter, amplitude, body, span=sp)

    def variation_option(self, raw):
        kind, value = self._split(raw)[1]
        if kind.type == "JITTER":
            n = ast.Number(Fraction(str(value)[:-1]), str(value), _tok_span(self.f, value))
            return ("jitter", n)
        return ("amplitude", self._num(value))

    def choose(self, raw):
        sp, blocks = self._split(raw)
        return ast.Choose(list(blocks), span=sp)

    def block(self, raw):
        sp, items = self._split(raw)
        return ast.Block(list(items), span=sp)


def _unquote(s: str) -> str:
    body = s[1:-1]
    if "\\" not in body:
        return body
    out, i = [], 0
    while i < len(body):
        c = body[i]
        if c == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            out.append({"n": "\n", "t": "\t"}.get(nxt, nxt))
            i += 2
        else:
            out.append(c)
            i += 1
    return "".join(out)


# --------------------------------------------------------------------------- comments


def _children(node) -> list:
    if isinstance(node, ast.Document):
        return node.scores
    if isinstance(node, ast.Score):
        return node.items
    if isinstance(node, ast.Block):
        return node.items
    if isinstance(node, ast.Staff):
        return node.columns
    if isinstance(node, ast.Phrase):
        return _children(node.body)
    if isinstance(node, (ast.Repeat, ast.Mirror, ast.Variation)):
        return _children(node.body)
    if isinstance(node, ast.Choose):
        return [it for b in node.alternatives for it in b.items]
    return []


def _footer_owner(node):
    if isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)):
        return node.body
    if isinstance(node, ast.Choose):
        return node.alternatives[-1] if node.alternatives else None
    if isinstance(node, (ast.Document, ast.Score, ast.Block, ast.Staff)):
        return node
    return None


def _attach_comments(doc: ast.Document, comments: list[Token], lines: list[str]) -> None:
    items = [(c.line, c.column, str(c).rstrip()) for c in comments]
    _attach(doc, items, lines)
    _mark_blanks(doc, lines)


def _attach(node, comments: list[tuple[int, int, str]], lines: list[str]) -> None:
    if isinstance(node, ast.Choose):
        _attach_choose(node, comments, lines)
        return
    kids = [k for k in _children(node) if k.span is not None]
    per_kid: dict[int, list] = {id(k): [] for k in kids}
    owner = _footer_owner(node)
    opener_line = owner.span.line if owner is not None and owner.span is not None else None
    for line, col, text in comments:
        if (hasattr(owner, "opener") and line == opener_line and owner.opener is None
                and not any(k.span.line == line for k in kids)):
            owner.opener = text  # `score x {  # ...`, `repeat 2 {  # ...`
            continue
        placed = False
        for k in kids:
            s = k.span
            if s.end_line == line and col >= s.end_col:
                if k.trailing is None:
                    k.trailing = text
                else:
                    k.trailing += " " + text
                placed = True
                break
            if s.line <= line <= s.end_line and _children(k) or (s.line < line < s.end_line and not _children(k) and _footer_owner(k) is not None):
                per_kid[id(k)].append((line, col, text))
                placed = True
                break
        if placed:
            continue
        following = [k for k in kids if k.span.line > line]
        if following:
            following[0].comments.append(text)
        else:
            owner = _footer_owner(node)
            if owner is not None:
                owner.footer.append(text)
            elif kids:
                kids[-1].comments.append(text)
    for k in kids:
        if per_kid[id(k)]:
            _attach(k, per_kid[id(k)], lines)


def _attach_choose(node: ast.Choose, comments: list[tuple[int, int, str]], lines: list[str]) -> None:
    """Alternatives are blocks on `choose {` / `} or {` lines: a comment on such a line
    opens that alternative; any other goes into the alternative that holds it."""
    blocks = [b for b in node.alternatives if b.span is not None]
    inner: dict[int, list] = {id(b): [] for b in blocks}
    for line, col, text in comments:
        opening = [b for b in blocks if b.span.line == line and b.opener is None]
        if opening:
            opening[0].opener = text
            continue
        holder = next((b for b in blocks if b.span.line <= line <= b.span.end_line), blocks[-1] if blocks else None)
        if holder is not None:
            inner[id(holder)].append((line, col, text))
    for b in blocks:
        if inner[id(b)]:
            _attach(b, inner[id(b)], lines)


def _mark_blanks(node, lines: list[str]) -> None:
    for k in _children(node):
        if k.span is None:
            continue
        top = k.span.line - len(k.comments)
        k.blank_before = top >= 2 and not lines[top - 2].strip()
        _mark_blanks(k, lines)


# --------------------------------------------------------------------------- syntax errors

_TERMINAL_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "PERCENT": "a percentage such as 10%",
    "STRING": 'a "string"',
    "HORIZONTAL": "a direction (place, forward, backward, left, right, left_forward, ...)",
    "LEVEL": "a level (high, middle or low)",
    "SIDE": "left or right",
    "TIMING_UNIT": "a timing unit (ms or beats)",
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "COLON": "':'",
    "COMMA": "','",
    "AT": "'@'",
    "JITTER": "jitter",
    "AMPLITUDE": "amplitude",
    "$END": "end of file",
}
_KEYWORDS = {"SCORE": "score", "POSE": "pose", "STAFF": "staff", "PHRASE": "phrase", "PLAY": "play",
             "USE": "use", "REPEAT": "repeat", "MIRROR": "mirror", "VARIATION": "variation",
             "CHOOSE": "choose", "START": "start", "TIMING": "timing", "HOLD": "hold", "TURN": "turn",
             "OR": "or"}
_LEVEL_WORDS = [lv.value for lv in Level]
_DIRECTION_WORDS = [h.value for h in Horizontal]


def _describe_expected(expected: set[str]) -> str:
    words = []
    for t in sorted(expected):
        if t in _KEYWORDS:
            continue
        words.append(_TERMINAL_WORDS.get(t, t.lower()))
    kws = sorted(_KEYWORDS[t] for t in expected if t in _KEYWORDS)
    if kws:
        words.append("a statement (" + ", ".join(kws) + ")" if len(kws) > 2 else " or ".join(kws))
    words = list(dict.fromkeys(words))
    if not words:
        return "something else"
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def _tok_text(tok: Token) -> str:
    return "end of file" if tok.type == "$END" else f"'{tok}'"


def _syntax_diagnostic(e: UnexpectedInput, text: str, filename: str) -> Diagnostic:
    line = getattr(e, "line", None) or 1
    col = getattr(e, "column", None) or 1
    if isinstance(e, UnexpectedEOF) or (isinstance(e, UnexpectedToken) and e.token.type == "$END"):
        lines = text.splitlines() or [""]
        line, col = len(lines), len(lines[-1]) + 1
        expected = set(getattr(e, "expected", ()) or ())
        code, msg, hint = "LAB-E003", f"unexpected end of file; expected {_describe_expected(expected)}", None
        if "RBRACE" in expected:
            code, msg, hint = "LAB-E011", "unexpected end of file: a '{' is never closed", "add the missing '}'"
        return Diagnostic(code, Severity.ERROR, msg, Span(filename, line, col, line, col + 1), hint)
    if isinstance(e, UnexpectedCharacters):
        ch = text[e.pos_in_stream] if e.pos_in_stream < len(text) else ""
        allowed = set(e.allowed or ())
        span = Span(filename, line, col, line, col + 1)
        if ch == '"':
            return Diagnostic("LAB-E007", Severity.ERROR, "unterminated string; expected a closing '\"' on the same line", span)
        word = _word_at(text, e.pos_in_stream)
        start = e.pos_in_stream
        while start > 0 and (text[start - 1].isalnum() or text[start - 1] == "_"):
            start -= 1
        if start < e.pos_in_stream and (ch.isalnum() or ch == "_"):  # glued to the previous word: "forwards"
            whole = _word_at(text, start)
            c0 = col - (e.pos_in_stream - start)
            return _bad_direction(whole, Span(filename, line, c0, line, c0 + len(whole)))
        if "LEVEL" in allowed and word:
            return _bad_level(word, Span(filename, line, col, line, col + len(word)))
        if "HORIZONTAL" in allowed and word:
            return _bad_direction(word, Span(filename, line, col, line, col + len(word)))
        if "PERCENT" in allowed:
            return Diagnostic("LAB-E012", Severity.ERROR, f"expected a percentage such as 10% after 'jitter', found '{word or ch}'", span)
        return Diagnostic("LAB-E002", Severity.ERROR, f"unexpected character '{ch}'; expected {_describe_expected(allowed)}", span)
    assert isinstance(e, UnexpectedToken)
    tok = e.token
    expected = set(e.expected or ())
    span = _tok_span(filename, tok)
    pos = tok.start_pos or 0
    if pos > 0 and (text[pos - 1].isalnum() or text[pos - 1] == "_") and str(tok)[:1].isalnum():
        start = pos
        while start > 0 and (text[start - 1].isalnum() or text[start - 1] == "_"):
            start -= 1
        whole = _word_at(text, start)
        c0 = col - (pos - start)
        return _bad_direction(whole, Span(filename, line, c0, line, c0 + len(whole)))
    whole = _word_at(text, pos)
    if tok.type in ("HORIZONTAL", "LEVEL", "SIDE") and len(whole) > len(str(tok)):
        # the error-recovery lexer split a name like `left_arm`: report the whole word
        tok = Token("NAME", whole, start_pos=pos, line=tok.line, column=tok.column, end_line=tok.line,
                    end_column=tok.column + len(whole))
        span = _tok_span(filename, tok)
    if "LEVEL" in expected:
        if not str(tok)[:1].isalpha():
            return Diagnostic("LAB-E013", Severity.ERROR, f"expected a level (high, middle or low), found {_tok_text(tok)}", span,
                              "a direction symbol is a direction and a level, e.g. 'forward middle'")
        return _bad_level(str(tok), span)
    if "HORIZONTAL" in expected and tok.type in ("NAME",) and "NAME" not in expected:
        return _bad_direction(str(tok), span)
    if tok.type == "LBRACE" and "NUMBER" in expected:
        return Diagnostic("LAB-E005", Severity.ERROR, "a pose needs a duration before '{'", span,
                          "write e.g. 'pose 500 { ... }' (milliseconds, or beats with 'timing beats')")
    if "COLON" in expected and tok.type != "COLON":
        return Diagnostic("LAB-E006", Severity.ERROR, f"expected ':' after the column name, found {_tok_text(tok)}", span,
                          "write 'column: direction level', e.g. 'left_arm: left high'")
    if "PERCENT" in expected:
        return Diagnostic("LAB-E012", Severity.ERROR, f"expected a percentage such as 10% after 'jitter', found {_tok_text(tok)}", span)
    if "COMMA" in expected and tok.type == "NAME" and "RBRACE" in expected:
        return Diagnostic("LAB-E009", Severity.ERROR, f"expected ',' or '}}' before {_tok_text(tok)}", span,
                          "separate the columns of a pose with commas")
    if "SCORE" in expected and tok.type != "SCORE":
        return Diagnostic("LAB-E010", Severity.ERROR, f"expected 'score NAME {{' at the top level, found {_tok_text(tok)}", span,
                          "every pose, phrase and staff goes inside a score")
    if "NUMBER" in expected and tok.type in ("HORIZONTAL", "NAME", "RBRACE", "COMMA", "HOLD") and "HORIZONTAL" not in expected:
        return Diagnostic("LAB-E004", Severity.ERROR, f"expected a duration (a number), found {_tok_text(tok)}", span,
                          "staff entries are 'direction level DURATION', e.g. 'left high 500'")
    return Diagnostic("LAB-E001", Severity.ERROR, f"unexpected {_tok_text(tok)}; expected {_describe_expected(expected)}", span)


def _word_at(text: str, pos: int) -> str:
    end = pos
    while end < len(text) and (text[end].isalnum() or text[end] in "_-"):
        end += 1
    return text[pos:end]


def _bad_level(word: str, span: Span) -> Diagnostic:
    hint = None
    if word.lower() == "normal":
        hint = "the published JSON's 'normal' is 'middle' here"
    else:
        close = difflib.get_close_matches(word.lower(), _LEVEL_WORDS, n=1)
        hint = f"did you mean '{close[0]}'?" if close else None
    return Diagnostic("LAB-E013", Severity.ERROR, f"'{word}' is not a level; expected high, middle or low", span, hint)


def _bad_direction(word: str, span: Span) -> Diagnostic:
    close = difflib.get_close_matches(word.lower().replace("-", "_").replace(" ", "_"), _DIRECTION_WORDS, n=1)
    hint = f"did you mean '{close[0]}'?" if close else "directions: " + ", ".join(_DIRECTION_WORDS)
    return Diagnostic("LAB-E008", Severity.ERROR, f"'{word}' is not a direction", span, hint)
