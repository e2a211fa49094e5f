"""A lean LALR driver over tables generated from lark's analysis of the grammar: the fast
path of :func:`laban.lang.parser.parse`.

lark stays the grammar's source of truth: :func:`generate` reads lark's own LALR table,
its per-state (contextual) lexers and its rules, and writes them out as a Python module
(``lang/grammar_tables.py``, regenerated with ``python -m laban.lang.parser
--write-tables``; a test checks it is current). Parsing valid text then needs no lark at
all (importing lark and loading its analysis is most of a fresh ``laban fmt``), and the
loop does less per token than lark's:

* one master regular expression splits the text into whitespace, comments, strings and
  candidate tokens (numbers, percentages, words, punctuation), a single left-to-right
  pass that never backtracks;
* the terminal of each candidate in the parser's current state is what lark's contextual
  lexer for that state says (the same regular expressions, run the way lark runs them,
  asked once per lexer and text, then remembered);
* a plain shift/reduce loop over lark's table; tokens are tuples, positions ride on a
  parallel stack (a node's span is its first symbol's start and its last symbol's end),
  punctuation is dropped at the shift, the children of ``_rule`` / ``__rule_star_N``
  symbols are spliced in by a small generated function per rule (what lark's tree
  builder does with ``keep_all_tokens``), and the rule's builder gets the rest.

It builds what the builders make of lark's own parse tree, or nothing: whenever anything
is not certain (a candidate that lark's lexer would split or does not know, a terminal
the state has no action for, a builder that raises, a character the master expression
does not know) it returns None and the caller parses with lark itself, which then
produces the located syntax error. Errors are rare, so they may be slow.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from types import ModuleType
from typing import Any, Callable, Mapping

__all__ = ["Lalr", "Source", "generate"]

# lark's common.WS (group 1), then the grammar's COMMENT (group 2) or one candidate token
# (group 3): a STRING, a percentage before a number (both start with digits), a word, a
# punctuation mark. findall() gives the three texts of each match; their lengths add up to
# the offsets (a character no alternative takes stops the sum short of the text's end).
_MASTER = re.compile(
    r'([ \t\f\r\n]*)(?:(#[^\n]*)'
    r'|("(?:[^"\\\n]|\\.)*"|\d+(?:\.\d+)?%|-?\d+(?:\.\d+)?(?:/\d+)?|[A-Za-z_][A-Za-z0-9_]*|[{}:,@]))'
)
_WS = " \t\f\r\n"
_KNOWN_MAX = 4096  # remembered (lexer, text) -> terminal answers per lexer, at most

Builder = Callable[[list, "Source", "tuple[int, int] | None"], Any]


class _Unsure(Exception):
    """The fast path cannot vouch for the result: parse with lark instead."""


class _Lexer:
    """lark's BasicLexer for one set of terminals, as data: its scanner's terminals in
    lark's order (a literal, or a regular expression compiled when first needed and shared
    by every lexer), its ignored terminals and its keyword callbacks (UnlessCallback: a
    NAME that is a keyword's literal becomes that keyword)."""

    _compiled: dict[str, re.Pattern] = {}

    def __init__(self, terminals, ignore, unless):
        self._terminals = terminals  # ((name, literal or None, regexp or None), ...)
        self._ignore = frozenset(ignore)
        self._unless = {name: dict(words) for name, words in unless}

    def _regexp(self, source: str) -> re.Pattern:
        got = self._compiled.get(source)
        if got is None:
            got = self._compiled[source] = re.compile(source)
        return got

    def terminal(self, value: str) -> str:
        """The terminal lark's lexer gives ``value``, or "" unless it takes the whole of
        ``value`` as one non-ignored token. lark's scanner is one alternation of the
        terminals in this order: the first that matches at 0 wins (a literal matches
        where the text starts with it); then the keyword callback."""
        for name, literal, regexp in self._terminals:
            if literal is not None:
                if value.startswith(literal):
                    found = literal
                    break
            else:
                m = self._regexp(regexp).match(value)
                if m:
                    found = m.group(0)
                    break
        else:
            return ""
        if found != value or name in self._ignore:
            return ""
        words = self._unless.get(name)
        return words.get(value, name) if words else name


class Lalr:
    """The parser of one generated tables module (see :func:`generate`) with a builder per
    named rule: ``builders[rule](children, source, (start offset, end offset))``; a token
    child is (start offset, end offset, text): its position is the first two."""

    def __init__(self, tables: ModuleType, builders: Mapping[str, Builder]):
        self._actions = tables.ACTIONS
        self._start = tables.START
        self._end = tables.END
        self._keep = tables.KEEP
        lexers = [_Lexer(*spec) for spec in tables.LEXERS]
        self._lexer_of = tuple(lexers[i] for i in tables.LEXER_OF)
        known: list[dict[str, str]] = [{} for _ in lexers]
        self._kinds = tuple(known[i] for i in tables.LEXER_OF)
        rules = []
        self.usable = True
        for (origin, size), kids in zip(tables.RULES, tables.KIDS):
            build = None
            if not origin.startswith("_"):
                build = builders.get(origin)
                if build is None:
                    self.usable = False
            rules.append((origin, size, kids, build))
        self._rules = tuple(rules)

    def parse(self, text: str, filename: str) -> tuple[Any, list[tuple[int, int, str]]] | None:
        """(the start rule's value, the comments as (line, col, text)) or None: parse with lark."""
        if not self.usable:
            return None
        try:
            return self._parse(text, filename)
        except _Unsure:
            return None
        except Exception:  # a builder raised (e.g. a zero denominator): lark's path reports it
            return None

    def _terminal(self, state: int, value: str) -> str:
        type_ = self._lexer_of[state].terminal(value)
        known = self._kinds[state]
        if len(known) < _KNOWN_MAX:
            known[value] = type_
        return type_

    def _parse(self, text: str, filename: str) -> tuple[Any, list[tuple[int, int, str]]]:
        acts, rules, kinds, end = self._actions, self._rules, self._kinds, self._end
        f = Source(filename, text)
        state = self._start
        states = [state]
        vals: list[Any] = []
        poss: list[Any] = []
        comments: list[tuple[int, str]] = []
        pos = 0
        for ws, comment, value in _MASTER.findall(text):
            start = pos + len(ws)
            if comment:
                pos = start + len(comment)
                comments.append((start, comment))
                continue
            pos = start + len(value)
            type_ = kinds[state].get(value)
            if not type_:
                if type_ is None:
                    type_ = self._terminal(state, value)
                if not type_:
                    raise _Unsure
            # a token is its own position: (start, end, text); the rules' children
            # functions leave out the punctuation
            tok = (start, pos, value)
            while True:
                a = acts[state].get(type_)
                if a is None:
                    raise _Unsure
                if a >= 0:  # shift
                    state = a
                    states.append(a)
                    vals.append(tok)
                    poss.append(tok)
                    break
                origin, size, kids, build = rules[~a]
                if kids is None:  # a transparent `_rule: x`: only the state changes
                    state = acts[states[-2]][origin]
                    states[-1] = state
                elif size == 1:  # the top symbol becomes the rule's: nothing else moves
                    state = acts[states[-2]][origin]
                    states[-1] = state
                    vals[-1] = kids(vals) if build is None else build(kids(vals), f, poss[-1])
                else:
                    if size:
                        x = kids(vals)
                        np = (poss[-size][0], poss[-1][1])
                        del vals[-size:], poss[-size:], states[-size:]
                    else:
                        x, np = [], None
                    state = acts[states[-1]][origin]
                    states.append(state)
                    vals.append(x if build is None else build(x, f, np))
                    poss.append(np)
        if text[pos:].strip(_WS):
            raise _Unsure  # a gap (a character no token starts with) or trailing garbage
        while True:
            a = acts[state].get("$END")
            if a is None or a >= 0:
                raise _Unsure
            origin, size, kids, build = rules[~a]
            if kids is None:
                state = acts[states[-2]][origin]
                states[-1] = state
                continue
            if size:
                x = kids(vals)
                np = (poss[-size][0], poss[-1][1])
                del vals[-size:], poss[-size:], states[-size:]
            else:
                x, np = [], None
            state = acts[states[-1]][origin]
            states.append(state)
            vals.append(x if build is None else build(x, f, np))
            poss.append(np)
            if state == end:  # as lark: the start rule reduced on $END
                return vals[-1], [(*f.line_col(at), c) for at, c in comments]


class Source:
    """The file name and text a parse builds spans for: offsets -> (line, col) as lark
    counts them (1-based; a line ends after its '\\n')."""

    __slots__ = ("name", "starts")

    def __init__(self, name: str, text: str):
        self.name = name
        self.starts = [0]
        if "\n" in text:
            self.starts += [m.end() for m in _NEWLINE.finditer(text)]

    def line_col(self, offset: int) -> tuple[int, int]:
        line = bisect_right(self.starts, offset)
        return line, offset - self.starts[line - 1] + 1


_NEWLINE = re.compile("\n")


# --------------------------------------------------------------------------- generator


def _plan(rule: Any, keep: frozenset[str], transparent: set[str]) -> str:
    """Per expansion symbol: 'k' keep, 'd' drop (punctuation), 's' splice (a ``_rule``'s
    list of children; a transparent one hands up its one child as it is)."""
    out = []
    for sym in rule.expansion:
        name = str(sym.name)
        if sym.is_term:
            out.append("k" if name in keep else "d")
        else:
            out.append("s" if name.startswith("_") and name not in transparent else "k")
    return "".join(out)


def _transparent(rules: list, keep: frozenset[str]) -> set[str]:
    """The ``_rule``s whose every alternative is one kept symbol (``_symbol: direction |
    turn | hold``): lark splices the one child into the parent, so the child itself can
    stand for the rule's list and reducing it only changes the state."""
    by_origin: dict[str, list] = {}
    for r in rules:
        by_origin.setdefault(str(r.origin.name), []).append(r)
    out: set[str] = set()
    changed = True
    while changed:
        changed = False
        for name, alts in by_origin.items():
            if name in out or not name.startswith("_"):
                continue
            if all(len(r.expansion) == 1 and _plan(r, keep, out) == "k" for r in alts):
                out.add(name)
                changed = True
    return out


def _kids_source(name: str, plan: str) -> str:
    """A function of the value stack returning the rule's children (its symbols are the
    top ``len(plan)`` entries). A leading spliced list is extended in place, as lark's
    ChildFilter does for left recursion (no copy per item of a long list)."""
    n = len(plan)
    items = [(c, f"v[{i - n}]") for i, c in enumerate(plan) if c != "d"]
    if not items:
        return f"def {name}(v):\n    return []\n"
    if items[0][0] == "s":
        head, rest = items[0][1], items[1:]
        if not rest:
            return f"def {name}(v):\n    return {head}\n"
        disp = ", ".join(("*" if c == "s" else "") + e for c, e in rest)
        return f"def {name}(v):\n    x = {head}\n    x += [{disp}]\n    return x\n"
    disp = ", ".join(("*" if c == "s" else "") + e for c, e in items)
    return f"def {name}(v):\n    return [{disp}]\n"


def generate(lark: Any, keep: frozenset[str], grammar_text: str) -> str:
    """The source of a tables module for :class:`Lalr` from an analysed ``lark.Lark``
    (``parser="lalr"``, contextual lexer, ``keep_all_tokens=True``,
    ``maybe_placeholders=False``). ``keep``: the terminals the builders receive (the others
    are punctuation). States are renumbered in a canonical order (breadth first from the
    start state, symbols by name), so the output does not depend on lark's set order."""
    from lark.lexer import PatternStr, UnlessCallback
    from lark.parsers.lalr_analysis import Shift

    if lark.options.postlex is not None:
        raise ValueError("a postlexer is not supported by the fast path")
    table = lark.parser.parser.parser.parse_table
    (start_name,) = table.start_states
    start = table.start_states[start_name]
    order, seen = [start], {start}
    for st in order:
        for sym in sorted(table.states[st]):
            action, arg = table.states[st][sym]
            if action is Shift and arg not in seen:
                seen.add(arg)
                order.append(arg)
    number = {st: i for i, st in enumerate(order)}

    rules = sorted({arg for acts in table.states.values() for action, arg in acts.values() if action is not Shift},
                   key=lambda r: (str(r.origin.name), tuple(str(s.name) for s in r.expansion)))
    rule_no = {r: i for i, r in enumerate(rules)}
    empty = {str(r.origin.name) for r in rules if not r.expansion}
    for r in rules:
        o = r.options
        if r.alias or o.template_source or o.expand1 or not o.keep_all_tokens:
            raise ValueError(f"rule {r.origin.name}: aliases, templates and ?rules are not supported by the fast path")
        if any(str(s.name) in empty for s in r.expansion):
            raise ValueError(f"rule {r.origin.name} holds {sorted(empty)}, which may be empty: a node would have no position")

    actions = []
    for st in order:
        acts = {}
        for sym in sorted(table.states[st]):
            action, arg = table.states[st][sym]
            acts[str(sym)] = number[arg] if action is Shift else ~rule_no[arg]
        actions.append(acts)

    lexer_ids: dict[tuple, int] = {}  # one entry per distinct lexer (lark keeps one per set of accepted terminals)
    lexers = []
    lexer_of = []
    for st in order:
        lx = lark.parser.lexer.lexers[st]
        scanner = lx.scanner  # builds lx.callback too
        if len(scanner._mres) != 1 or lx.g_regex_flags:
            raise ValueError("a lexer of more than one expression or with flags is not supported by the fast path")
        unless = []
        for name in sorted(lx.callback):
            cb = lx.callback[name]
            if isinstance(cb, UnlessCallback):
                words = []
                for t in cb.scanner.terminals:
                    if not isinstance(t.pattern, PatternStr) or t.pattern.flags:
                        raise ValueError(f"keyword {t.name} is not a plain literal: not supported by the fast path")
                    words.append((t.pattern.value, str(t.name)))
                unless.append((str(name), tuple(words)))
            elif name != "COMMENT":
                raise ValueError(f"lexer callback on {name} is not supported by the fast path")
        terminals = []
        for t in scanner.terminals:
            if isinstance(t.pattern, PatternStr) and not t.pattern.flags:
                terminals.append((str(t.name), t.pattern.value, None))
            else:
                terminals.append((str(t.name), None, t.pattern.to_regexp()))
        spec = (tuple(terminals), tuple(sorted(map(str, lx.ignore_types))), tuple(unless))
        if spec not in lexer_ids:
            lexer_ids[spec] = len(lexers)
            lexers.append(spec)
        lexer_of.append(lexer_ids[spec])

    import lark as lark_module

    out = [
        f'"""Generated by `python -m laban.lang.parser --write-tables` from laban.lark with lark '
        f'{lark_module.__version__}: do not edit."""\n',
        "# fmt: off\n",
        f"GRAMMAR = {grammar_text!r}\n",
        f"KEEP = frozenset({sorted(keep)!r})\n",
        f"START = {number[start]}\n",
        f"END = {number[table.end_states[start_name]]}\n",
        "ACTIONS = (\n" + "".join(f"    {a!r},\n" for a in actions) + ")\n",
        f"LEXER_OF = {tuple(lexer_of)!r}\n",
        "LEXERS = (\n" + "".join(f"    {lx!r},\n" for lx in lexers) + ")\n",
        "RULES = (\n" + "".join(f"    ({str(r.origin.name)!r}, {len(r.expansion)}),  # {' '.join(str(s.name) for s in r.expansion)}\n"
                              for r in rules) + ")\n",
    ]
    transparent = _transparent(rules, keep)
    kids = []
    for i, r in enumerate(rules):
        if str(r.origin.name) in transparent:
            kids.append("None")
        else:
            out.append("\n\n" + _kids_source(f"_k{i}", _plan(r, keep, transparent)))
            kids.append(f"_k{i}")
    out.append("\n\n# None: a transparent rule (the child stands for the rule)\nKIDS = (" + ", ".join(kids) + ")\n")
    return "".join(out)
