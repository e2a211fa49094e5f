"""A score as a Labanotation staff picture (SVG; PNG through cairosvg).

Conventions drawn (Hutchinson Guest, *Labanotation*):

- time flows upward from the double start line; the starting position sits below it;
  a double line closes the score; bar lines cross the staff every second (``timing ms``)
  or every 4 beats (``timing beats``), numbered on the left;
- the three-line staff (centre line and two outer lines) holds the support and body
  columns; the torso turn goes in the right body column; the arm columns lie just
  outside the staff, the forearm columns outside them, the head column on the far right;
- direction symbols: place = rectangle; forward / backward = rectangle with a step
  cut at the top / bottom away from the limb's side; side = a wedge pointing to the side;
  diagonals = rectangle with the corner toward the direction drawn to a point;
- level: high striped, middle a dot, low black; length proportional to duration;
- turn symbols: the turn sign (slanted ends) with the amount in degrees.

Pure Python (no numpy), so rendering starts fast.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from laban.compiler import ir
from laban.lang.directions import Direction, Horizontal, Level

__all__ = ["Layout", "score_to_svg", "write_picture"]


@dataclass(frozen=True)
class Layout:
    px_per_s: float = 90.0  # [px/s] vertical scale
    col: float = 26.0  # column width [px]
    sym: float = 15.0  # symbol width [px]
    start_h: float = 26.0  # height of the starting-position area [px]
    margin: float = 28.0


# Columns from left to right; None = an empty staff column; "|" = a staff line.
_ORDER: tuple[str | None, ...] = (
    "left_forearm", "left_arm", "|", None, None, "|", None, "torso", "|", "right_arm", "right_forearm", "head",
)
_LABELS = {
    "left_forearm": "L fore", "left_arm": "L arm", "torso": "torso", "right_arm": "R arm",
    "right_forearm": "R fore", "head": "head",
}


def _shape(d: Direction, x: float, y: float, w: float, h: float, side: str) -> list[tuple[float, float]]:
    """Polygon of a direction symbol in the box (x, y) - (x + w, y + h), SVG y down."""
    s = min(w * 0.55, h * 0.4)  # size of the cut or point
    X0, X1, Y0, Y1 = x, x + w, y, y + h
    hz = d.horizontal
    if hz is Horizontal.PLACE:
        return [(X0, Y0), (X1, Y0), (X1, Y1), (X0, Y1)]
    if hz in (Horizontal.FORWARD, Horizontal.BACKWARD):
        xm = x + w / 2
        # The step is cut away from the limb's side; backward is forward upside down.
        if hz is Horizontal.FORWARD:
            if side == "right":
                return [(X0, Y0 + s), (xm, Y0 + s), (xm, Y0), (X1, Y0), (X1, Y1), (X0, Y1)]
            return [(X0, Y0), (xm, Y0), (xm, Y0 + s), (X1, Y0 + s), (X1, Y1), (X0, Y1)]
        if side == "right":
            return [(X0, Y0), (X1, Y0), (X1, Y1), (xm, Y1), (xm, Y1 - s), (X0, Y1 - s)]
        return [(X0, Y0), (X1, Y0), (X1, Y1 - s), (xm, Y1 - s), (xm, Y1), (X0, Y1)]
    if hz is Horizontal.RIGHT:
        return [(X0, Y0), (X0 + w * 0.3, Y0), (X1, y + h / 2), (X0 + w * 0.3, Y1), (X0, Y1)]
    if hz is Horizontal.LEFT:
        return [(X1, Y0), (X1 - w * 0.3, Y0), (X0, y + h / 2), (X1 - w * 0.3, Y1), (X1, Y1)]
    if hz is Horizontal.RIGHT_FORWARD:
        return [(X0, Y0 + s), (X1, Y0), (X1, Y1), (X0, Y1)]
    if hz is Horizontal.LEFT_FORWARD:
        return [(X0, Y0), (X1, Y0 + s), (X1, Y1), (X0, Y1)]
    if hz is Horizontal.RIGHT_BACKWARD:
        return [(X0, Y0), (X1, Y0), (X1, Y1), (X0, Y1 - s)]
    return [(X0, Y0), (X1, Y0), (X1, Y1 - s), (X0, Y1)]  # LEFT_BACKWARD


def _poly(points: list[tuple[float, float]], fill: str, extra: str = "") -> str:
    pts = " ".join(f"{px:.1f},{py:.1f}" for px, py in points)
    return f'<polygon points="{pts}" fill="{fill}" stroke="#000" stroke-width="1.2"{extra}/>'


def _direction_svg(d: Direction, x: float, y: float, w: float, h: float, side: str) -> str:
    pts = _shape(d, x, y, w, h, side)
    if d.level is Level.LOW:
        return _poly(pts, "#000")
    if d.level is Level.HIGH:
        return _poly(pts, "url(#hatch)")
    out = _poly(pts, "#fff")
    r = min(2.2, w / 6, h / 6)
    cx = x + w / 2
    if d.horizontal is Horizontal.RIGHT:
        cx = x + w * 0.38
    elif d.horizontal is Horizontal.LEFT:
        cx = x + w * 0.62
    return out + f'<circle cx="{cx:.1f}" cy="{y + h / 2:.1f}" r="{r:.1f}" fill="#000"/>'


def _turn_svg(t: ir.Turn, x: float, y: float, w: float, h: float, prev: float = 0.0) -> str:
    """The turn sign: ends slanting down toward the turning side. Which way it turns is
    the change from the previous facing; the label is the facing reached (``60 R``,
    ``45 L``, ``0`` = front), as the score writes it."""
    s = min(w * 0.6, h * 0.35)
    delta = t.degrees - prev
    if delta >= 0:  # turn left (counter-clockwise): ends slant down to the left
        pts = [(x, y + s), (x + w, y), (x + w, y + h - s), (x, y + h)]
    else:
        pts = [(x, y), (x + w, y + s), (x + w, y + h), (x, y + h - s)]
    deg = abs(t.degrees)
    label = "0" if deg == 0 else f"{deg:g}{'L' if t.degrees > 0 else 'R'}"
    return (_poly(pts, "#fff")
            + f'<text x="{x + w / 2:.1f}" y="{y + h / 2 + 3:.1f}" font-size="6.5" text-anchor="middle" '
              f'font-family="sans-serif">{label}</text>')


def _value_svg(col: str, v: ir.Value, x: float, y: float, w: float, h: float, prev: ir.Value | None = None) -> str:
    if isinstance(v, ir.Turn):
        return _turn_svg(v, x, y, w, h, prev.degrees if isinstance(prev, ir.Turn) else 0.0)
    return _direction_svg(v, x, y, w, h, "left" if col.startswith("left") else "right")


def score_to_svg(score: ir.Score, layout: Layout = Layout()) -> str:
    """The staff picture of a flat IR score as SVG text."""
    L = layout
    tm = score.timing
    dur_s = max(tm.to_seconds(score.duration), 0.5)
    cols = [c for c in _ORDER]
    known = {c for c in ir.COLUMNS}
    extra_cols = [c for c in score.columns if c not in known]  # unknown columns: far right
    cols += extra_cols
    width = 2 * L.margin + 34 + L.col * len([c for c in cols if c != "|"])
    title_h = 40.0
    label_h = 22.0
    staff_h = dur_s * L.px_per_s
    height = title_h + 14 + staff_h + 6 + L.start_h + label_h + L.margin
    y0 = title_h + 14 + staff_h  # y of time 0 (the start line)

    def ty(t: float) -> float:
        return y0 - t * L.px_per_s

    xs: dict[str, float] = {}
    lines: list[float] = []
    x = L.margin + 34
    for c in cols:
        if c == "|":
            lines.append(x)
            continue
        if c is not None:
            xs[c] = x
        x += L.col
    left_line, centre, right_line = lines
    out: list[str] = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.0f} {height:.0f}" data-y0="{y0:.2f}" data-px-per-s="{L.px_per_s:g}">',
        '<defs><pattern id="hatch" width="4" height="4" patternUnits="userSpaceOnUse" '
        'patternTransform="rotate(45)"><rect width="4" height="4" fill="#fff"/>'
        '<line x1="0" y1="0" x2="0" y2="4" stroke="#000" stroke-width="1.6"/></pattern></defs>',
        f'<rect width="{width:.0f}" height="{height:.0f}" fill="#fff"/>',
        f'<title>{escape(score.name)}</title>',
    ]
    title = escape(score.name)
    concept = escape(score.meta.concept) if score.meta.concept else None
    out.append(f'<text x="{width / 2:.1f}" y="20" font-size="14" font-weight="bold" text-anchor="middle" '
               f'font-family="serif">{title}</text>')
    if concept:
        out.append(f'<text x="{width / 2:.1f}" y="35" font-size="10" text-anchor="middle" font-family="serif" '
                   f'font-style="italic">concept: {concept}</text>')
    top = ty(dur_s)
    bottom = y0 + L.start_h + 6
    # Staff lines: from below the starting position to the end.
    for lx in lines:
        out.append(f'<line x1="{lx:.1f}" y1="{bottom:.1f}" x2="{lx:.1f}" y2="{top:.1f}" stroke="#000" stroke-width="1"/>')
    # Start (double) line at 0, end double line, bar lines.
    for yy, sw in ((y0, 1.4), (y0 - 3, 1.4), (top, 1.4), (top + 3, 1.4)):
        out.append(f'<line x1="{left_line:.1f}" y1="{yy:.1f}" x2="{right_line:.1f}" y2="{yy:.1f}" stroke="#000" stroke-width="{sw}"/>')
    if tm.unit == "ms":
        bar_s, tick_s = 1.0, 0.25
    else:
        spb = 60.0 / float(tm.tempo_bpm)  # type: ignore[arg-type]
        bar_s, tick_s = 4 * spb, spb
    k = 1
    while k * bar_s < dur_s - 1e-6:
        yy = ty(k * bar_s)
        out.append(f'<line x1="{left_line:.1f}" y1="{yy:.1f}" x2="{right_line:.1f}" y2="{yy:.1f}" stroke="#000" stroke-width="0.8"/>')
        out.append(f'<line x1="{L.margin + 10:.1f}" y1="{yy:.1f}" x2="{L.margin + 20:.1f}" y2="{yy:.1f}" stroke="#888" stroke-width="0.6"/>')
        out.append(f'<text x="{L.margin:.1f}" y="{yy + 3:.1f}" font-size="8" font-family="sans-serif">{k + 1}</text>')
        k += 1
    k = 1
    while k * tick_s < dur_s - 1e-6:
        yy = ty(k * tick_s)
        out.append(f'<line x1="{centre - 3:.1f}" y1="{yy:.1f}" x2="{centre + 3:.1f}" y2="{yy:.1f}" stroke="#000" stroke-width="0.6"/>')
        k += 1
    out.append(f'<text x="{L.margin:.1f}" y="{y0 - 4:.1f}" font-size="8" font-family="sans-serif">1</text>')
    unit = "s" if tm.unit == "ms" else "beats"
    out.append(f'<text x="{L.margin - 10:.1f}" y="{top - 6:.1f}" font-size="7" font-family="sans-serif" '
               f'fill="#555">{dur_s:.2f} s</text>' if unit == "s" else
               f'<text x="{L.margin - 10:.1f}" y="{top - 6:.1f}" font-size="7" font-family="sans-serif" '
               f'fill="#555">{float(score.duration):g} beats @ {float(tm.tempo_bpm):g}</text>')
    pad = (L.col - L.sym) / 2
    # Starting position below the start line.
    for c, v in score.initial.items():
        if c not in xs:
            continue
        out.append(_value_svg(c, v, xs[c] + pad, y0 + 4, L.sym, L.start_h - 6))
    for c, syms in score.columns.items():
        if c not in xs:
            continue
        prev = score.initial.get(c)
        for s in syms:
            a, b = tm.to_seconds(s.start), tm.to_seconds(s.end)
            ytop, ybot = ty(b) + 1, ty(a) - 1
            if ybot - ytop < 4:
                ytop = ybot - 4
            where = f' data-line="{s.span.line}" data-col="{s.span.col}"' if s.span else ""
            # one group per symbol: tools (laban studio) find it by column and source position
            out.append(f'<g class="symbol" data-column="{c}"{where}>'
                       + _value_svg(c, s.value, xs[c] + pad, ytop, L.sym, ybot - ytop, prev) + "</g>")
            prev = s.value
    # Column labels under the staff (staggered so neighbours never overlap).
    for i, (c, cx) in enumerate(xs.items()):
        lbl = escape(_LABELS.get(c, c))
        out.append(f'<text x="{cx + L.col / 2:.1f}" y="{bottom + 10 + 8 * (i % 2):.1f}" font-size="7" text-anchor="middle" '
                   f'font-family="sans-serif">{lbl}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def write_picture(score: ir.Score, path: str | Path, layout: Layout = Layout(), *, scale: float = 2.0) -> Path:
    """Write ``score`` as .svg or .png (by the file suffix)."""
    from laban.lang.errors import Diagnostic, LabanError, Severity

    p = Path(path)
    svg = score_to_svg(score, layout)
    suffix = p.suffix.lower()
    if suffix == ".svg":
        p.write_text(svg, encoding="utf-8")
    elif suffix == ".png":
        try:
            import cairosvg
        except ImportError:
            raise LabanError(Diagnostic("LAB-I230", Severity.ERROR, "PNG output needs cairosvg",
                                        hint="pip install 'laban[media]', or write .svg")) from None
        cairosvg.svg2png(bytestring=svg.encode("utf-8"), write_to=str(p), scale=scale)
    else:
        raise LabanError(Diagnostic("LAB-I230", Severity.ERROR, f"cannot write a picture as '{suffix or p.name}'",
                                    hint="use an output file ending in .svg or .png"))
    return p
