"""laban render: the SVG staff (shapes, level shading, layout) and PNG output."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from laban.cli import main
from laban.compiler import ir
from laban.compiler.pipeline import load_score
from laban.lang.directions import ALL_DIRECTIONS, Direction, Horizontal, Level
from laban.lang.errors import LabanError
from laban.lang.notation.render_svg import Layout, _shape, score_to_svg, write_picture

FIX = Path(__file__).parent / "fixtures" / "notation"
NS = {"s": "http://www.w3.org/2000/svg"}


def _polys(svg: str):
    root = ET.fromstring(svg)
    return root, root.findall(".//s:polygon", NS)


def _one(d: Direction, col: str = "right_arm", ms: int = 1000) -> ir.Score:
    return ir.Score("one", columns={col: (ir.Symbol(0, ms, d),)})


@pytest.mark.parametrize("level, fill", [(Level.HIGH, "url(#hatch)"), (Level.MIDDLE, "#fff"), (Level.LOW, "#000")])
def test_level_shading(level, fill):
    root, polys = _polys(score_to_svg(_one(Direction(Horizontal.FORWARD, level))))
    assert [p.get("fill") for p in polys] == [fill]
    dots = root.findall(".//s:circle", NS)
    assert len(dots) == (1 if level is Level.MIDDLE else 0)


def test_every_direction_has_its_own_shape_and_sides_mirror():
    w, h = 10.0, 40.0
    shapes = {}
    for d in ALL_DIRECTIONS:
        if d.level is not Level.MIDDLE:
            continue
        pts = tuple(_shape(d, 0, 0, w, h, "right"))
        shapes[d.horizontal] = pts
    assert len(set(shapes.values())) == 9  # nine distinct outlines
    # Left and right are mirror images of each other.
    mirror = tuple((w - x, y) for x, y in _shape(Direction.parse("left middle"), 0, 0, w, h, "right"))
    assert sorted(mirror) == sorted(shapes[Horizontal.RIGHT])
    # The forward symbol of a left limb is the mirror of a right limb's.
    fl = _shape(Direction.parse("forward low"), 0, 0, w, h, "left")
    fr = _shape(Direction.parse("forward low"), 0, 0, w, h, "right")
    assert sorted((w - x, y) for x, y in fl) == sorted(fr)


def test_length_is_proportional_to_duration():
    def height(ms):
        _, polys = _polys(score_to_svg(_one(Direction.parse("place high"), ms=ms), Layout(px_per_s=100)))
        ys = [float(pt.split(",")[1]) for pt in polys[0].get("points").split()]
        return max(ys) - min(ys)

    assert height(2000) == pytest.approx(2 * height(1000) + 2, abs=0.2)  # 1 px gap at each end


def test_time_flows_upward_and_columns_sit_on_their_side():
    s = ir.Score("t", columns={
        "left_arm": (ir.Symbol(0, 500, Direction.parse("left high")),),
        "right_arm": (ir.Symbol(500, 500, Direction.parse("right high")),),
    })
    _, polys = _polys(score_to_svg(s))
    (lx, ly), (rx, ry) = [
        (min(float(p.split(",")[0]) for p in poly.get("points").split()),
         min(float(p.split(",")[1]) for p in poly.get("points").split())) for poly in polys
    ]
    assert lx < rx  # the left arm is drawn left of the right arm
    assert ry < ly  # the later symbol is higher up


def test_fixture_picture_has_everything(tmp_path):
    score = load_score(FIX / "wave.lab")
    svg = score_to_svg(score)
    root, polys = _polys(svg)
    n_syms = sum(len(v) for v in score.columns.values())
    assert len(polys) == n_syms + len(score.initial)
    texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    assert "wave" in texts and "concept: hello" in texts
    assert "45L" in texts  # the torso turn
    assert any(t == "2" for t in texts)  # a bar number


def test_beats_timing_renders():
    s = ir.Score("b", timing=ir.Timing("beats", tempo_bpm=__import__("fractions").Fraction(120)),
                 columns={"head": (ir.Symbol(0, 8, Direction.parse("forward low")),)})
    svg = score_to_svg(s)
    assert "8 beats @ 120" in svg


def test_png_and_bad_suffix(tmp_path):
    score = load_score(FIX / "wave.lab")
    p = write_picture(score, tmp_path / "w.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(LabanError) as e:
        write_picture(score, tmp_path / "w.gif")
    assert e.value.diagnostics[0].code == "LAB-I230"


def test_cli_render(tmp_path, capsys):
    out = tmp_path / "w.svg"
    assert main(["render", str(FIX / "wave.lab"), "-o", str(out)]) == 0
    ET.fromstring(out.read_text())
    assert main(["render", str(FIX / "wave.lab")]) == 0
    assert capsys.readouterr().out.startswith("<svg")
    assert main(["render", str(tmp_path / "nope.lab"), "-o", str(out)]) == 2
