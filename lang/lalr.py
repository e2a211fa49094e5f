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
from types import ModuleType
from typing import Any, Callable, Mapping

__all__ = ["Lalr", "generate"]

# lark's common.WS (group 1), then one candidate token: a word or a comma (group 2), with,
# when an assignment's ``[WORD] : WORD WORD`` follows on the same line (``head: forward
# low``, ``, head: forward low``), that tail (group 3); another candidate (group 4:
# punctuation, a percentage before a number, both starting with digits, a STRING); or the
# grammar's COMMENT (group 5). Words come first: they are most tokens, and the
# alternatives start with different characters, so their order changes nothing but the
# time. findall() gives the texts of each match; their lengths add up to the offsets (a
# character no alternative takes stops the sum short of the text's end).
# Every repetition is possessive (``*+``, ``++``, ``?+``: Python 3.11): what one takes is
# never given back, as no alternative needs it back (a word is followed by a character no
# word continues with, digits by a non-digit), so the matches are those of the plain
# quantifiers without the backtracking into a word that a failed tail (``score wave {``)
# used to try letter by letter.
_WORD = r"[A-Za-z_][A-Za-z0-9_]*+"
_SPACE = r"[ \t\f\r\n]"
_BLANK = r"[ \t\f\r]"  # a space that does not end the line
_MASTER = re.compile(
    rf"({_SPACE}*+)(?:({_WORD}|,)((?:{_BLANK}*+{_WORD})?+{_BLANK}*+:{_BLANK}*+{_WORD}{_BLANK}++{_WORD})?"
    r'|([{}:@]|\d++(?:\.\d++)?+%|-?\d++(?:\.\d++)?+(?:/\d++)?+|"(?:[^"\\\n]|\\.)*+")|(#[^\n]*+))'
)
# The pieces of a tail: the word (after a comma), ``:``, the first word, the second word.
_TAIL = re.compile(rf"{_BLANK}*(?:({_WORD}){_BLANK}*)?(:){_BLANK}*({_WORD}){_BLANK}+({_WORD})")
_WS = " \t\f\r\n"
_KNOWN_MAX = 4096  # remembered (lexer, text) -> terminal answers per lexer, at most

Position = tuple  # (line, col, end line, end col): 1-based, the end column exclusive, as lark's
Builder = Callable[[list, str, "Position | None"], Any]  # (children, file name, position)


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
    named rule: ``builders[rule](children, file name, (line, col, end line, end col))``; a
    token child is (line, col, end line, end col, text): its position is the first four."""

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
        self._fused: dict[tuple[int, int, str], tuple | bool] = {}  # see _fuse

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
        fused = self._fused
        f = filename
        state = self._start
        states = [state]
        vals: list[Any] = []
        poss: list[Any] = []
        comments: list[tuple[int, int, str]] = []
        pos = 0
        line, line_start = 1, 0  # as lark counts: 1-based, a line ends after its '\n'
        for ws, lead, tail, other, comment in _MASTER.findall(text):
            start = pos + len(ws)
            if "\n" in ws:
                line += ws.count("\n")
                line_start = pos + ws.rindex("\n") + 1
            if comment:
                pos = start + len(comment)
                comments.append((line, start - line_start + 1, comment))
                continue
            value = lead or other
            pos = start + len(value)
            type_ = kinds[state].get(value)
            if not type_:
                if type_ is None:
                    type_ = self._terminal(state, value)
                if not type_:
                    raise _Unsure
            # a token is its own position: (line, col, end line, end col, text); the
            # rules' children functions leave out the punctuation
            tok = (line, start - line_start + 1, line, pos - line_start + 1, value)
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
                        first, last = poss[-size], poss[-1]
                        np = (first[0], first[1], last[2], last[3])
                        del vals[-size:], poss[-size:], states[-size:]
                    else:
                        x, np = [], None
                    state = acts[states[-1]][origin]
                    states.append(state)
                    vals.append(x if build is None else build(x, f, np))
                    poss.append(np)
            if tail:  # `[WORD] : WORD WORD` after the token just shifted: one step (see _fuse)
                key = (states[-2], state, tail)
                plan = fused.get(key)
                if plan is None:
                    plan = self._fuse(key)
                if not plan:
                    raise _Unsure
                program, top = plan
                col = pos - line_start + 1  # the tail's first column (it is on this line)
                lv, lp = [vals.pop()], [poss.pop()]
                for a, b, c, d in program:  # (None, start, end, text): shift; else a rule
                    if a is None:
                        tok = (line, col + b, line, col + c, d)
                        lv.append(tok)
                        lp.append(tok)
                    elif b == 1:
                        lv[-1] = c(lv) if d is None else d(c(lv), f, lp[-1])
                    else:
                        x = c(lv)
                        first, last = lp[-b], lp[-1]
                        np = (first[0], first[1], last[2], last[3])
                        del lv[-b:], lp[-b:]
                        lv.append(x if d is None else d(x, f, np))
                        lp.append(np)
                pos += len(tail)
                vals += lv
                poss += lp
                del states[-1]
                states += top
                state = top[-1]
        if text[pos:].strip(_WS):
            raise _Unsure  # a gap (a character no token starts with) or trailing garbage
        while True:
            a = acts[state].get("$END")
            if a is None or a >= 0:
                raise _Unsure
            origin, size, kids, build = rules[~a]
            if kids is not None:
                _reduce_values(rules[~a], vals, poss, f)
            state = acts[states[-2 if kids is None or size == 1 else -1 - size]][origin]
            if kids is None or size == 1:
                states[-1] = state
            else:
                del states[len(states) - size:]
                states.append(state)
            if state == end:  # as lark: the start rule reduced on $END
                return vals[-1], comments

    def _fuse(self, key: tuple[int, int, str]) -> tuple | bool:
        """The plan for a tail (``: WORD WORD`` after a word, ``WORD : WORD WORD`` after
        a comma: the shape of every assignment of a direction) that the token just
        shifted (the lead) left in state ``key[1]`` over ``key[0]``: the program that
        shifts the tail's tokens and reduces what the table says (``(None, start, end,
        text)``: shift that token, its columns relative to the tail; a rule: reduce it),
        and the states the tail leaves on the stack in place of the lead's. The program
        is what the loop would do, found once by running the tables on the token types:
        the reductions a token's arrival triggers, then, after the last token, the
        reductions of every state that can only reduce one rule (a "consistent" state:
        its reduction does not depend on the token that follows, so doing it now is what
        the loop does on any token it can accept; on one it cannot, both end in a syntax
        error, for lark to report). False when the tail is not what the loop could take
        in these states, or a reduction it triggers would reach below the lead: then
        lark decides."""
        below, state, tail = key
        acts, rules = self._actions, self._rules
        m = _TAIL.match(tail)
        plan: tuple | bool = False
        if m is not None and m.end() == len(tail):
            offsets = tuple(m.span(g) for g in (1, 2, 3, 4) if m.start(g) >= 0)
            states = [below, state]  # the lead's state over the one below it
            program: list[Any] = []
            try:
                for a, b in offsets:
                    type_ = self._kinds[states[-1]].get(tail[a:b]) or self._terminal(states[-1], tail[a:b])
                    if not type_:
                        raise _Unsure
                    while True:
                        act = acts[states[-1]].get(type_)
                        if act is None:
                            raise _Unsure
                        if act >= 0:
                            states.append(act)
                            program.append((None, a, b, tail[a:b]))
                            break
                        self._simulate(rules[~act], states, program)
                while True:  # the consistent states' reductions, down to the lead
                    only = set(acts[states[-1]].values())
                    if len(only) != 1 or min(only) >= 0:
                        break
                    rule = rules[~only.pop()]
                    if not rule[1] or not _within(rule, states):
                        break
                    self._simulate(rule, states, program)
                plan = (tuple(program), tuple(states[1:]))
            except _Unsure:
                plan = False
        if len(self._fused) < _KNOWN_MAX:
            self._fused[key] = plan
        return plan

    def _simulate(self, rule: tuple, states: list[int], program: list[Any]) -> None:
        """Reduce ``rule`` on a stack of states whose first entry (the state below the
        lead) may not be popped; the reduction joins ``program``."""
        origin, size, kids, _ = rule
        if not size or not _within(rule, states):
            raise _Unsure  # an empty rule has no position to give its node here
        if kids is None or size == 1:  # the top symbol becomes the rule's
            states[-1] = self._actions[states[-2]][origin]
        else:
            del states[len(states) - size:]
            states.append(self._actions[states[-1]][origin])
        if kids is not None:
            program.append(rule)


def _within(rule: tuple, states: list[int]) -> bool:
    """Whether reducing ``rule`` leaves the first state of ``states`` (the one below the
    lead) in place."""
    _, size, kids, _ = rule
    return (1 if kids is None or size == 1 else size) <= len(states) - 1


def _reduce_values(rule: tuple, vals: list, poss: list, f: str) -> None:
    """A reduction's effect on the value and position stacks (not the states): the rule's
    children, built by its builder, in place of its symbols. A transparent rule
    (``kids`` None) changes nothing here."""
    origin, size, kids, build = rule
    if kids is None:
        return
    if size == 1:
        vals[-1] = kids(vals) if build is None else build(kids(vals), f, poss[-1])
        return
    if size:
        x = kids(vals)
        first, last = poss[-size], poss[-1]
        np = (first[0], first[1], last[2], last[3])
        del vals[-size:], poss[-size:]
    else:
        x, np = [], None
    vals.append(x if build is None else build(x, f, np))
    poss.append(np)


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
