"""AST -> structural IR (:mod:`laban.compiler.tree`).

Lowering checks what the grammar cannot: known column names, a direction in a limb
column and a turn in the torso column, durations that fit the timing unit, positive
durations, unique phrase names. It collects every finding instead of stopping at the
first one.
"""

from __future__ import annotations

import difflib
from fractions import Fraction

from laban.compiler import tree as t
from laban.compiler.ir import COLUMNS, LIMB_COLUMNS, Meta, Time, Timing, Turn, Value
from laban.lang import ast
from laban.lang.errors import Diagnostic, Severity
from laban.lang.fastinit import makers
from laban.lang.spans import Span

__all__ = ["lower_score", "KNOWN_META_KEYS"]

KNOWN_META_KEYS = ("concept", "words", "source", "license", "author", "description")
_LIMBS = frozenset(LIMB_COLUMNS)
# the most frequent nodes' makers: t.X(...) without the class call (the same node)
_Slot, _PoseNode, _Seq, _RestNode, _StaffEntryNode = makers(t.Slot, t.PoseNode, t.Seq, t.RestNode, t.StaffEntryNode)


def lower_score(score: ast.Score) -> tuple[t.ScoreTree, list[Diagnostic]]:
    lw = _Lowerer()
    return lw.score(score), lw.diags


class _Lowerer:
    def __init__(self) -> None:
        self.diags: list[Diagnostic] = []
        self.timing = Timing()

    def err(self, code: str, msg: str, span: Span | None, hint: str | None = None) -> None:
        self.diags.append(Diagnostic(code, Severity.ERROR, msg, span, hint))

    def warn(self, code: str, msg: str, span: Span | None, hint: str | None = None) -> None:
        self.diags.append(Diagnostic(code, Severity.WARNING, msg, span, hint))

    # ------------------------------------------------------------------ score
    def score(self, s: ast.Score) -> t.ScoreTree:
        timing_decls = [it for it in s.items if isinstance(it, ast.TimingDecl)]
        if len(timing_decls) > 1:
            self.err("LAB-E114", "a score has one 'timing' line", timing_decls[1].span)
        if timing_decls:
            self.timing = self._timing(timing_decls[0])
        meta = self._meta([it for it in s.items if isinstance(it, ast.Meta)])
        starts = [it for it in s.items if isinstance(it, ast.StartPose)]
        if len(starts) > 1:
            self.err("LAB-E112", "a score has one 'start' pose", starts[1].span)
        initial: dict[str, Value] = {}
        initial_spans: dict[str, Span] = {}
        if starts:
            for a in self._assigns(starts[0].assigns):
                if isinstance(a.value, t.Hold):
                    self.err("LAB-E109", "'hold' has no meaning in the start pose", a.span)
                    continue
                initial[a.column] = a.value
                if a.span:
                    initial_spans[a.column] = a.span
        phrases: dict[str, t.Seq] = {}
        for it in s.items:
            if isinstance(it, ast.Phrase):
                if it.name in phrases:
                    self.err("LAB-E105", f"phrase '{it.name}' is defined twice", it.span)
                phrases[it.name] = self.block(it.body)
        body = _Seq(tuple(self.item(it) for it in s.items if not isinstance(
            it, (ast.Meta, ast.TimingDecl, ast.StartPose, ast.Phrase))), s.span)
        return t.ScoreTree(s.name, meta, self.timing, initial, phrases, body, s.span, initial_spans)

    def _timing(self, d: ast.TimingDecl) -> Timing:
        if d.unit == "ms":
            if d.tempo is not None:
                self.err("LAB-E115", "'timing ms' takes no tempo", d.tempo.span, "write 'timing ms' or 'timing beats 120'")
            return Timing("ms")
        if d.tempo is None:
            self.err("LAB-E115", "'timing beats' needs a tempo in beats per minute", d.span, "write e.g. 'timing beats 120'")
            return Timing("beats", Fraction(60))
        if d.tempo.value <= 0:
            self.err("LAB-E115", "the tempo must be positive", d.tempo.span)
            return Timing("beats", Fraction(60))
        return Timing("beats", d.tempo.value)

    def _meta(self, items: list[ast.Meta]) -> Meta:
        fields: dict[str, object] = {}
        extra: list[tuple[str, str]] = []
        for m in items:
            vals = [v if isinstance(v, str) else v.text for v in m.values]
            if m.key == "words":
                fields["words"] = tuple(fields.get("words", ())) + tuple(vals)  # type: ignore[arg-type]
                continue
            if m.key in KNOWN_META_KEYS:
                if m.key in fields:
                    self.err("LAB-E116", f"'{m.key}' is given twice", m.span)
                if len(vals) != 1:
                    self.err("LAB-E117", f"'{m.key}' takes one value", m.span)
                fields[m.key] = vals[0]
            else:
                extra.append((m.key, ", ".join(vals)))
        return Meta(extra=tuple(extra), **fields)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ time
    def duration(self, n: ast.Number, *, allow_zero: bool = False, what: str = "duration") -> Time:
        sign = n.value.numerator  # a Fraction's sign (its denominator is positive), without Fraction's slow compare
        if sign < 0 or (sign == 0 and not allow_zero):
            self.err("LAB-E104", f"a {what} must be positive, got {n.text}", n.span)
        return self._time(n)

    def _time(self, n: ast.Number) -> Time:
        if self.timing.unit == "ms":
            if n.value.denominator != 1:
                self.err("LAB-E103", f"milliseconds are whole numbers, got {n.text}", n.span,
                         "use 'timing beats TEMPO' for fractional durations")
                return int(round(n.value))
            return n.value.numerator
        return n.value

    # ------------------------------------------------------------------ symbols
    def _assigns(self, assigns: list[ast.Assign]) -> list[t.Slot]:
        seen: set[str] = set()
        out: list[t.Slot] = []
        for a in assigns:
            column, sym = a.column, a.symbol
            if column in seen:
                self.err("LAB-E106", f"column '{column}' appears twice in one pose", a.span)
                continue
            seen.add(column)
            if type(sym) is ast.DirectionSym and column in _LIMBS:  # symbol()'s common case, inlined
                value = sym.direction
            else:
                value = self.symbol(column, sym, a.span)
                if value is None:
                    continue
            out.append(_Slot(column, value, a.span))
        return out

    def symbol(self, column: str, sym: ast.SymbolSyntax, span: Span | None) -> Value | t.Hold | None:
        if type(sym) is ast.DirectionSym and column in _LIMBS:  # the common case first
            return sym.direction
        if column not in COLUMNS:
            close = difflib.get_close_matches(column, COLUMNS, n=1)
            hint = f"did you mean '{close[0]}'?" if close else "columns: " + ", ".join(COLUMNS)
            self.err("LAB-E101", f"unknown column '{column}'", span, hint)
            return None
        if isinstance(sym, ast.HoldSym):
            return t.HOLD
        if isinstance(sym, ast.TurnSym):
            if column != "torso":
                self.err("LAB-E102", f"'turn' belongs in the torso column, not '{column}'", sym.span or span,
                         "limb columns take a direction and a level, e.g. 'left high'")
                return None
            return Turn(float(sym.degrees))
        if column == "torso":
            self.err("LAB-E102", "the torso column takes a rotation, not a direction", sym.span or span,
                     "write e.g. 'torso: turn left 45'")
            return None
        assert column in LIMB_COLUMNS
        return sym.direction

    # ------------------------------------------------------------------ body
    def block(self, b: ast.Block) -> t.Seq:
        return _Seq(tuple(self.item(it) for it in b.items), b.span)

    def item(self, it: ast.BodyItem) -> t.Node:
        if isinstance(it, ast.Pose):
            return _PoseNode(self.duration(it.duration), tuple(self._assigns(it.assigns)), it.span)
        if isinstance(it, ast.Rest):
            return _RestNode(self.duration(it.duration), it.span)
        if isinstance(it, ast.Staff):
            cols = []
            seen: set[str] = set()
            for c in it.columns:
                if c.column in seen:
                    self.err("LAB-E106", f"column '{c.column}' appears twice in one staff", c.span,
                             "put all of a column's symbols on one line")
                    continue
                seen.add(c.column)
                entries = []
                for e in c.entries:
                    value = self.symbol(c.column, e.symbol, e.span)
                    at = self.duration(e.at, allow_zero=True, what="start time") if e.at is not None else None
                    dur = self.duration(e.duration)
                    if value is not None:
                        entries.append(_StaffEntryNode(value, dur, at, e.span))
                cols.append((c.column, tuple(entries)))
            return t.StaffNode(tuple(cols), it.span)
        if isinstance(it, ast.Play):
            return t.PlayNode(it.name, it.span)
        if isinstance(it, ast.Use):
            return t.UseNode(it.name, it.span)
        if isinstance(it, ast.Repeat):
            n = it.count.value
            if n.denominator != 1 or n < 1:
                self.err("LAB-E107", f"'repeat' takes a whole number of at least 1, got {it.count.text}", it.count.span)
                n = Fraction(1)
            return t.RepeatNode(int(n), self.block(it.body), it.span)
        if isinstance(it, ast.Mirror):
            return t.MirrorNode(self.block(it.body), it.span)
        if isinstance(it, ast.Variation):
            jitter = Fraction(0)
            amplitude = 0
            if it.jitter is not None:
                jitter = it.jitter.value / 100
                if not 0 <= jitter <= Fraction(1, 2):
                    self.err("LAB-E108", f"jitter is bounded to 0-50%, got {it.jitter.text}", it.jitter.span)
                    jitter = min(max(jitter, Fraction(0)), Fraction(1, 2))
            if it.amplitude is not None:
                a = it.amplitude.value
                if a.denominator != 1 or not 0 <= a <= 2:
                    self.err("LAB-E108", f"amplitude is 0, 1 or 2 neighbour steps, got {it.amplitude.text}", it.amplitude.span)
                    a = Fraction(min(max(int(a), 0), 2))
                amplitude = int(a)
            if it.jitter is None and it.amplitude is None:
                self.warn("LAB-W123", "'variation' without jitter or amplitude changes nothing", it.span,
                          "write e.g. 'variation jitter 10% amplitude 1 { ... }'")
            return t.VaryNode(jitter, amplitude, self.block(it.body), it.span)
        if isinstance(it, ast.Choose):
            return t.ChooseNode(tuple(self.block(b) for b in it.alternatives), it.span)
        raise TypeError(f"unknown AST item {type(it).__name__}")
