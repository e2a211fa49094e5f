"""Text -> AST. The grammar lives in ``laban.lark``; this module holds the builders (the
one code that knows its rule names), the comment attacher, and the translation of
lark's exceptions into diagnostics that say what was expected.

Valid text is parsed by :mod:`laban.lang.lalr` over the tables generated from lark's
analysis of the grammar (``lang/grammar_tables.py``; ``python -m laban.lang.parser
--write-tables`` regenerates them), without importing lark. lark itself parses what
the fast path cannot vouch for (every syntax error among it) and raises the located
error; the same builders turn its tree into the same AST.
"""

from __future__ import annotations

import difflib
import functools
import threading
from fractions import Fraction
from pathlib import Path

from laban.lang import ast
from laban.lang.directions import Direction, Horizontal, Level
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.fastinit import makers
from laban.lang.gcpause import gc_paused
from laban.lang.lalr import Lalr
from laban.lang.spans import Span

__all__ = ["parse", "parse_file", "GRAMMAR_PATH"]

GRAMMAR_PATH = Path(__file__).with_name("laban.lark")

# The terminals the builders receive; the others (braces, colons, keywords) are punctuation.
VALUE_TOKENS = frozenset({"NAME", "NUMBER", "STRING", "PERCENT", "HORIZONTAL", "LEVEL", "SIDE", "TIMING_UNIT",
                          "JITTER", "AMPLITUDE"})
_LARK_OPTIONS = dict(parser="lalr", keep_all_tokens=True, maybe_placeholders=False)

# lark's path collects comments with a lexer callback bound when the parser is built, so
# one lark parse runs at a time (the lock). The fast path needs no lock.
_COMMENT_SINK: list = []
_LOCK = threading.Lock()


@functools.lru_cache(maxsize=1)
def _lark():
    # cache=True: lark keeps the analysed grammar in the temp directory (keyed on the
    # grammar and the options): 0.165 s -> 0.014 s per process that needs lark.
    from lark import Lark

    return Lark.open(str(GRAMMAR_PATH), lexer_callbacks={"COMMENT": _COMMENT_SINK.append}, cache=True, **_LARK_OPTIONS)


def tables_source() -> str:
    """The source of ``lang/grammar_tables.py`` for the grammar as it is now."""
    from laban.lang.lalr import generate

    return generate(_lark(), VALUE_TOKENS, GRAMMAR_PATH.read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=1)
def _fast() -> Lalr:
    from laban.lang import grammar_tables as tables

    if tables.GRAMMAR != GRAMMAR_PATH.read_text(encoding="utf-8") or tables.KEEP != VALUE_TOKENS:
        # the grammar changed since the tables were written: generate them now (slower;
        # tests/test_lang_fastparse.py fails until they are written again)
        import types

        tables = types.ModuleType("laban.lang.grammar_tables_live")
        exec(compile(tables_source(), "<grammar tables>", "exec"), tables.__dict__)
    return Lalr(tables, _BUILDERS)


MAX_NESTING = 64  # blocks (repeat, mirror, variation, phrase, choose) inside each other, at most


@gc_paused  # thousands of objects that all stay alive: no collection passes over them meanwhile
def parse(text: str, filename: str = "<string>") -> ast.Document:
    """Parse .lab source. Raises :class:`LabanError` with a located diagnostic."""
    res = _fast().parse(text, filename)  # None: let lark itself say what is wrong
    if res is None:
        res = _parse_with_lark(text, filename)
    doc, comments = res
    doc.filename = filename
    doc.source = text
    deep = _too_deep_node(doc)
    if deep is not None:
        raise LabanError(_too_deep(deep.span, text, filename), {filename: text})
    _attach_comments(doc, comments, text.splitlines())
    return doc


def _parse_with_lark(text: str, filename: str) -> tuple[ast.Document, list[tuple[int, int, str]]]:
    from lark.exceptions import UnexpectedInput

    lark = _lark()
    with _LOCK:
        _COMMENT_SINK.clear()
        try:
            tree = lark.parse(text)
        except UnexpectedInput as e:
            raise LabanError(_syntax_diagnostic(e, text, filename), {filename: text}) from None
        except RecursionError:
            raise LabanError(_too_deep(None, text, filename), {filename: text}) from None
        finally:
            comments = [(c.line, c.column, str(c)) for c in _COMMENT_SINK]
            _COMMENT_SINK.clear()
    try:
        doc, _ = _from_lark(tree, filename)
    except LabanError as e:
        raise LabanError(e.diagnostics, {filename: text}) from None
    except RecursionError:
        raise LabanError(_too_deep(None, text, filename), {filename: text}) from None
    return doc, comments


def _from_lark(tree, f: str):
    """(the builders' value of a lark tree built with keep_all_tokens, its position): the
    children the fast path gives a rule (punctuation dropped, ``_rule`` children already
    spliced by lark), its span from its first token to its last."""
    kids, first, last = [], None, None
    for c in tree.children:
        if hasattr(c, "children"):
            v, p = _from_lark(c, f)
            kids.append(v)
        else:
            p = (c.line, c.column, c.end_line, c.end_column, str(c))
            if c.type in VALUE_TOKENS:
                kids.append(p)
        if p is not None:
            first = first or p
            last = p
    pos = None if first is None else (first[0], first[1], last[2], last[3])
    return _BUILDERS[tree.data](kids, f, pos), pos


_BLOCKS = (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation, ast.Choose, ast.Block)


def _too_deep_node(doc: ast.Document):
    """The first block nested deeper than MAX_NESTING, or None (an iterative walk: the
    passes after the parser recurse once per level and must not meet a deeper tree).
    Only blocks hold blocks, so only they are walked into."""
    stack = [(n, 0) for s in doc.scores for n in s.items if type(n) in _NESTED]
    while stack:
        node, depth = stack.pop()
        depth += 1
        if depth > MAX_NESTING:
            return node
        stack += [(c, depth) for c in _children(node) if type(c) in _NESTED]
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


# --------------------------------------------------------------------------- builders
# One function per named rule of laban.lark: (children, file name, position) -> AST node.
# Children are nodes, lists and tokens; a position is (line, col, end line, end col, ...),
# 1-based with the end column exclusive (lark's), a token (line, col, end line, end col,
# text): it is its own position. Which
# terminal a token is follows from its place in the rule (and, for a metadata value, from
# its first character: laban.lark's STRING, NUMBER and NAME start differently).

_FRACTIONS: dict[str, Fraction] = {}  # number text -> value (Fractions are immutable; parsing one is slow)
_DIRECTIONS: dict[tuple[str, str], Direction] = {}  # (horizontal, level) words -> Direction (frozen)
_tuple = tuple.__new__  # Span(...) without its Python __new__: tuple.__new__(Span, fields)


def _span(f: str, p) -> Span | None:
    """The Span of position ``p`` in file ``f``."""
    if p is None:
        return None
    return _tuple(Span, (f, p[0], p[1], p[2], p[3]))


def _fraction(tok, f: str) -> Fraction:
    text = tok[4]
    v = _FRACTIONS.get(text)
    if v is None:
        try:
            v = Fraction(text)
        except ZeroDivisionError:
            raise LabanError(Diagnostic("LAB-E014", Severity.ERROR, f"'{text}' is not a number: its denominator is zero",
                                        _span(f, tok), "write a fraction such as 3/2")) from None
        if len(_FRACTIONS) < 4096:
            _FRACTIONS[text] = v
    return v


# The most frequent nodes' makers: ast.X(...) without the class call (the same node; see
# laban.lang.fastinit.makers). The others are made by their classes.
(_Assign, _DirectionSym, _Number, _Pose, _Meta, _Score, _StartPose, _TimingDecl, _Rest, _TurnSym, _Document) = makers(
    ast.Assign, ast.DirectionSym, ast.Number, ast.Pose, ast.Meta, ast.Score, ast.StartPose, ast.TimingDecl, ast.Rest, ast.TurnSym, ast.Document)


def _number(tok, f: str) -> ast.Number:
    return _Number(_fraction(tok, f), tok[4], _span(f, tok))


def _start(k, f, p):
    return _Document(k, span=_span(f, p))


def _score(k, f, p):
    name = k[0]
    return _Score(name[4], k[1:], span=_span(f, p), name_span=_span(f, name))


def _meta(k, f, p):
    values: list[str | ast.Number] = []
    for v in k[1:]:
        c = v[4][0]
        if c == '"':  # STRING
            values.append(_unquote(v[4]))
        elif c == "-" or c.isdigit():  # NUMBER
            values.append(_number(v, f))
        else:  # NAME
            values.append(v[4])
    return _Meta(k[0][4], values, span=_span(f, p))


def _timing(k, f, p):
    return _TimingDecl(k[0][4], _number(k[1], f) if len(k) > 1 else None, span=_span(f, p))


def _start_pose(k, f, p):
    return _StartPose(k, span=_span(f, p))


def _phrase(k, f, p):
    return ast.Phrase(k[0][4], k[1], span=_span(f, p))


def _pose(k, f, p):
    return _Pose(_number(k[0], f), k[1:], span=_span(f, p))


def _rest(k, f, p):
    return _Rest(_number(k[0], f), span=_span(f, p))


def _assign(k, f, p):  # NAME ":" symbol; _span inlined (this and _direction are half the nodes)
    return _Assign(k[0][4], k[1], span=_tuple(Span, (f, p[0], p[1], p[2], p[3])))


def _direction(k, f, p):  # HORIZONTAL LEVEL: the most frequent node
    key = (k[0][4], k[1][4])
    d = _DIRECTIONS.get(key)
    if d is None:
        d = _DIRECTIONS[key] = Direction(Horizontal(key[0]), Level(key[1]))
    return _DirectionSym(d, _tuple(Span, (f, p[0], p[1], p[2], p[3])))  # _span(f, p), inlined


def _turn(k, f, p):
    if len(k) == 2:
        value = _fraction(k[1], f)
        value = value if k[0][4] == "left" else -value
    else:
        value = _fraction(k[0], f)
    return _TurnSym(value, _span(f, p))


def _hold(k, f, p):
    return ast.HoldSym(_span(f, p))


def _staff(k, f, p):
    return ast.Staff(k, span=_span(f, p))


def _staff_column(k, f, p):
    return ast.StaffColumn(k[0][4], k[1:], span=_span(f, p))


def _staff_entry(k, f, p):
    at = None
    if isinstance(k[0], ast.Number):
        at, k = k[0], k[1:]
    return ast.StaffEntry(k[0], _number(k[1], f), at, span=_span(f, p))


def _at(k, f, p):
    return _Number(_fraction(k[0], f), k[0][4], _span(f, p))


def _play(k, f, p):
    return ast.Play(k[0][4], span=_span(f, p))


def _use(k, f, p):
    return ast.Use(k[0][4], span=_span(f, p))


def _repeat(k, f, p):
    return ast.Repeat(_number(k[0], f), k[1], span=_span(f, p))


def _mirror(k, f, p):
    return ast.Mirror(k[0], span=_span(f, p))


def _variation(k, f, p):
    jitter = amplitude = None
    for kind, value in k[:-1]:
        if kind == "jitter":
            jitter = value
        else:
            amplitude = value
    return ast.Variation(jitter, amplitude, k[-1], span=_span(f, p))


def _variation_option(k, f, p):
    kind, value = k
    if kind[4] == "jitter":  # JITTER PERCENT (else AMPLITUDE NUMBER)
        text = value[4]
        return ("jitter", _Number(_fraction((*value[:4], text[:-1]), f), text, _span(f, value)))
    return ("amplitude", _number(value, f))


def _choose(k, f, p):
    return ast.Choose(k, span=_span(f, p))


def _block(k, f, p):
    return ast.Block(k, span=_span(f, p))


_BUILDERS = {name[1:]: fn for name, fn in list(globals().items())
             if name[1:] in {"start", "score", "meta", "timing", "start_pose", "phrase", "pose", "rest", "assign",
                             "direction", "turn", "hold", "staff", "staff_column", "staff_entry", "at", "play", "use",
                             "repeat", "mirror", "variation", "variation_option", "choose", "block"}
             and name.startswith("_") and callable(fn)}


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
    get = _CHILDREN.get(type(node))
    return get(node) if get is not None else []


_CHILDREN = {
    ast.Document: lambda n: n.scores,
    ast.Score: lambda n: n.items,
    ast.Block: lambda n: n.items,
    ast.Staff: lambda n: n.columns,
    ast.Phrase: lambda n: n.body.items,
    ast.Repeat: lambda n: n.body.items,
    ast.Mirror: lambda n: n.body.items,
    ast.Variation: lambda n: n.body.items,
    ast.Choose: lambda n: [it for b in n.alternatives for it in b.items],
}
_NESTED = frozenset(_BLOCKS)


def _footer_owner(node):
    if isinstance(node, (ast.Phrase, ast.Repeat, ast.Mirror, ast.Variation)):
        return node.body
    if isinstance(node, ast.Choose):
        return node.alternatives[-1] if node.alternatives else None
    if isinstance(node, (ast.Document, ast.Score, ast.Block, ast.Staff)):
        return node
    return None


def _attach_comments(doc: ast.Document, comments: list[tuple[int, int, str]], lines: list[str]) -> None:
    items = [(line, col, text.rstrip()) for line, col, text in comments]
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
        if type(k) in _CHILDREN:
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


def _tok_span(filename: str, tok) -> Span:
    """The span of a lark Token."""
    return Span(filename, tok.line, tok.column, tok.end_line or tok.line, tok.end_column or tok.column + len(tok))


def _tok_text(tok) -> str:
    return "end of file" if tok.type == "$END" else f"'{tok}'"


def _syntax_diagnostic(e, text: str, filename: str) -> Diagnostic:
    """The diagnostic of one of lark's UnexpectedInput exceptions."""
    from lark import Token
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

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


if __name__ == "__main__":  # python -m laban.lang.parser --write-tables
    import argparse

    ap = argparse.ArgumentParser(description="write lang/grammar_tables.py from laban.lark (lark's analysis)")
    ap.add_argument("--write-tables", action="store_true", help="write the file (default: print it)")
    args = ap.parse_args()
    src = tables_source()
    if args.write_tables:
        Path(__file__).with_name("grammar_tables.py").write_text(src, encoding="utf-8")
    else:
        print(src, end="")
