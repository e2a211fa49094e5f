"""``laban plot``: a compiled gesture's joint trajectories against time, key poses marked.

One panel per joint group of the robot (head, right arm, left arm, then any other joint
that moves), one line per joint [rad], a dashed vertical line at every key pose labelled
K1, K2, ... and a legend listing what arrives at each key pose. Drawn as SVG by hand
(no plotting library needed); PNG through cairosvg.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence
from xml.sax.saxutils import escape

__all__ = ["trajectory_to_svg", "plot_gesture"]

_PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
_W, _PANEL_H, _LEFT, _RIGHT, _GAP = 720.0, 130.0, 60.0, 150.0, 26.0


def _nice_ticks(lo: float, hi: float, n: int = 4) -> list[float]:
    import math

    span = hi - lo or 1.0
    raw = span / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=raw)
    first = math.ceil(lo / step) * step
    out, v = [], first
    while v <= hi + 1e-9:
        out.append(round(v, 10))
        v += step
    return out


def trajectory_to_svg(traj: Any, groups: dict[str, Sequence[str]] | None = None, title: str | None = None) -> str:
    """SVG of a :class:`laban.backends.trajectory.Trajectory`."""
    joints = list(traj.joints)
    times = list(traj.times)
    cols = {j: [row[i] for row in traj.positions] for i, j in enumerate(joints)}
    moving = [j for j in joints if max(cols[j]) - min(cols[j]) > 1e-4]
    panels: list[tuple[str, list[str]]] = []
    used: set[str] = set()
    for g, js in (groups or {}).items():
        js = [j for j in js if j in cols]
        if js:
            panels.append((g, js))
            used.update(js)
    rest = [j for j in moving if j not in used]
    if rest:
        panels.append(("other", rest))
    if not panels:
        panels.append(("joints", joints[:8]))
    t_end = max(times[-1] if times else 1.0, 1e-3)
    kfs = list(getattr(traj, "keyframes", []) or [])
    legend_h = 14.0 * (len(kfs) + 1)
    top = 44.0
    height = top + len(panels) * (_PANEL_H + _GAP) + 30 + legend_h
    plot_w = _W - _LEFT - _RIGHT

    def X(t: float) -> float:
        return _LEFT + plot_w * t / t_end

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{_W:.0f}" height="{height:.0f}" viewBox="0 0 {_W:.0f} {height:.0f}">',
           f'<rect width="{_W:.0f}" height="{height:.0f}" fill="#fff"/>']
    ttl = title or f"{traj.gesture} on {traj.robot}"
    out.append(f'<text x="{_W / 2:.0f}" y="22" font-size="14" font-weight="bold" text-anchor="middle" '
               f'font-family="sans-serif">{escape(ttl)}</text>')
    y = top
    for name, js in panels:
        vals = [v for j in js for v in cols[j]]
        lo, hi = min(vals), max(vals)
        if hi - lo < 0.2:
            mid = (hi + lo) / 2
            lo, hi = mid - 0.1, mid + 0.1
        pad = 0.08 * (hi - lo)
        lo, hi = lo - pad, hi + pad

        def Y(v: float, lo=lo, hi=hi, y=y) -> float:
            return y + _PANEL_H * (1 - (v - lo) / (hi - lo))

        out.append(f'<rect x="{_LEFT:.1f}" y="{y:.1f}" width="{plot_w:.1f}" height="{_PANEL_H:.1f}" fill="none" stroke="#000" stroke-width="0.8"/>')
        out.append(f'<text x="{_LEFT + 4:.1f}" y="{y + 12:.1f}" font-size="10" font-weight="bold" font-family="sans-serif">{escape(name)}</text>')
        for tv in _nice_ticks(lo, hi):
            out.append(f'<line x1="{_LEFT - 4:.1f}" y1="{Y(tv):.1f}" x2="{_LEFT + plot_w:.1f}" y2="{Y(tv):.1f}" stroke="#eee" stroke-width="0.6"/>')
            out.append(f'<text x="{_LEFT - 6:.1f}" y="{Y(tv) + 3:.1f}" font-size="8" text-anchor="end" font-family="sans-serif">{tv:g}</text>')
        for k, kf in enumerate(kfs, start=1):
            out.append(f'<line x1="{X(kf.time):.1f}" y1="{y:.1f}" x2="{X(kf.time):.1f}" y2="{y + _PANEL_H:.1f}" '
                       f'stroke="#888" stroke-width="0.8" stroke-dasharray="3,3"/>')
            if name == panels[0][0]:
                out.append(f'<text x="{X(kf.time):.1f}" y="{y - 3:.1f}" font-size="8" text-anchor="middle" '
                           f'font-family="sans-serif">K{k}</text>')
        for i, j in enumerate(js):
            color = _PALETTE[i % len(_PALETTE)]
            pts = " ".join(f"{X(t):.1f},{Y(v):.1f}" for t, v in zip(times, cols[j]))
            out.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="1.4"/>')
            ly = y + 14 + 13 * i
            out.append(f'<line x1="{_LEFT + plot_w + 10:.1f}" y1="{ly - 3:.1f}" x2="{_LEFT + plot_w + 26:.1f}" y2="{ly - 3:.1f}" stroke="{color}" stroke-width="2"/>')
            out.append(f'<text x="{_LEFT + plot_w + 30:.1f}" y="{ly:.1f}" font-size="9" font-family="sans-serif">{escape(j)}</text>')
        out.append(f'<text x="14" y="{y + _PANEL_H / 2:.1f}" font-size="9" font-family="sans-serif" '
                   f'transform="rotate(-90 14 {y + _PANEL_H / 2:.1f})" text-anchor="middle">rad</text>')
        y += _PANEL_H + _GAP
    y -= _GAP - 4
    for tv in _nice_ticks(0.0, t_end, 8):
        out.append(f'<line x1="{X(tv):.1f}" y1="{y - 4:.1f}" x2="{X(tv):.1f}" y2="{y:.1f}" stroke="#000"/>')
        out.append(f'<text x="{X(tv):.1f}" y="{y + 10:.1f}" font-size="8" text-anchor="middle" font-family="sans-serif">{tv:g}</text>')
    out.append(f'<text x="{_LEFT + plot_w / 2:.1f}" y="{y + 22:.1f}" font-size="9" text-anchor="middle" font-family="sans-serif">time [s]</text>')
    y += 40
    for k, kf in enumerate(kfs, start=1):
        arr = ", ".join(f"{s.get('column')}: {s.get('value')}" for s in kf.symbols) or "start pose"
        out.append(f'<text x="{_LEFT:.1f}" y="{y:.1f}" font-size="9" font-family="sans-serif">'
                   f'K{k}  {kf.time:.2f} s  {escape(arr)}</text>')
        y += 14
    out.append("</svg>")
    return "\n".join(out) + "\n"


def plot_gesture(score: Any, robot: str = "pepper", path: str | Path = "joints.png", *, scale: float = 1.5) -> Path:
    """Compile ``score`` for ``robot`` and write the trajectory plot (.svg or .png)."""
    from laban.backends.compile import compile_gesture
    from laban.backends.robots import get_robot
    from laban.lang.errors import Diagnostic, LabanError, Severity

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".svg", ".png"):
        raise LabanError(Diagnostic("LAB-I230", Severity.ERROR, f"cannot write a plot as '{suffix or p.name}'",
                                    hint="use an output file ending in .svg or .png"))
    rob = get_robot(robot)
    traj = compile_gesture(score, rob)
    svg = trajectory_to_svg(traj, dict(getattr(rob, "groups", {}) or {}))
    if suffix == ".svg":
        p.write_text(svg, encoding="utf-8")
    else:
        import cairosvg

        cairosvg.svg2png(bytestring=svg.encode("utf-8"), write_to=str(p), scale=scale)
    return p
