"""A lean driver for lark's own LALR tables: the fast path of :func:`laban.lang.parser.parse`.

lark spends most of a parse of valid .lab text on per-token bookkeeping (its contextual
lexer re-scans whitespace token by token, builds a state object per token, and its
parser loop re-reads its configuration on every token): about 20 us per token, 0.5 MB/s
on the bundled library. This module runs the *same* analysed grammar (lark's parse
table, lark's per-state lexers, the one transformer) with less overhead (on this 2-core machine, under load: 150-190 ms -> 50-70 ms of CPU for the
library's 9000 tokens):

* one master regular expression splits the text into whitespace, comments, strings and
  candidate tokens (numbers, percentages, words, punctuation), a single left-to-right
  pass that never backtracks;
* the terminal of each candidate in the parser's current state is what lark's own
  contextual lexer for that state says, asked once per (lexer, text) and remembered
  (most words of a score are the same few dozen);
* a plain shift/reduce loop over lark's table calls the transformer's methods with the
  children lark's tree builder would give them (``_rule`` children spliced in, every
  token kept: the parser is built with ``keep_all_tokens``).

It builds the same tree as lark, or nothing: whenever anything is not
certain (a candidate that lark's lexer would split or does not know, a terminal the state
has no action for, a transformer method that raises, a character the master expression does not
know) it gives up and returns None, and the caller parses with lark itself, which then
produces the located syntax error. Errors are rare, so they may be slow.
"""

from __future__ import annotations

import re
from typing import Any

from lark import Lark, Token
from lark.parsers.lalr_analysis import Shift
from lark.utils import TextSlice

__all__ = ["FastLalr"]

# lark's common.WS, then the grammar's COMMENT (group 1) or one candidate token (group 2):
# a STRING, a percentage before a number (both start with digits), a word, a punctuation mark.
_MASTER = re.compile(
    r'[ \t\f\r\n]*(?:(#[^\n]*)'
    r'|("(?:[^"\\\n]|\\.)*"|\d+(?:\.\d+)?%|-?\d+(?:\.\d+)?(?:/\d+)?|[A-Za-z_][A-Za-z0-9_]*|[{}:,@]))'
)


class _Unsure(Exception):
    """The fast path cannot vouch for the result: parse with lark instead."""


def _reduction(rule: Any, transformer: Any) -> tuple[Any, tuple[int, ...], int] | None:
    """What lark's tree builder does on reducing ``rule`` with ``keep_all_tokens`` (every
    token kept): the children of ``_rule`` / ``__rule_star_N`` symbols are spliced in
    (lark's ChildFilter), then the transformer method named after the rule gets them; a
    ``_rule`` has no method and hands its children up. (method or None, spliced child
    positions, size); None if the rule needs more than that (an alias, a template,
    ``?rule``, a ``_rule`` with a method, a rule without one): then the fast path is off."""
    o = rule.options
    if rule.alias or o.template_source or o.expand1 or not o.keep_all_tokens:
        return None
    name = rule.origin.name
    method = getattr(transformer, name, None)
    inline = name.startswith("_")
    if inline == (method is not None) or (method is not None and getattr(method, "visit_wrapper", None)):
        return None
    spliced = tuple(i for i, sym in enumerate(rule.expansion) if not sym.is_term and sym.name.startswith("_"))
    return method, spliced, len(rule.expansion)


_new_str = str.__new__


def _token(type_: str, value: str, start: int, line: int, col: int, end: int) -> Token:
    """lark's Token with every field lark's lexer sets (without its __new__'s keyword handling)."""
    t = _new_str(Token, value)
    t.type, t.value, t.start_pos, t.end_pos = type_, value, start, end
    t.line, t.column, t.end_line, t.end_column = line, col, line, col + (end - start)
    return t


class FastLalr:
    """Parse with ``lark``'s analysed LALR grammar (built with ``parser="lalr"``, the
    contextual lexer, a transformer, ``COMMENT`` ignored with a lexer callback)."""

    def __init__(self, lark: Lark, transformer: Any, start: str = "start"):
        inner = lark.parser.parser.parser  # ParsingFrontend -> LALR_Parser -> _Parser
        table = inner.parse_table
        self._states = table.states
        self._start = table.start_states[start]
        self._end = table.end_states[start]
        self._lexers = lark.parser.lexer.lexers  # parser state -> lark's BasicLexer for it
        rules = {rule: _reduction(rule, transformer) for st in self._states.values()
                 for action, rule in st.values() if action is not Shift}
        self.usable = all(r is not None for r in rules.values()) and not lark.options.postlex
        # per state: terminal or rule name -> (True, next state) | (False, method, spliced, size, rule name)
        self._table = {state: {name: (True, arg) if action is Shift else (False, *(rules[arg] or (None, (), 0)), arg.origin.name)
                               for name, (action, arg) in acts.items()}
                       for state, acts in self._states.items()}
        # per state: token text -> terminal ("" if lark's lexer would not take it whole);
        # shared by the states that share a lexer
        by_lexer: dict[int, dict[str, str]] = {}
        self._kinds = {state: by_lexer.setdefault(id(lx), {}) for state, lx in self._lexers.items()}

    @staticmethod
    def _ask_lark(lexer: Any, value: str) -> str:
        """The terminal lark's contextual lexer gives ``value`` in a state of ``lexer``,
        or "" unless it takes the whole of ``value`` as one token."""
        res = lexer.match(TextSlice(value, 0, len(value)), 0)  # builds lexer.callback too
        if not res or res[0] != value or res[1] in lexer.ignore_types or res[1] == "COMMENT":
            return ""
        tok = Token(res[1], value, 0, 1, 1)
        cb = lexer.callback.get(tok.type)
        if cb is not None:
            tok = cb(tok)  # the keyword check of NAME (lark's UnlessCallback): pure
        return tok.type

    def parse(self, text: str) -> tuple[Any, list[Token]] | None:
        """(the transformer's result, the comment tokens) or None: parse with lark."""
        try:
            return self._parse(text)
        except _Unsure:
            return None
        except Exception:  # a transformer method raised: lark reports it the way the caller expects
            return None

    def _parse(self, text: str) -> tuple[Any, list[Token]] | None:
        if not self.usable:
            return None
        table, end_state, kinds, new_str = self._table, self._end, self._kinds, _new_str
        state_stack = [self._start]
        value_stack: list[Any] = []
        comments: list[Token] = []
        line, line_start, pos = 1, 0, 0
        for m in _MASTER.finditer(text):
            start = m.start(m.lastindex)
            nl = text.count("\n", pos, start)  # the whitespace before the token
            if nl:
                line += nl
                line_start = text.rindex("\n", pos, start) + 1
            if m.start() != pos:
                raise _Unsure  # a character no token starts with
            pos = m.end()
            value = m.group(m.lastindex)
            col = start - line_start + 1
            if m.lastindex == 1:
                comments.append(_token("COMMENT", value, start, line, col, pos))
                continue
            state = state_stack[-1]
            known = kinds[state]
            type_ = known.get(value)
            if type_ is None:
                type_ = known[value] = self._ask_lark(self._lexers[state], value)
            if not type_:
                raise _Unsure
            tok = new_str(Token, value)  # = _token(...), inlined: this loop runs once per token
            tok.type, tok.value, tok.start_pos, tok.end_pos = type_, value, start, pos
            tok.line, tok.column, tok.end_line, tok.end_column = line, col, line, col + (pos - start)
            while True:
                act = table[state].get(type_)
                if act is None:
                    raise _Unsure
                if act[0]:  # shift
                    state_stack.append(act[1])
                    value_stack.append(tok)
                    break
                _, method, spliced, size, origin = act  # = _reduce(...), inlined
                if size:
                    s = value_stack[-size:]
                    del state_stack[-size:]
                    del value_stack[-size:]
                    if spliced:
                        s = _splice(s, spliced)
                else:
                    s = []
                nxt = table[state_stack[-1]].get(origin)
                if nxt is None or not nxt[0]:
                    raise _Unsure
                value_stack.append(method(s) if method is not None else s)
                state = nxt[1]
                state_stack.append(state)
        if text[pos:].strip(" \t\f\r\n"):
            raise _Unsure
        while True:
            act = table[state_stack[-1]].get("$END")
            if act is None or act[0]:
                raise _Unsure
            if _reduce(act, table, state_stack, value_stack) == end_state:
                return value_stack[-1], comments


def _reduce(act: tuple, table: dict, state_stack: list[int], value_stack: list[Any]) -> int:
    _, method, spliced, size, origin = act
    if size:
        s = value_stack[-size:]
        del state_stack[-size:]
        del value_stack[-size:]
        if spliced:
            s = _splice(s, spliced)
    else:
        s = []
    nxt = table[state_stack[-1]].get(origin)
    if nxt is None or not nxt[0]:
        raise _Unsure
    value_stack.append(method(s) if method is not None else s)
    state_stack.append(nxt[1])
    return nxt[1]


def _splice(children: list, spliced: tuple[int, ...]) -> list:
    if spliced[0] == 0:  # left recursion (`__x_star_N: __x_star_N item`): extend the list in place, as lark does
        out = children[0]
        start = 1
    else:
        out = children[: spliced[0]]
        start = spliced[0]
    for i in range(start, len(children)):
        if i in spliced:
            out.extend(children[i])
        else:
            out.append(children[i])
    return out
