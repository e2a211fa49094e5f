"""Import and export of the published LabanotationSuite JSON formats.

Two formats exist (see ``docs/interop.md`` for the full semantics):

* **keyframes** (``gesture-library/*.json``, the gestureBot format): a list of entries,
  each with ``time`` [s] and, per body part (``head``, ``relbow``, ``rwrist``,
  ``lelbow``, ``lwrist``), ``{"dur": s, "dir": word, "lvl": word}``. Optional tracks
  ``text``, ``midi`` and ``audio``.
* **v1** (``gesture-library-v1/*.json``, the older LabanotationSuite format):
  ``{name: {"Position0": {"start time": [ms], "duration": [ms], "head": [dir, lvl],
  "right elbow": [...], ..., "rotation": ["ToLeft"|"ToRight", deg]}, ...}}``.

:func:`import_json` detects the format and returns a flat :class:`laban.compiler.ir.Score`
(integer milliseconds) plus the warnings it produced; bad input raises
:class:`laban.lang.errors.LabanError` with ``LAB-I0xx`` diagnostics (file, line, col).
:func:`export_json` writes a score back in either format.

Pure Python (json, re): importing this module is cheap.
"""

from __future__ import annotations

import json
import math
import os
import re
import statistics
from fractions import Fraction
from pathlib import Path
from typing import Any, Iterable, Mapping

from laban.compiler.ir import COLUMNS, Meta, Score, Symbol, Timing, Turn, Value
from laban.lang.directions import Direction, Horizontal, Level, nearest_direction
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.sources import decode
from laban.lang.spans import Span

__all__ = [
    "CODES",
    "FORMATS",
    "KEYFRAME_PARTS",
    "V1_PARTS",
    "REST_POSE",
    "detect_format",
    "import_json",
    "export_json",
    "score_name",
]

FORMATS = ("keyframes", "v1")

# Permanent diagnostic codes of the importer/exporter (documented in docs/interop.md).
CODES: dict[str, str] = {
    "LAB-I001": "malformed JSON (syntax error)",
    "LAB-I002": "JSON is neither the keyframe list format nor the v1 Position format",
    "LAB-I003": "unknown direction word",
    "LAB-I004": "unknown level word",
    "LAB-I005": "missing body part in an entry or position",
    "LAB-I006": "a field has the wrong type or an unreadable value",
    "LAB-I007": "file cannot be read",
    "LAB-I008": "score has no key poses",
    "LAB-I009": "unreadable torso rotation",
    "LAB-I020": "v1 position without a start time: time derived",
    "LAB-I021": "v1 start time negative or out of order: time derived",
    "LAB-I022": "v1 position dropped (no plausible time could be derived)",
    "LAB-I023": "v1 first position has no usable start time: taken as t=0",
    "LAB-I024": "several gestures in one v1 file: one imported",
    "LAB-I025": "duplicate v1 position number: later one ignored",
    "LAB-I030": "keyframe start pose with a negative duration: read as the start pose",
    "LAB-I031": "keyframe entry starts before the previous one ended (or before 0): start clamped",
    "LAB-I032": "keyframe entry with zero or negative duration after the first: dropped",
    "LAB-I033": "keyframe entry with only a time (end marker): ignored",
    "LAB-I034": "midi/audio track dropped (not represented in a score)",
    "LAB-I035": "time not a whole number of milliseconds: rounded",
    "LAB-I036": "unknown key ignored",
    "LAB-I040": "export: overlapping symbols in a column",
    "LAB-I041": "export: value of the wrong kind for its column",
    "LAB-I042": "export: column not representable in the JSON formats: dropped",
    "LAB-I043": "export: columns change at different times: key poses split at every boundary",
    "LAB-I044": "export: a part without a value was filled from the rest pose",
    "LAB-I045": "export: unknown format",
}

KEYFRAME_PARTS: dict[str, str] = {
    "head": "head",
    "relbow": "right_arm",
    "rwrist": "right_forearm",
    "lelbow": "left_arm",
    "lwrist": "left_forearm",
}
"""Keyframe-format part name -> IR column."""

V1_PARTS: dict[str, str] = {
    "head": "head",
    "right elbow": "right_arm",
    "right wrist": "right_forearm",
    "left elbow": "left_arm",
    "left wrist": "left_forearm",
}
"""v1-format part name -> IR column."""

KEYFRAME_ROTATION = "rotation"
"""Optional keyframe part for the torso (laban extension; the published keyframe files
carry none): ``{"dur": s, "dir": "ToLeft"|"ToRight", "deg": number}``."""

LIMBS = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")

REST_POSE: dict[str, Value] = {
    "head": Direction(Horizontal.FORWARD, Level.MIDDLE),
    "right_arm": Direction(Horizontal.PLACE, Level.LOW),
    "right_forearm": Direction(Horizontal.PLACE, Level.LOW),
    "left_arm": Direction(Horizontal.PLACE, Level.LOW),
    "left_forearm": Direction(Horizontal.PLACE, Level.LOW),
    "torso": Turn(0.0),
}
"""Used on export for a part that has no value yet (no start pose, no symbol)."""

_HORIZONTAL_WORDS: dict[str, Horizontal] = {
    "place": Horizontal.PLACE,
    "forward": Horizontal.FORWARD,
    "backward": Horizontal.BACKWARD,
    "left": Horizontal.LEFT,
    "right": Horizontal.RIGHT,
    "left forward": Horizontal.LEFT_FORWARD,
    "right forward": Horizontal.RIGHT_FORWARD,
    "left backward": Horizontal.LEFT_BACKWARD,
    "right backward": Horizontal.RIGHT_BACKWARD,
    # Accepted spellings (never written): the .lab words and the reversed order.
    "forward left": Horizontal.LEFT_FORWARD,
    "forward right": Horizontal.RIGHT_FORWARD,
    "backward left": Horizontal.LEFT_BACKWARD,
    "backward right": Horizontal.RIGHT_BACKWARD,
}
_LEVEL_WORDS: dict[str, Level] = {
    "high": Level.HIGH,
    "normal": Level.MIDDLE,
    "middle": Level.MIDDLE,
    "low": Level.LOW,
}
_H_OUT = {
    Horizontal.PLACE: "place",
    Horizontal.FORWARD: "forward",
    Horizontal.BACKWARD: "backward",
    Horizontal.LEFT: "left",
    Horizontal.RIGHT: "right",
    Horizontal.LEFT_FORWARD: "left forward",
    Horizontal.RIGHT_FORWARD: "right forward",
    Horizontal.LEFT_BACKWARD: "left backward",
    Horizontal.RIGHT_BACKWARD: "right backward",
}
_L_OUT = {Level.HIGH: "high", Level.MIDDLE: "normal", Level.LOW: "low"}
_POSITION_RE = re.compile(r"\s*position\s*(\d+)\s*", re.IGNORECASE)


# --------------------------------------------------------------------------- context


class _Ctx:
    """Collects diagnostics for one input; maps JSON paths to source positions."""

    def __init__(self, filename: str, text: str):
        self.file = filename
        self.text = text
        self.errors: list[Diagnostic] = []
        self.warnings: list[Diagnostic] = []

    def span(self, path: Iterable[Any]) -> Span:
        path = list(path)
        for n in range(len(path), -1, -1):
            idx = _locate(self.text, path[:n])
            if idx is not None:
                return _span_at(self.file, self.text, idx)
        return Span(self.file, 1, 1, 1, 2)

    def error(self, code: str, message: str, path: Iterable[Any] = (), hint: str | None = None) -> None:
        self.errors.append(Diagnostic(code, Severity.ERROR, message, self.span(path), hint))

    def warn(self, code: str, message: str, path: Iterable[Any] = (), hint: str | None = None,
             severity: Severity = Severity.WARNING) -> None:
        self.warnings.append(Diagnostic(code, severity, message, self.span(path), hint))

    def check(self) -> None:
        if self.errors:
            raise LabanError(self.errors, {self.file: self.text})


class _Bad(Exception):
    """Internal: a field could not be read (the diagnostic is already recorded)."""


_WS = re.compile(r"[ \t\n\r]*")


def _locate(text: str, path: list[Any]) -> int | None:
    """Character offset of the JSON value at ``path`` (keys / list indices), or None."""
    dec = json.JSONDecoder()
    try:
        i = _WS.match(text, 0).end()
        for key in path:
            c = text[i]
            if c == "{" and isinstance(key, str):
                i = _WS.match(text, i + 1).end()
                while text[i] != "}":
                    k, i = dec.raw_decode(text, i)
                    i = _WS.match(text, i).end() + 1  # ':'
                    i = _WS.match(text, i).end()
                    if k == key:
                        break
                    _, i = dec.raw_decode(text, i)
                    i = _WS.match(text, i).end()
                    if text[i] == ",":
                        i = _WS.match(text, i + 1).end()
                else:
                    return None
            elif c == "[" and isinstance(key, int):
                i = _WS.match(text, i + 1).end()
                n = 0
                while text[i] != "]":
                    if n == key:
                        break
                    _, i = dec.raw_decode(text, i)
                    i = _WS.match(text, i).end()
                    if text[i] == ",":
                        i = _WS.match(text, i + 1).end()
                    n += 1
                else:
                    return None
            else:
                return None
        return i
    except (ValueError, IndexError):
        return None


def _span_at(filename: str, text: str, idx: int) -> Span:
    line = text.count("\n", 0, idx) + 1
    col = idx - (text.rfind("\n", 0, idx) + 1) + 1
    try:
        _, end = json.JSONDecoder().raw_decode(text, idx)
    except ValueError:
        end = idx + 1
    nl = text.find("\n", idx)
    if nl != -1 and end > nl:
        end = idx + 1
    return Span(filename, line, col, line, col + max(1, end - idx))


# --------------------------------------------------------------------------- helpers


def score_name(text: str) -> str:
    """A published gesture name or file stem -> a score identifier
    (``"deictic you d"`` -> ``deictic_you_d``)."""
    s = re.sub(r"[^0-9a-z_]+", "_", text.strip().lower()).strip("_")
    if not s:
        return "imported"
    if s[0].isdigit():
        s = "g_" + s
    return s


def _number(ctx: _Ctx, value: Any, path: list[Any], what: str) -> float:
    if isinstance(value, list) and len(value) == 1:  # v1 wraps values in one-element lists
        value = value[0]
    if isinstance(value, bool):
        pass
    elif isinstance(value, (int, float)):
        if math.isfinite(value):
            return float(value)
    elif isinstance(value, str):
        try:
            v = float(value.strip())
            if math.isfinite(v):
                return v
        except ValueError:
            pass
    ctx.error("LAB-I006", f"{what}: expected a number, got {json.dumps(value)}", path)
    raise _Bad


def _ms(ctx: _Ctx, value: float, scale: int, path: list[Any], what: str) -> int:
    x = value * scale
    r = round(x)
    if abs(x - r) > 1e-6 * max(1.0, abs(x)):
        ctx.warn("LAB-I035", f"{what} {value:g} is not a whole number of milliseconds; rounded to {r} ms", path)
    return int(r)


def _direction(ctx: _Ctx, dir_word: Any, lvl_word: Any, path_dir: list[Any], path_lvl: list[Any]) -> Direction:
    h = lv = None
    if isinstance(dir_word, str):
        h = _HORIZONTAL_WORDS.get(" ".join(dir_word.lower().replace("_", " ").replace("-", " ").split()))
    if h is None:
        ctx.error(
            "LAB-I003",
            f"unknown direction {json.dumps(dir_word)}; expected one of: place, forward, backward, left, "
            "right, left forward, right forward, left backward, right backward",
            path_dir,
        )
    if isinstance(lvl_word, str):
        lv = _LEVEL_WORDS.get(lvl_word.strip().lower())
    if lv is None:
        ctx.error("LAB-I004", f"unknown level {json.dumps(lvl_word)}; expected high, normal (middle) or low", path_lvl)
    if h is None or lv is None:
        raise _Bad
    return Direction(h, lv)


def _turn(ctx: _Ctx, side: Any, deg: Any, path: list[Any]) -> Turn:
    s = side.strip().lower() if isinstance(side, str) else None
    if s not in ("toleft", "toright", "left", "right"):
        ctx.error("LAB-I009", f"unknown rotation side {json.dumps(side)}; expected \"ToLeft\" or \"ToRight\"", path)
        raise _Bad
    d = _number(ctx, deg, path, "rotation angle")
    signed = d if s in ("toleft", "left") else -d
    return Turn(signed + 0.0)  # + 0.0 turns -0.0 into 0.0


def _read(path_or_text: str | os.PathLike, filename: str | None) -> tuple[str, str, Path | None]:
    """-> (text, filename for diagnostics, path or None)."""
    if isinstance(path_or_text, os.PathLike) or (
        isinstance(path_or_text, str) and path_or_text.lstrip()[:1] not in ("[", "{", "")
    ):
        p = Path(path_or_text)
        name = filename or str(p)
        try:
            data = p.read_bytes()
        except OSError as e:
            reason = e.strerror if e.strerror else str(e)
            raise LabanError(Diagnostic(
                "LAB-I007", Severity.ERROR, f"cannot read {p}: {reason}",
                hint="give the path of a LabanotationSuite .json file (or its text)",
            )) from None
        return decode(data, name, "utf-8-sig"), name, p  # LAB-E026 (located) when it is not UTF-8
    if not isinstance(path_or_text, str):
        raise LabanError(Diagnostic("LAB-I006", Severity.ERROR,
                                    f"expected a path or JSON text, got {type(path_or_text).__name__}"))
    return path_or_text, filename or "<string>", None


def detect_format(data: Any) -> str | None:
    """``"keyframes"`` for a list of entries, ``"v1"`` for ``{name: {"Position0": ...}}``
    (or a bare ``{"Position0": ...}``), None otherwise."""
    if isinstance(data, list):
        return "keyframes"
    if isinstance(data, dict) and data:
        if all(_POSITION_RE.fullmatch(k) for k in data):
            return "v1"
        if all(isinstance(v, dict) and v and any(_POSITION_RE.fullmatch(k) for k in v) for v in data.values()):
            return "v1"
    return None


# --------------------------------------------------------------------------- import


def import_json(
    path_or_text: str | os.PathLike,
    *,
    name: str | None = None,
    filename: str | None = None,
) -> tuple[Score, list[Diagnostic]]:
    """Read a LabanotationSuite JSON score (either format, detected automatically).

    ``path_or_text``: a path (``str`` or ``PathLike``) or the JSON text itself (a string
    starting with ``[`` or ``{``). ``name`` overrides the score name (default: the v1
    gesture name, else the file stem, made an identifier; ``"imported"`` for text).
    ``filename`` names the source in diagnostics when text is given.

    Returns the score (``Timing("ms")``, integer times) and the warnings/notes about
    dirty data. Raises :class:`LabanError` (codes ``LAB-I001``..``LAB-I009``) when the
    input cannot be read as a score."""
    text, fname, path = _read(path_or_text, filename)
    ctx = _Ctx(fname, text)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        line, col = e.lineno, e.colno
        raise LabanError(Diagnostic(
            "LAB-I001", Severity.ERROR, f"malformed JSON: {e.msg}",
            Span(fname, line, col, line, col + 1),
            hint="the file must be valid JSON: a list of key frames or {name: {\"Position0\": ...}}",
        ), {fname: text}) from None
    fmt = detect_format(data)
    if fmt is None:
        ctx.error(
            "LAB-I002",
            "not a LabanotationSuite score: expected a list of key frames "
            "[{\"time\": s, \"head\": {\"dur\", \"dir\", \"lvl\"}, ...}] (gesture-library format) or "
            "{name: {\"Position0\": {\"start time\": [ms], \"head\": [dir, lvl], ...}}} (gesture-library-v1 format)",
        )
        ctx.check()
    default_name = score_name(path.stem) if path is not None else "imported"
    if name is not None:
        name = score_name(name)
    if fmt == "keyframes":
        score = _import_keyframes(ctx, data, name or default_name)
    else:
        score = _import_v1(ctx, data, name, default_name)
    warnings = sorted(ctx.warnings, key=lambda d: (d.span.line, d.span.col) if d.span else (0, 0))
    return score, warnings


def _columns(cols: Mapping[str, list[Symbol]]) -> dict[str, tuple[Symbol, ...]]:
    return {c: tuple(cols[c]) for c in COLUMNS if cols.get(c)}


def _initial(init: Mapping[str, Value]) -> dict[str, Value]:
    return {c: init[c] for c in COLUMNS if c in init}


_TEXT_RE = re.compile(r"at (-?\d+) ms for (-?\d+) ms: (.*)", re.DOTALL)


def _import_keyframes(ctx: _Ctx, data: list, name: str) -> Score:
    if not data:
        ctx.error("LAB-I008", "empty key frame list: expected at least one entry")
        ctx.check()
    rows: list[tuple[int, int, dict[str, tuple[int, Value]]]] = []  # (index, start_ms, {column: (dur_ms, value)})
    extra: list[tuple[str, str]] = []
    for i, e in enumerate(data):
        row = _keyframe_row(ctx, i, e, extra)
        if row is not None:
            rows.append(row)
    ctx.check()
    if not rows:
        ctx.error("LAB-I008", "no entry with body parts: nothing to import")
        ctx.check()
    initial, cols = _keyframe_symbols(ctx, rows)
    return Score(name, Meta(extra=tuple(extra)), Timing("ms"), _initial(initial), _columns(cols))


def _keyframe_row(ctx: _Ctx, i: int, e: Any, extra: list[tuple[str, str]]) -> tuple[int, int, dict] | None:
    """Entry ``i``: (i, start_ms, {column: (dur_ms, value)}), or None when it has no body
    parts or no readable time (reported); its text track goes to ``extra``."""
    if not isinstance(e, dict):
        ctx.error("LAB-I006", f"entry {i}: expected an object {{\"time\": s, \"head\": {{...}}, ...}}, "
                  f"got {type(e).__name__}", [i])
        return None
    try:
        t = _number(ctx, e.get("time"), [i, "time"] if "time" in e else [i], f"entry {i} time [s]")
        start = _ms(ctx, t, 1000, [i, "time"], f"entry {i} time")
    except _Bad:
        return None
    has_parts = any(p in e for p in KEYFRAME_PARTS) or KEYFRAME_ROTATION in e
    for k in e:
        if k not in KEYFRAME_PARTS and k not in (KEYFRAME_ROTATION, "time", "text", "midi", "audio"):
            ctx.warn("LAB-I036", f"entry {i}: unknown key {json.dumps(k)} ignored", [i, k])
    if "text" in e:
        _text_track(ctx, i, e["text"], start, extra)
    for track in ("midi", "audio"):
        if track in e:
            ctx.warn("LAB-I034", f"entry {i}: {track} track dropped (a score keeps no {track})", [i, track])
    if not has_parts:
        ctx.warn("LAB-I033", f"entry {i} has only a time ({t:g} s) and no body parts: read as an end "
                 "marker and ignored", [i], severity=Severity.NOTE)
        return None
    return i, start, _entry_parts(ctx, i, e)


def _text_track(ctx: _Ctx, i: int, tx: Any, start: int, extra: list[tuple[str, str]]) -> None:
    phrase = tx.get("phrase") if isinstance(tx, dict) else None
    if isinstance(phrase, str):
        try:
            d = _ms(ctx, _number(ctx, tx.get("dur", 0), [i, "text", "dur"], f"entry {i} text dur"),
                    1000, [i, "text", "dur"], f"entry {i} text dur")
            extra.append(("text", f"at {start} ms for {d} ms: {phrase}"))
        except _Bad:
            pass
    else:
        ctx.warn("LAB-I036", f"entry {i}: text track without a \"phrase\" string ignored", [i, "text"])


def _entry_parts(ctx: _Ctx, i: int, e: dict) -> dict[str, tuple[int, Value]]:
    """Entry ``i``'s body parts and rotation: {column: (dur_ms, value)} (bad ones reported, left out)."""
    parts: dict[str, tuple[int, Value]] = {}
    missing = [f"\"{p}\" ({c})" for p, c in KEYFRAME_PARTS.items() if p not in e]
    if missing:
        ctx.error("LAB-I005", f"entry {i}: missing part{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
                  "every entry needs head, relbow, rwrist, lelbow and lwrist", [i])
    for part, col in KEYFRAME_PARTS.items():
        if part not in e:
            continue
        pv = e[part]
        if not isinstance(pv, dict):
            ctx.error("LAB-I006", f"entry {i} {part}: expected {{\"dur\": s, \"dir\": word, \"lvl\": word}}", [i, part])
            continue
        try:
            dur = _number(ctx, pv.get("dur"), [i, part, "dur"] if "dur" in pv else [i, part], f"entry {i} {part} dur [s]")
            d = _ms(ctx, dur, 1000, [i, part, "dur"], f"entry {i} {part} dur")
            val = _direction(ctx, pv.get("dir"), pv.get("lvl"), [i, part, "dir"], [i, part, "lvl"])
            parts[col] = (d, val)
        except _Bad:
            pass
    if KEYFRAME_ROTATION in e:
        rv = e[KEYFRAME_ROTATION]
        if not isinstance(rv, dict):
            ctx.error("LAB-I009", f"entry {i} rotation: expected {{\"dur\": s, \"dir\": \"ToLeft\"|\"ToRight\", "
                      "\"deg\": number}}", [i, KEYFRAME_ROTATION])
        else:
            try:
                dur = _number(ctx, rv.get("dur"), [i, KEYFRAME_ROTATION], f"entry {i} rotation dur [s]")
                d = _ms(ctx, dur, 1000, [i, KEYFRAME_ROTATION, "dur"], f"entry {i} rotation dur")
                parts["torso"] = (d, _turn(ctx, rv.get("dir"), rv.get("deg"), [i, KEYFRAME_ROTATION]))
            except _Bad:
                pass
    return parts


def _keyframe_symbols(ctx: _Ctx, rows: list[tuple[int, int, dict]]) -> tuple[dict[str, Value], dict[str, list[Symbol]]]:
    """The start pose (the first entry's parts without a duration) and each column's
    symbols; overlaps clamped (LAB-I031), empty ones dropped (LAB-I032)."""
    initial: dict[str, Value] = {}
    cols: dict[str, list[Symbol]] = {}
    last_end: dict[str, int] = {}
    first_i = rows[0][0]
    for i, start, parts in rows:
        negative: list[str] = []
        clamped: list[str] = []
        dropped: list[str] = []
        lo_seen = 0
        for col, (d, val) in parts.items():
            if i == first_i and d <= 0:
                # The start pose. Two published files carry a negative duration here.
                if d < 0:
                    negative.append(col)
                initial[col] = val
                continue
            if d <= 0:
                dropped.append(col)
                continue
            s, end = start, start + d
            lo = last_end.get(col, 0)
            if s < lo:
                if end <= lo:
                    dropped.append(col)
                    continue
                clamped.append(col)
                lo_seen = lo
                s = lo
            cols.setdefault(col, []).append(Symbol(s, end - s, val))
            last_end[col] = end
        if negative:
            ctx.warn("LAB-I030", f"entry {i}: negative duration in the first entry ({_which(negative, parts)}); "
                     "read as the start pose", [i])
        if clamped:
            ctx.warn("LAB-I031", f"entry {i} starts at {start} ms, before "
                     f"{'the previous movement ended' if lo_seen else 'the start'} ({lo_seen} ms), "
                     f"{_which(clamped, parts)}: start clamped to {lo_seen} ms, arrival kept", [i, "time"])
        if dropped:
            ctx.warn("LAB-I032", f"entry {i}: no positive duration left ({_which(dropped, parts)}); "
                     "a movement needs one, dropped", [i])
    return initial, cols


def _which(cols: list[str], parts: Mapping[str, Any]) -> str:
    return f"all {len(cols)} parts" if len(cols) == len(parts) and len(cols) > 1 else ", ".join(cols)


def _import_v1(ctx: _Ctx, data: dict, name: str | None, default_name: str) -> Score:
    if all(_POSITION_RE.fullmatch(k) for k in data):
        gname, poses, base = None, data, []
    else:
        keys = list(data)
        pick = keys[0]
        if len(keys) > 1:
            wanted = [k for k in keys if name and score_name(k) == name]
            pick = wanted[0] if wanted else keys[0]
            ctx.warn("LAB-I024", f"{len(keys)} gestures in this file ({', '.join(keys)}); imported "
                     f"{json.dumps(pick)}", [pick], hint="pass name= (or --name) to pick another")
        gname, poses, base = pick, data[pick], [pick]
    numbered: dict[int, tuple[str, Any]] = {}
    for k, p in poses.items():
        m = _POSITION_RE.fullmatch(k)
        if not m:
            ctx.warn("LAB-I036", f"unknown key {json.dumps(k)} ignored (expected Position0, Position1, ...)", base + [k])
            continue
        n = int(m.group(1))
        if n in numbered:
            ctx.warn("LAB-I025", f"{k} repeats position number {n} ({numbered[n][0]}); ignored", base + [k])
            continue
        numbered[n] = (k, p)
    if not numbered:
        ctx.error("LAB-I008", "no Position entries: expected {\"Position0\": {...}, \"Position1\": {...}}", base)
        ctx.check()

    # Poses in position-number order (not dict order, not time order).
    poses_list: list[tuple[str, float | None, dict[str, Value]]] = []
    for n in sorted(numbered):
        k, p = numbered[n]
        path = base + [k]
        if not isinstance(p, dict):
            ctx.error("LAB-I006", f"{k}: expected an object {{\"start time\": [ms], \"head\": [dir, lvl], ...}}", path)
            continue
        values: dict[str, Value] = {}
        missing = [f"\"{q}\" ({c})" for q, c in V1_PARTS.items() if q not in p]
        if missing:
            ctx.error("LAB-I005", f"{k}: missing part{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
                      "every position needs head, right elbow, right wrist, left elbow and left wrist", path)
        for part, col in V1_PARTS.items():
            if part not in p:
                continue
            pv = p[part]
            if not (isinstance(pv, list) and len(pv) == 2):
                ctx.error("LAB-I006", f"{k} {part}: expected [direction, level], got {json.dumps(pv)}", path + [part])
                continue
            try:
                values[col] = _direction(ctx, pv[0], pv[1], path + [part, 0], path + [part, 1])
            except _Bad:
                pass
        if "rotation" in p:
            rv = p["rotation"]
            if not (isinstance(rv, list) and len(rv) == 2):
                ctx.error("LAB-I009", f"{k} rotation: expected [\"ToLeft\"|\"ToRight\", degrees], got {json.dumps(rv)}",
                          path + ["rotation"])
            else:
                try:
                    values["torso"] = _turn(ctx, rv[0], rv[1], path + ["rotation"])
                except _Bad:
                    pass
        t: float | None = None
        st = p.get("start time")
        if st is not None and st != [] and st != [""]:
            try:
                t = _number(ctx, st, path + ["start time"], f"{k} start time [ms]")
                t = float(_ms(ctx, t, 1, path + ["start time"], f"{k} start time"))
            except _Bad:
                pass
        poses_list.append((k, t, values))
    ctx.check()

    times = _v1_key_times(ctx, base, poses_list)
    kept = [(k, times[j], v) for j, (k, _, v) in enumerate(poses_list) if times[j] is not None]
    has_torso = any(isinstance(v.get("torso"), Turn) and v["torso"].degrees != 0 for _, _, v in kept)
    initial = dict(kept[0][2])
    if not has_torso:
        initial.pop("torso", None)
    cols: dict[str, list[Symbol]] = {}
    prev_t = 0
    for k, t, values in kept[1:]:
        for col, val in values.items():
            if col == "torso" and not has_torso:
                continue
            cols.setdefault(col, []).append(Symbol(prev_t, t - prev_t, val))
        prev_t = t
    sname = name or (score_name(gname) if gname else default_name)
    return Score(sname, Meta(), Timing("ms"), _initial(initial), _columns(cols))


def _v1_key_times(ctx: _Ctx, base: list, poses: list[tuple[str, float | None, dict]]) -> list[int | None]:
    """Arrival time [ms, IR time] of every position; None for a dropped one.

    Position0 is the start pose at t=0. The reference tool writes its start time as
    1 ms; a first start time of 0 or 1 ms therefore means t=0, any larger one is
    subtracted from every time. A later time is usable when it belongs to the longest
    strictly increasing run of positive times (in position order); the others (missing,
    negative, out of order) are derived: midway between the usable neighbours, or after
    the last one by the typical (median) step."""
    n = len(poses)
    raw: list[int | None] = [None if t is None else int(round(t)) for _, t, _ in poses]
    k0 = poses[0][0]
    t0 = raw[0]
    if t0 is None or t0 < 0:
        ctx.warn("LAB-I023", f"{k0} (the start pose) has {'no' if t0 is None else 'a negative'} start time; "
                 "taken as t=0", base + [k0])
        t0 = 0
    offset = t0 if t0 > 1 else 0
    rel: list[int | None] = [0] + [None if r is None else r - offset for r in raw[1:]]
    # Longest strictly increasing subsequence of positive times (position 0 fixed at 0).
    cand = [j for j in range(1, n) if rel[j] is not None and rel[j] > 0]
    best_len: dict[int, int] = {}
    prev: dict[int, int | None] = {}
    for j in cand:
        best_len[j], prev[j] = 1, None
        for i in cand:
            if i >= j:
                break
            if rel[i] < rel[j] and best_len[i] + 1 > best_len[j]:  # type: ignore[operator]
                best_len[j], prev[j] = best_len[i] + 1, i
    valid = {0}
    if cand:
        end = max(cand, key=lambda j: (best_len[j], -j))
        j: int | None = end
        while j is not None:
            valid.add(j)
            j = prev[j]
    vt = sorted(valid)
    steps = [rel[b] - rel[a] for a, b in zip(vt, vt[1:]) if b == a + 1]  # type: ignore[operator]
    if not steps:
        steps = [rel[b] - rel[a] for a, b in zip(vt, vt[1:])]  # type: ignore[operator]
    step = statistics.median_low(steps) if steps else 1000
    out: list[int | None] = [rel[j] if j in valid else None for j in range(n)]
    j = 1
    while j < n:
        if j in valid:
            j += 1
            continue
        a = j - 1  # valid (or derived) predecessor
        b = j
        while b < n and b not in valid:
            b += 1
        run = list(range(j, b))
        ta = out[a]
        assert ta is not None
        if b < n:
            tb = rel[b]
            assert tb is not None
            gap = len(run) + 1
            derived = [ta + (tb - ta) * (m + 1) // gap for m in range(len(run))]
            how = f"midway between {poses[a][0]} and {poses[b][0]}" if len(run) == 1 else \
                f"evenly between {poses[a][0]} and {poses[b][0]}"
        else:
            derived = [ta + step * (m + 1) for m in range(len(run))]
            how = f"{step} ms (the typical step) after {poses[a][0]}"
        last = ta
        for m, pj in enumerate(run):
            k = poses[pj][0]
            t = derived[m]
            if t <= last:
                ctx.warn("LAB-I022", f"{k}: {_why(raw[pj])} and no time fits between its neighbours; position "
                         "dropped", base + [k])
                out[pj] = None
                continue
            code = "LAB-I020" if raw[pj] is None else "LAB-I021"
            ctx.warn(code, f"{k}: {_why(raw[pj])}; placed at {t + offset} ms, {how}",
                     base + [k] + ([] if raw[pj] is None else ["start time"]),
                     hint="fix the start time in the source file to silence this")
            out[pj] = t
            last = t
        j = b
    return out


def _why(raw: int | None) -> str:
    if raw is None:
        return "no start time"
    if raw < 0:
        return f"negative start time {raw} ms"
    return f"start time {raw} ms is out of order"


# --------------------------------------------------------------------------- export


def export_json(score: Score, fmt: str = "keyframes", *, diagnostics: list[Diagnostic] | None = None) -> str:
    """Write ``score`` as LabanotationSuite JSON: ``fmt="keyframes"`` (gesture-library
    format) or ``"v1"`` (gesture-library-v1 Position format). Returns the JSON text.

    Approximations (only for scores that are not already a list of key poses shared by
    all columns) are described in docs/interop.md and appended as notes to
    ``diagnostics`` when a list is given. Raises :class:`LabanError` for scores that
    cannot be written (overlapping symbols, a Turn in a limb column...)."""
    if fmt in ("keyframe", "keyframes", "labanotation-json", "gesture-library"):
        fmt = "keyframes"
    elif fmt in ("v1", "position", "gesture-library-v1"):
        fmt = "v1"
    else:
        raise LabanError(Diagnostic("LAB-I045", Severity.ERROR, f"unknown export format {fmt!r}; expected "
                                    "\"keyframes\" or \"v1\""))
    notes: list[Diagnostic] = diagnostics if diagnostics is not None else []
    initial, rows, has_torso = _key_table(score, notes)
    if fmt == "keyframes":
        return _export_keyframes(score, initial, rows, has_torso)
    return _export_v1(score, initial, rows)


def _to_ms(score: Score, t: Any) -> int:
    if score.timing.unit == "ms":
        return int(t) if Fraction(t).denominator == 1 else int(round(Fraction(t)))
    return int(round(Fraction(t) * 60000 / Fraction(score.timing.tempo_bpm)))


def _key_table(score: Score, notes: list[Diagnostic]):
    """-> (initial or None, rows [(start_ms, end_ms, {column: value})], has_torso).

    Rows cover every interval between consecutive symbol boundaries (starts and ends of
    any column) in which at least one column moves; every row holds a value for every
    exported column."""
    errs: list[Diagnostic] = []
    cols: dict[str, list[tuple[int, int, Value]]] = {}
    for col, syms in score.columns.items():
        if col not in LIMBS and col != "torso":
            if syms:
                notes.append(Diagnostic("LAB-I042", Severity.WARNING,
                                        f"column {col!r} has no counterpart in the JSON formats; dropped"))
            continue
        lst = []
        for s in sorted(syms, key=lambda s: s.start):
            a, b = _to_ms(score, s.start), _to_ms(score, s.end)
            want = Turn if col == "torso" else Direction
            if not isinstance(s.value, want):
                errs.append(Diagnostic("LAB-I041", Severity.ERROR,
                                       f"column {col}: {s.value} is not a {'Turn' if col == 'torso' else 'direction'}",
                                       s.span))
                continue
            if b <= a:
                errs.append(Diagnostic("LAB-I040", Severity.ERROR,
                                       f"column {col}: symbol at {a} ms has no positive duration", s.span))
                continue
            if lst and a < lst[-1][1]:
                errs.append(Diagnostic("LAB-I040", Severity.ERROR,
                                       f"column {col}: symbol at {a} ms overlaps the previous one (ends {lst[-1][1]} ms)",
                                       s.span))
                continue
            lst.append((a, b, s.value))
        if lst:
            cols[col] = lst
    for col, v in score.initial.items():
        if col not in REST_POSE:
            notes.append(Diagnostic("LAB-I042", Severity.WARNING,
                                    f"start pose column {col!r} has no counterpart in the JSON formats; dropped"))
            continue
        want = Turn if col == "torso" else Direction
        if not isinstance(v, want):
            errs.append(Diagnostic("LAB-I041", Severity.ERROR, f"start pose {col}: {v} is not a "
                                   f"{'Turn' if col == 'torso' else 'direction'}"))
    if errs:
        raise LabanError(errs)
    has_torso = "torso" in cols or "torso" in score.initial
    out_cols = LIMBS + (("torso",) if has_torso else ())
    filled = [c for c in out_cols if c not in score.initial]
    if score.initial and filled:
        notes.append(Diagnostic("LAB-I044", Severity.NOTE, "start pose has no value for "
                                f"{', '.join(filled)}: written from the rest pose"))
    initial = {c: score.initial.get(c, REST_POSE[c]) for c in out_cols} if score.initial else None

    bounds = sorted({0} | {t for lst in cols.values() for a, b, _ in lst for t in (a, b)})
    rows: list[tuple[int, int, dict[str, Value]]] = []
    idx = {c: 0 for c in cols}
    current: dict[str, Value] = {c: score.initial[c] for c in out_cols if c in score.initial}
    split = held = False
    rest_filled: set[str] = set()
    for a, b in zip(bounds, bounds[1:]):
        row: dict[str, Value] = {}
        moving = False
        holding = False
        for c in out_cols:
            lst = cols.get(c, [])
            while idx.get(c, 0) < len(lst) and lst[idx[c]][1] <= a:
                current[c] = lst[idx[c]][2]
                idx[c] += 1
            i = idx.get(c, 0)
            if i < len(lst) and lst[i][0] <= a:
                s0, s1, v = lst[i]
                moving = True
                if s1 == b:
                    row[c] = v
                else:
                    split = True
                    row[c] = _partial(current.get(c, REST_POSE[c]), v, (b - s0) / (s1 - s0))
            else:
                if c not in current:
                    rest_filled.add(c)
                row[c] = current.get(c, REST_POSE[c])
                holding = True
        if moving:
            rows.append((a, b, row))
            held = held or holding
        # Arrivals at b update `current` at the next iteration.
    if split:
        notes.append(Diagnostic("LAB-I043", Severity.NOTE, "a symbol spans a boundary of another column: it was "
                                "split there, with the intermediate target rounded to the nearest direction"))
    if held:
        notes.append(Diagnostic("LAB-I043", Severity.NOTE, "columns change at different times: a column that "
                                "holds during a key pose is written as a move to where it already is"))
    if initial is None and not rows:
        # Nothing at all: both formats need one pose; write the rest pose as the start.
        initial = {c: REST_POSE[c] for c in out_cols}
        notes.append(Diagnostic("LAB-I044", Severity.NOTE, "the score is empty: written as the rest pose"))
    if rest_filled:
        notes.append(Diagnostic("LAB-I044", Severity.NOTE, f"{', '.join(sorted(rest_filled, key=COLUMNS.index))} "
                                "had no value before its first symbol: written from the rest pose"))
    return initial, rows, has_torso


def _partial(prev: Value, target: Value, u: float) -> Value:
    """Where a segment is at fraction ``u`` of a move from ``prev`` to ``target``,
    rounded to a symbol (nearest direction / interpolated turn)."""
    if isinstance(target, Turn):
        p = prev.degrees if isinstance(prev, Turn) else 0.0
        return Turn(round(p + u * (target.degrees - p), 6) + 0.0)
    a = prev.vector() if isinstance(prev, Direction) else None
    b = target.vector()
    if a is None or b is None:
        return target
    from laban.compiler.ir import slerp  # the IR's own interpolation

    return nearest_direction(slerp(a, b, u))


def _num(x: float) -> int | float:
    return int(x) if float(x).is_integer() else x


def _kf_part(dur_ms: int, v: Value) -> dict:
    if isinstance(v, Turn):
        side = "ToLeft" if v.degrees > 0 else "ToRight"
        return {"dur": dur_ms / 1000, "dir": side, "deg": _num(abs(v.degrees))}
    return {"dur": dur_ms / 1000, "dir": _H_OUT[v.horizontal], "lvl": _L_OUT[v.level]}


def _export_keyframes(score: Score, initial, rows, has_torso: bool) -> str:
    parts = dict(KEYFRAME_PARTS)
    if has_torso:
        parts[KEYFRAME_ROTATION] = "torso"
    entries: list[dict] = []
    if initial is not None:
        e: dict[str, Any] = {"time": 0.0}
        for p, c in parts.items():
            e[p] = _kf_part(0, initial[c])
        entries.append(e)
    for a, b, row in rows:
        e = {"time": a / 1000}
        for p, c in parts.items():
            e[p] = _kf_part(b - a, row[c])
        entries.append(e)
    texts = [(k, _TEXT_RE.fullmatch(v)) for k, v in score.meta.extra if k == "text"]
    for _, m in texts:
        if not m or not entries:
            continue
        start, dur, phrase = int(m.group(1)), int(m.group(2)), m.group(3)
        target = min(entries, key=lambda en: (abs(round(en["time"] * 1000) - start), "text" in en))
        if "text" in target:  # keep every phrase: add a time-only carrier would lose it; append
            target["text"]["phrase"] += " " + phrase
        else:
            target["text"] = {"dur": dur / 1000, "phrase": phrase}
    return json.dumps(entries, indent=2) + "\n"


def _v1_words(d: Direction) -> list[str]:
    return [_H_OUT[d.horizontal].title(), _L_OUT[d.level].title()]


def _v1_rotation(v: Value | None) -> list[str]:
    deg = v.degrees if isinstance(v, Turn) else 0.0
    if deg > 0:
        return ["ToLeft", str(_num(deg))]
    return ["ToRight", str(_num(-deg + 0.0))]


def _export_v1(score: Score, initial, rows) -> str:
    # Position0 is the start pose at the reference tool's t=0 ("1" ms); Position i
    # arrives at the end of row i. Rows are contiguous except after a gap, where a
    # holding position at the start of the next move keeps the timing.
    poses: list[tuple[int, dict[str, Value]]] = []
    start = initial if initial is not None else {c: REST_POSE[c] for c in LIMBS}
    poses.append((1, start))
    last_end = 0
    current = dict(start)
    for a, b, row in rows:
        if a > last_end:
            poses.append((a, dict(current)))
        poses.append((b, row))
        current = row
        last_end = b
    out: dict[str, Any] = {}
    for n, (t, vals) in enumerate(poses):
        p: dict[str, Any] = {"start time": [str(t)], "duration": ["-1" if n == len(poses) - 1 else "0"]}
        for part, col in V1_PARTS.items():
            p[part] = _v1_words(vals[col])  # type: ignore[arg-type]
        p["rotation"] = _v1_rotation(vals.get("torso"))
        out[f"Position{n}"] = p
    return json.dumps({score.name: out}, indent=4) + "\n"
