"""DOF rewrite rules: what a robot does with symbols it cannot perform as written.

Each rule is a plain function ``(score, ctx) -> score`` over the flat IR, declared by name
in the robot description (``rewrite = [...]``) and run in the canonical order of
:data:`RULE_ORDER`. Every rewritten symbol gets a diagnostic pointing at its span, and a
:class:`SymbolRecord` so the fidelity report can compare what was achieved against what
the score asked for.

Torso turns are rewritten when key poses become targets (they interpolate over time and
combine with the head): :func:`turn_diagnostics` reports them here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

from laban.backends.robots.description import Robot
from laban.compiler.ir import Score, Symbol, Turn
from laban.lang.directions import Direction, Horizontal, Level, geodesic_angle
from laban.lang.errors import Diagnostic, Severity

__all__ = ["RewriteContext", "SymbolRecord", "RULES", "RULE_ORDER", "apply_rules", "CODES", "TurnSplit", "split_turn"]

CODES: dict[str, str] = {
    "ROB-N001": "forearm symbol dropped: the robot has no elbow DOF, the forearm follows the upper arm",
    "ROB-N002": "head pitch dropped: the robot's head only turns left/right",
    "ROB-N003": "head yaw dropped: the robot's head only nods",
    "ROB-N004": "head symbol dropped: the robot has no head DOF",
    "ROB-N005": "torso turn performed by head yaw: the robot cannot rotate its torso",
    "ROB-W001": "direction out of the robot's reach: the nearest reachable direction is used",
    "ROB-W002": "movement slowed to respect a joint velocity or acceleration limit",
    "ROB-W003": "`place middle` has no direction: the segment holds its previous pose",
    "ROB-W004": "torso turn beyond the robot's range: clamped",
    "ROB-W005": "self-collision in a key pose (models with collision shapes)",
    "ROB-N007": "one-arm robot: the missing arm's symbol is performed by the present arm (it is free), mirrored "
                "(one_arm) or as written (one_arm_midline)",
    "ROB-N008": "one-arm robot: the missing arm's symbol is dropped (the present arm is busy then)",
}
"""Permanent diagnostic codes of the robot backends (docs/backends.md)."""


@dataclass
class SymbolRecord:
    """One symbol of the original score and what the rules made of it."""

    column: str
    symbol: Symbol
    value: object | None  # the value the robot performs; None = dropped
    code: str | None = None  # the rule that changed it
    performed_by: str | None = None  # another column performs it (one_arm: the present arm)


@dataclass
class RewriteContext:
    robot: Robot
    reach: object  # laban.backends.reach.Reach (floors / nearest reachable queries)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    records: dict[tuple[str, int], SymbolRecord] = field(default_factory=dict)

    def note(self, code: str, severity: Severity, msg: str, sym: Symbol | None, **extra) -> None:
        self.diagnostics.append(Diagnostic(code, severity, msg, sym.span if sym else None, extra=extra))

    def record(self, column: str, i: int, sym: Symbol, value, code: str | None) -> None:
        self.records[(column, i)] = SymbolRecord(column, sym, value, code)


def _set_columns(score: Score, columns: dict, initial: dict | None = None) -> Score:
    return replace(score, columns=columns, initial=initial if initial is not None else dict(score.initial))


def _drop(score: Score, ctx: RewriteContext, cols: tuple[str, ...], code: str, what: str) -> Score:
    columns = dict(score.columns)
    initial = dict(score.initial)
    for col in cols:
        for i, s in enumerate(columns.pop(col, ())):
            ctx.record(col, i, s, None, code)
            ctx.note(code, Severity.NOTE, f"{col} `{s.value}` dropped on {ctx.robot.name}: {what}", s)
        initial.pop(col, None)
    return _set_columns(score, columns, initial)


def forearm_follows_upper_arm(score: Score, ctx: RewriteContext) -> Score:
    return _drop(score, ctx, ("right_forearm", "left_forearm"), "ROB-N001",
                 "no elbow joint, the forearm follows the upper arm")


def no_head(score: Score, ctx: RewriteContext) -> Score:
    return _drop(score, ctx, ("head",), "ROB-N004", "no head joints")


def one_arm(score: Score, ctx: RewriteContext) -> Score:
    """The missing arm's symbols (arm and forearm columns) go, mirrored left <-> right, to
    the present arm when it has nothing to do during the symbol's time span; otherwise they
    are dropped. The present arm's own symbols always win."""
    return _one_arm(score, ctx, mirror=True)


def one_arm_midline(score: Score, ctx: RewriteContext) -> Score:
    """As :func:`one_arm` for an arm on the body's midline (a fixed-base arm turning on its
    base): nothing to cross, so the missing arm's symbols keep their directions (a pointing
    to the left still points left)."""
    return _one_arm(score, ctx, mirror=False)


def _one_arm(score: Score, ctx: RewriteContext, *, mirror: bool) -> Score:
    """The missing arm's symbols to the present arm when it is free (the present arm's
    own symbols, arm and forearm, make it busy; the missing arm's upper arm and forearm
    move together), else dropped."""
    how = "mirrored" if mirror else "as written: an arm on the midline"
    present = "right" if "right_arm" in ctx.robot.segments else "left"
    missing = "left" if present == "right" else "right"
    columns = {c: list(v) for c, v in score.columns.items()}
    initial = dict(score.initial)
    busy = [(s.start, s.end) for c in (f"{present}_arm", f"{present}_forearm") for s in columns.get(c, ())]
    moved: dict[str, list[Symbol]] = {f"{present}_arm": [], f"{present}_forearm": []}
    for part in ("arm", "forearm"):
        src, dst = f"{missing}_{part}", f"{present}_{part}"
        initial.pop(src, None)
        for i, s in enumerate(columns.pop(src, ())):
            free = all(not (b < s.end and s.start < e) for b, e in busy) or s.duration == 0
            if free and not (part == "forearm" and dst not in ctx.robot.segments):
                v = s.value.mirrored() if mirror and isinstance(s.value, Direction) else s.value
                moved[dst].append(replace(s, value=v))
                ctx.record(src, i, s, v, "ROB-N007")
                ctx.records[(src, i)].performed_by = dst
                ctx.note("ROB-N007", Severity.NOTE, f"{src} `{s.value}` performed by the {present} arm as `{v}` on "
                         f"{ctx.robot.name} (one arm; {how})", s, column=dst)
            else:
                why = "it has no forearm" if free else "it is busy then"
                ctx.record(src, i, s, None, "ROB-N008")
                ctx.note("ROB-N008", Severity.NOTE, f"{src} `{s.value}` dropped on {ctx.robot.name}: one arm, and "
                         f"the {present} arm's own symbols come first ({why})", s)
    for dst, syms in moved.items():
        if syms:
            columns[dst] = sorted(columns.get(dst, []) + syms, key=lambda s: (s.start, s.end))
    return _set_columns(score, {c: tuple(v) for c, v in columns.items()}, initial)


def _map_head(score: Score, ctx: RewriteContext, f: Callable[[Direction], Direction], code: str, what: str) -> Score:
    columns = dict(score.columns)
    out = []
    for i, s in enumerate(columns.get("head", ())):
        if isinstance(s.value, Direction) and s.value.is_defined:
            nv = f(s.value)
            if nv != s.value:
                ctx.note(code, Severity.NOTE, f"head `{s.value}` performed as `{nv}` on {ctx.robot.name}: {what}", s,
                         substitute=str(nv))
                ctx.record("head", i, s, nv, code)
                s = replace(s, value=nv)
        out.append(s)
    if "head" in columns:
        columns["head"] = tuple(out)
    initial = dict(score.initial)
    if isinstance(initial.get("head"), Direction) and initial["head"].is_defined:
        initial["head"] = f(initial["head"])
    return _set_columns(score, columns, initial)


def _yaw_only(d: Direction) -> Direction:
    if d.horizontal is Horizontal.PLACE:
        return Direction(Horizontal.FORWARD, Level.MIDDLE)
    return Direction(d.horizontal, Level.MIDDLE)


def _pitch_only(d: Direction) -> Direction:
    if d.horizontal is Horizontal.PLACE:
        return d
    h = Horizontal.FORWARD
    if d.horizontal in (Horizontal.BACKWARD, Horizontal.LEFT_BACKWARD, Horizontal.RIGHT_BACKWARD):
        h = Horizontal.BACKWARD
    return Direction(h, d.level)


def head_yaw_only(score: Score, ctx: RewriteContext) -> Score:
    return _map_head(score, ctx, _yaw_only, "ROB-N002", "no head pitch")


def head_pitch_only(score: Score, ctx: RewriteContext) -> Score:
    return _map_head(score, ctx, _pitch_only, "ROB-N003", "no head yaw")


@dataclass(frozen=True)
class TurnSplit:
    """How a robot performs a torso turn of ``degrees``: ``yaw`` [rad], the torso yaw
    joint's value (None without one); ``head_deg``, the degrees the head turns (the
    torso_turn_to_head rule: what the yaw joint cannot); ``clamped_deg``, the degrees
    lost to the yaw joint's range (ROB-W004)."""

    yaw: float | None
    head_deg: float
    clamped_deg: float


def split_turn(robot: Robot, degrees: float) -> TurnSplit:
    """The one place the torso_turn_to_head rule is performed: the compiler's targets
    and the verifier's legibility check both ask here. (A description without a torso
    yaw joint must declare the rule: robots.description checks it.)

    >>> from laban.backends.robots import get_robot
    >>> split_turn(get_robot("nao"), 45.0)
    TurnSplit(yaw=None, head_deg=45.0, clamped_deg=0.0)
    """
    if robot.torso_yaw_joint is None:
        return TurnSplit(None, degrees, 0.0)
    lim = robot.limits[robot.torso_yaw_joint]
    want = robot.torso_yaw_sign * math.radians(degrees)
    got = min(max(want, lim.lower), lim.upper)
    rest_deg = math.degrees((want - got) * robot.torso_yaw_sign)
    if robot.has_rule("torso_turn_to_head"):
        return TurnSplit(got, rest_deg, 0.0)
    return TurnSplit(got, 0.0, rest_deg)


def torso_turn_to_head(score: Score, ctx: RewriteContext) -> Score:
    """Reported here; performed by :func:`split_turn` when targets are built."""
    if ctx.robot.torso_yaw_joint is None:
        for s in score.columns.get("torso", ()):
            if isinstance(s.value, Turn) and s.value.degrees:
                ctx.note("ROB-N005", Severity.NOTE,
                         f"torso `{s.value}` performed by head yaw on {ctx.robot.name}: no torso rotation joint", s)
    return score


def nearest_reachable(score: Score, ctx: RewriteContext) -> Score:
    """Replace each direction the robot cannot reach (floor above the description's
    threshold) by the nearest reachable one, upper arms first (forearm reach depends on
    where the upper arm is)."""
    reach = ctx.reach
    columns = dict(score.columns)
    initial = dict(score.initial)
    for col in ("head", "right_arm", "left_arm"):
        if col not in columns and col not in initial:
            continue
        if isinstance(initial.get(col), Direction) and initial[col].is_defined:
            initial[col] = reach.nearest(col, initial[col], None)[0]
        out = []
        for i, s in enumerate(columns.get(col, ())):
            s = _maybe_substitute(ctx, col, i, s, None)
            out.append(s)
        if col in columns:
            columns[col] = tuple(out)
    tmp = _set_columns(score, columns, initial)
    for col, upper in (("right_forearm", "right_arm"), ("left_forearm", "left_arm")):
        if col not in columns:
            continue
        if isinstance(initial.get(col), Direction) and initial[col].is_defined:
            initial[col] = reach.nearest(col, initial[col], _upper_at(tmp, upper, 0))[0]
        out = []
        for i, s in enumerate(columns[col]):
            out.append(_maybe_substitute(ctx, col, i, s, _upper_at(tmp, upper, s.end)))
        columns[col] = tuple(out)
    return _set_columns(score, columns, initial)


def _upper_at(score: Score, col: str, t) -> Direction | None:
    """The upper arm's direction when a forearm symbol arrives at time ``t``: the target of
    the arm symbol in progress or last arrived (None: the arm is at its rest posture)."""
    cur = score.initial.get(col)
    for s in score.columns.get(col, ()):
        if s.start >= t and s.end > t:
            break  # not started yet
        cur = s.value  # arrived, or in progress toward it
    return cur if isinstance(cur, Direction) and cur.is_defined else None


def _maybe_substitute(ctx: RewriteContext, col: str, i: int, s: Symbol, upper: Direction | None) -> Symbol:
    if not isinstance(s.value, Direction) or not s.value.is_defined:
        return s
    new, floor_old, floor_new = ctx.reach.nearest(col, s.value, upper)
    if new == s.value:
        return s
    detour = angle_between(s.value, new) * 57.29577951308232 + floor_new
    if floor_old <= detour:
        # The best effort toward the written direction is closer than the substitute
        # would be: keep the target, say how far off it lands and what is reachable.
        ctx.note("ROB-W001", Severity.WARNING,
                 f"{col} `{s.value}` is out of {ctx.robot.name}'s reach: performed as close as it can "
                 f"({floor_old:.0f} deg off); the nearest reachable direction is `{new}`", s,
                 substitute=None, nearest=str(new), floor_deg=round(floor_old, 2), column=col)
        return s
    if (col, i) not in ctx.records:
        ctx.record(col, i, s, new, "ROB-W001")
    else:
        ctx.records[(col, i)].value = new
        ctx.records[(col, i)].code = "ROB-W001"
    ctx.note("ROB-W001", Severity.WARNING,
             f"{col} `{s.value}` is out of {ctx.robot.name}'s reach (best {floor_old:.0f} deg): "
             f"using the nearest reachable direction `{new}` ({floor_new:.1f} deg)", s,
             substitute=str(new), nearest=str(new), floor_deg=round(floor_old, 2), column=col)
    return replace(s, value=new)


RULES: dict[str, Callable[[Score, RewriteContext], Score]] = {
    "one_arm": one_arm,
    "one_arm_midline": one_arm_midline,
    "forearm_follows_upper_arm": forearm_follows_upper_arm,
    "no_head": no_head,
    "head_yaw_only": head_yaw_only,
    "head_pitch_only": head_pitch_only,
    "torso_turn_to_head": torso_turn_to_head,
    "nearest_reachable": nearest_reachable,
}
RULE_ORDER: tuple[str, ...] = tuple(RULES)
"""Rules run in this order whatever the description's order: drops and projections
first, reach last (it must see the directions the robot will actually be asked for)."""


def apply_rules(score: Score, ctx: RewriteContext) -> Score:
    """Run the robot's declared rules; also notes ``place middle`` symbols (they hold)."""
    for name in RULE_ORDER:
        if ctx.robot.has_rule(name):
            score = RULES[name](score, ctx)
    for col, syms in score.columns.items():
        for s in syms:
            if isinstance(s.value, Direction) and not s.value.is_defined:
                ctx.note("ROB-W003", Severity.NOTE, f"{col} `place middle` has no direction: the segment holds", s)
    return score


def angle_between(a: Direction, b: Direction) -> float:
    return geodesic_angle(a.vector(), b.vector())  # type: ignore[arg-type]
