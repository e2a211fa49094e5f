"""What crosses the network: the score as JSON, and errors as JSON.

``score_json`` is the hardware-independent score (the flat IR) for clients that do not
parse ``.lab``: exact times stay exact (integers, or ``"p/q"`` strings for fractional
beats), values are their ``.lab`` spelling. ``score_lab`` is the same score as text and is
what an edge compiles.
"""

from __future__ import annotations

import json
from fractions import Fraction
from typing import Any

__all__ = ["score_to_json", "diagnostic_json", "error_body", "not_built"]


def _time(t: Any) -> int | float | str:
    if isinstance(t, Fraction):
        return t.numerator if t.denominator == 1 else f"{t.numerator}/{t.denominator}"
    return t


def score_to_json(score: Any) -> dict[str, Any]:
    """The flat IR of ``score`` as plain JSON (see the module docstring)."""
    tm = score.timing
    meta = score.meta
    return {
        "name": score.name,
        "concept": meta.concept,
        "words": list(meta.words),
        "source": meta.source,
        "license": meta.license,
        "timing": {"unit": tm.unit, "tempo_bpm": None if tm.tempo_bpm is None else _time(Fraction(tm.tempo_bpm))},
        "duration_s": round(tm.to_seconds(score.duration), 6),
        "initial": {c: str(v) for c, v in score.initial.items()},
        "columns": {
            c: [{"start": _time(s.start), "duration": _time(s.duration), "value": str(s.value),
                 "line": s.span.line if s.span else None, "col": s.span.col if s.span else None} for s in syms]
            for c, syms in score.columns.items()
        },
    }


def diagnostic_json(d: Any) -> dict[str, Any]:
    out = {"code": d.code, "severity": d.severity.value, "message": d.message,
           "line": d.span.line if d.span else None, "col": d.span.col if d.span else None}
    if d.hint:
        out["hint"] = d.hint
    return out


def error_body(code: str, message: str, field: str | None = None, diagnostics: list | None = None,
               hint: str | None = None) -> dict[str, Any]:
    """``{"error": {"code", "message", "field", "line"?, "col"?, "hint"?, "diagnostics"}}``.
    ``line``/``col`` are those of the first diagnostic that has a position."""
    diags = [diagnostic_json(d) for d in (diagnostics or [])]
    err: dict[str, Any] = {"code": code, "message": message, "field": field, "diagnostics": diags}
    located = next((d for d in diags if d.get("line") is not None), None)
    if located:
        err["line"], err["col"] = located["line"], located["col"]
    if hint:
        err["hint"] = hint
    return {"error": err}


def not_built(err: Any, field: str) -> bytes:
    """The body (JSON bytes) of ``contract.NotBuilt``, ``{"built": false, "error": {...}}``,
    for ``err``, a ``LabanError`` raised while building the text of ``field``. (Here, not
    in ``contract``: the compile process builds it and imports no pydantic.)"""
    d = err.diagnostics[0] if err.diagnostics else None
    body = error_body(d.code if d else "RUN-E100", d.message if d else str(err), field, err.diagnostics,
                      d.hint if d else None)
    return json.dumps({"built": False, **body}).encode()
