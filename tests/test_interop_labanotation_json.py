"""Import/export of the LabanotationSuite JSON formats on committed fixtures and inline
inputs (no ../shared needed)."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest

from laban.compiler.ir import Meta, Score, Symbol, Timing, Turn
from laban.lang.directions import Direction, Horizontal, Level
from laban.lang.errors import LabanError, Severity, render
from laban.lang.interop import CODES, attribution, detect_format, export_json, import_json, score_name

FIX = Path(__file__).resolve().parent / "fixtures" / "interop"
D = Direction.parse


def table(score: Score) -> dict[str, list[tuple[int, int, str]]]:
    return {c: [(s.start, s.duration, str(s.value)) for s in syms] for c, syms in score.columns.items()}


def roundtrip(score: Score, fmt: str) -> Score:
    text = export_json(score, fmt)
    again, warnings = import_json(text, name=score.name)
    assert warnings == []
    return again


# --------------------------------------------------------------------------- fixtures


def test_hello_keyframes():
    s, w = import_json(FIX / "hello.json")
    assert w == []
    assert s.name == "hello"
    assert s.timing == Timing("ms")
    assert s.initial == {
        "head": D("forward middle"),
        "right_arm": D("place low"),
        "right_forearm": D("place low"),
        "left_arm": D("place low"),
        "left_forearm": D("place low"),
    }
    assert set(s.columns) == {"head", "right_arm", "right_forearm", "left_arm", "left_forearm"}
    left = table(s)["left_arm"]
    assert left[:3] == [(0, 50, "place high"), (50, 500, "place high"), (550, 500, "left high")]
    assert left[-1] == (3550, 500, "place low")
    assert s.duration == 4050
    assert roundtrip(s, "keyframes") == s
    assert roundtrip(s, "v1") == s


def test_hello_v1():
    s, w = import_json(FIX / "hello.v1.json")
    assert w == []
    assert s.name == "hello"
    left = table(s)["left_arm"]
    # Position0 (start time "1" = t0) is the start pose; Position i arrives at its time.
    assert left[:3] == [(0, 500, "place high"), (500, 500, "place high"), (1000, 500, "left high")]
    assert s.duration == 4500
    assert "torso" not in s.columns and "torso" not in s.initial  # all rotations 0
    assert roundtrip(s, "v1") == s
    assert roundtrip(s, "keyframes") == s


def test_same_gesture_both_formats_same_poses():
    k, _ = import_json(FIX / "hello.json")
    v, _ = import_json(FIX / "hello.v1.json")
    assert k.initial == v.initial
    for col in k.columns:
        assert [x.value for x in k.columns[col]] == [x.value for x in v.columns[col]]
    # The keyframe version compresses the first move to 50 ms: later arrivals 450 ms earlier.
    assert [x.end + 450 for x in k.columns["head"][1:]] == [x.end for x in v.columns["head"][1:]]


def test_rotation_is_torso_turn():
    s, w = import_json(FIX / "deictic_you_rotate.v1.json")
    assert w == []
    assert s.initial["torso"] == Turn(0.0)
    assert [x.value for x in s.columns["torso"]] == [Turn(-60.0), Turn(-60.0), Turn(0.0)]  # ToRight 60
    text = export_json(s, "keyframes")
    assert '"rotation"' in text and '"ToRight"' in text
    assert roundtrip(s, "keyframes") == s
    assert roundtrip(s, "v1") == s


def test_dirty_v1_times_derived_with_warnings():
    s, w = import_json(FIX / "dirty_wave.v1.json")
    assert s.name == "dirty_wave"
    codes = [d.code for d in w]
    assert codes == ["LAB-I021", "LAB-I020"]
    assert all(d.severity is Severity.WARNING for d in w)
    assert "Position2" in w[0].message and "-300" in w[0].message and "1000 ms" in w[0].message
    assert "Position4" in w[1].message and "no start time" in w[1].message and "2000 ms" in w[1].message
    assert w[0].span.file.endswith("dirty_wave.v1.json") and w[0].span.line == 5
    assert w[1].span.line == 7
    # Key times 0 (start), 500, 1000 (derived midway), 1500, 2000 (derived: + median step).
    assert [(x.start, x.end) for x in s.columns["head"]] == [(0, 500), (500, 1000), (1000, 1500), (1500, 2000)]
    assert [x.value for x in s.columns["torso"]] == [Turn(0.0), Turn(30.0), Turn(30.0), Turn(0.0)]
    assert roundtrip(s, "v1") == s
    assert roundtrip(s, "keyframes") == s
    for d in w:
        render(d)  # renders without error


def test_dirty_keyframes_clamped_with_warnings():
    s, w = import_json(FIX / "dirty_open.json")
    codes = [d.code for d in w]
    assert codes == ["LAB-I030", "LAB-I031", "LAB-I034", "LAB-I033"]  # in source order
    assert w[3].severity is Severity.NOTE
    assert s.initial["head"] == D("forward high")
    assert table(s)["head"] == [(0, 1, "forward middle"), (1, 499, "forward middle"), (500, 1000, "place middle")]
    # `place normal` is kept (10 published key poses use it).
    assert s.columns["head"][-1].value == Direction(Horizontal.PLACE, Level.MIDDLE)
    assert s.meta.extra == (("text", "at 0 ms for 800 ms: open two arms"),)
    again = roundtrip(s, "keyframes")
    assert again == s
    assert roundtrip(s, "v1").columns == s.columns  # v1 has no text track


def test_fixtures_are_plain_published_format():
    for p in FIX.glob("*.json"):
        data = json.loads(p.read_text())
        assert detect_format(data) == ("v1" if p.name.endswith(".v1.json") else "keyframes")


# --------------------------------------------------------------------------- inline inputs


def _v1(poses: dict, name="g") -> str:
    full = {}
    for k, (t, head) in poses.items():
        p = {"duration": ["0"], "head": [head, "Normal"], "right elbow": ["Place", "Low"],
             "right wrist": ["Place", "Low"], "left elbow": ["Place", "Low"], "left wrist": ["Place", "Low"],
             "rotation": ["ToRight", "0"]}
        if t is not None:
            p["start time"] = [str(t)]
        full[k] = p
    return json.dumps({name: full}, indent=2)


def test_v1_positions_ordered_by_number_not_dict_order_or_time():
    poses = {f"Position{i}": (1 + 100 * i if i else 1, "Forward" if i % 2 else "Left") for i in range(12)}
    scrambled = dict(sorted(poses.items(), key=lambda kv: kv[0], reverse=True))  # Position9 before Position11
    s, w = import_json(_v1(scrambled))
    assert w == []
    heads = [str(x.value) for x in s.columns["head"]]
    assert heads == ["forward middle" if i % 2 else "left middle" for i in range(1, 12)]
    assert [x.end for x in s.columns["head"]] == [1 + 100 * i for i in range(1, 12)]


def test_v1_first_start_time_offset():
    s, _ = import_json(_v1({"Position0": (2000, "Left"), "Position1": (2500, "Forward")}))
    assert table(s)["head"] == [(0, 500, "forward middle")]


def test_v1_out_of_order_last_and_missing_first():
    s, w = import_json(_v1({"Position0": (None, "Left"), "Position1": (500, "Forward"),
                            "Position2": (2500, "Left"), "Position3": (200, "Forward")}))
    assert [d.code for d in w] == ["LAB-I023", "LAB-I021"]
    assert [x.end for x in s.columns["head"]] == [500, 2500, 3000]


def test_v1_unresolvable_time_dropped():
    s, w = import_json(_v1({"Position0": (1, "Left"), "Position1": (2, "Forward"),
                            "Position2": (None, "Right"), "Position3": (3, "Left")}))
    assert "LAB-I022" in [d.code for d in w]
    assert [str(x.value) for x in s.columns["head"]] == ["forward middle", "left middle"]


def test_v1_bare_positions_and_name():
    text = json.dumps(json.loads(_v1({"Position0": (1, "Left"), "Position1": (500, "Forward")}))["g"])
    s, _ = import_json(text, name="Deictic You D")
    assert s.name == "deictic_you_d"
    assert score_name("dont like4") == "dont_like4"
    assert score_name("4me") == "g_4me"


def test_v1_several_gestures_warns_and_picks_by_name():
    a = json.loads(_v1({"Position0": (1, "Left"), "Position1": (500, "Forward")}, name="a"))
    b = json.loads(_v1({"Position0": (1, "Left"), "Position1": (500, "Right")}, name="b"))
    text = json.dumps({**a, **b})
    s, w = import_json(text, name="b")
    assert [d.code for d in w] == ["LAB-I024"]
    assert s.columns["head"][0].value == D("right middle")


def test_text_input_and_pathlike(tmp_path):
    p = tmp_path / "my gesture.json"
    p.write_text((FIX / "hello.json").read_text())
    s1, _ = import_json(p)
    s2, _ = import_json(str(p))
    s3, _ = import_json(p.read_text(), name="my_gesture")
    assert s1.name == "my_gesture" and s1 == s2 == s3


def test_attribution():
    assert attribution("/x/gesture-library-v1/deictic you d.json") == (
        "LabanotationSuite gesture-library-v1/deictic you d.json", "MIT")
    assert attribution("mine.json") == ("mine.json", None)


# --------------------------------------------------------------------------- errors

_PART = '{"dur": 0.5, "dir": "forward", "lvl": "normal"}'


def _entry(**over: str) -> str:
    parts = {p: _PART for p in ("head", "relbow", "rwrist", "lelbow", "lwrist")}
    parts.update(over)
    body = ", ".join(f'"{k}": {v}' for k, v in parts.items() if v is not None)
    return "{" + '"time": 0.0, ' + body + "}"


BAD = [
    # (label, text, code, line, col, words the message must contain)
    ("trailing comma", '[\n  {"time": 0.0,}\n]', "LAB-I001", 2, 16, ["malformed JSON"]),
    ("unclosed", '[{"time": 0.0', "LAB-I001", 1, 14, ["malformed JSON"]),
    ("not json", "hello", "LAB-I007", None, None, ["cannot read"]),
    ("empty text", "", "LAB-I001", 1, 1, ["malformed JSON"]),
    ("number", "42", "LAB-I007", None, None, ["cannot read"]),
    ("object", '{"a": 1}', "LAB-I002", 1, 1, ["key frames", "Position0"]),
    ("empty list", "[]", "LAB-I008", 1, 1, ["empty"]),
    ("unknown dir", "[\n" + _entry(relbow='{"dur": 0.5, "dir": "upward", "lvl": "low"}') + "\n]",
     "LAB-I003", 2, None, ["upward", "left forward"]),
    ("unknown level", "[" + _entry(head='{"dur": 0.5, "dir": "forward", "lvl": "medium"}') + "]",
     "LAB-I004", 1, None, ["medium", "normal"]),
    ("missing part", "[" + _entry(lwrist=None) + "]", "LAB-I005", 1, 2, ["lwrist", "left_forearm"]),
    ("bad dur", "[" + _entry(head='{"dur": "soon", "dir": "forward", "lvl": "normal"}') + "]",
     "LAB-I006", 1, None, ["expected a number", "soon"]),
    ("part not object", "[" + _entry(head='"forward"') + "]", "LAB-I006", 1, None, ["dur"]),
    ("entry not object", "[1]", "LAB-I006", 1, 2, ["expected an object"]),
    ("no time", '[{"head": ' + _PART + "}]", "LAB-I006", 1, 2, ["time"]),
    ("v1 no positions", '{"g": {"Position0": 5}}', "LAB-I006", 1, 21, ["Position0"]),
    ("v1 bad dir", _v1({"Position0": (1, "Upward")}), "LAB-I003", None, None, ["Upward"]),
    ("v1 missing part", '{"g": {"Position0": {"start time": ["1"]}}}', "LAB-I005", 1, 21, ["right elbow"]),
    ("v1 bad part", _v1({"Position0": (1, "Left")}).replace('"Left",\n        "Normal"', '"Left"'),
     "LAB-I006", None, None, ["[direction, level]"]),
    ("v1 bad rotation", _v1({"Position0": (1, "Left")}).replace('"ToRight"', '"Sideways"'),
     "LAB-I009", None, None, ["ToLeft"]),
    ("v1 bad time", _v1({"Position0": (1, "Left")}).replace('"1"', '"soon"'), "LAB-I006", None, None, ["soon"]),
    ("v1 no Position keys", '{"g": {"Pose0": {}}}', "LAB-I002", 1, 1, ["Position0"]),
]


@pytest.mark.parametrize("label,text,code,line,col,words", BAD, ids=[b[0] for b in BAD])
def test_bad_input(label, text, code, line, col, words):
    with pytest.raises(LabanError) as ei:
        import_json(text, filename="bad.json") if code != "LAB-I007" else import_json(text)
    d = ei.value.diagnostics[0]
    assert d.code == code and d.is_error
    assert code in CODES
    for w in words:
        assert w in d.message, d.message
    if line is not None:
        assert d.span is not None and d.span.file == "bad.json" and d.span.line == line
    if col is not None:
        assert d.span.col == col
    str(ei.value)  # renders with an excerpt, no traceback


def test_error_excerpt_points_at_value():
    text = "[\n" + _entry(relbow='{"dur": 0.5, "dir": "upward", "lvl": "low"}') + "\n]"
    with pytest.raises(LabanError) as ei:
        import_json(text, filename="x.json")
    d = ei.value.diagnostics[0]
    assert text.splitlines()[d.span.line - 1][d.span.col - 1:].startswith('"upward"')
    assert "^" in str(ei.value)


def test_all_errors_reported_at_once():
    text = "[" + _entry(head='{"dur": 0.5, "dir": "up", "lvl": "low"}', lwrist=None) + "]"
    with pytest.raises(LabanError) as ei:
        import_json(text)
    assert sorted(d.code for d in ei.value.diagnostics) == ["LAB-I003", "LAB-I005"]


def test_missing_file():
    with pytest.raises(LabanError) as ei:
        import_json(FIX / "nope.json")
    assert ei.value.diagnostics[0].code == "LAB-I007"


# --------------------------------------------------------------------------- export


def test_export_keyframes_shape():
    s, _ = import_json(FIX / "hello.v1.json")
    data = json.loads(export_json(s))
    assert data[0]["time"] == 0.0 and data[0]["head"] == {"dur": 0.0, "dir": "forward", "lvl": "normal"}
    assert data[1]["lelbow"] == {"dur": 0.5, "dir": "place", "lvl": "high"}
    assert all(set(e) == {"time", "head", "relbow", "rwrist", "lelbow", "lwrist"} for e in data)
    v1 = json.loads(export_json(s, "v1"))
    p0 = v1["hello"]["Position0"]
    assert p0["start time"] == ["1"] and p0["head"] == ["Forward", "Normal"] and p0["rotation"] == ["ToRight", "0"]
    assert v1["hello"]["Position9"]["duration"] == ["-1"]


def test_export_splits_columns_changing_at_different_times():
    s = Score("mix", initial={"left_arm": D("place low")}, columns={
        "left_arm": (Symbol(0, 1000, D("left high")),),
        "head": (Symbol(0, 500, D("forward low")), Symbol(1500, 500, D("forward middle"))),
        "torso": (Symbol(200, 300, Turn(30.0)),),
        "right_hand": (Symbol(0, 100, D("place high")),),
    })
    notes: list = []
    k, w = import_json(export_json(s, "keyframes", diagnostics=notes))
    assert w == []
    assert {n.code for n in notes} == {"LAB-I042", "LAB-I043", "LAB-I044"}
    # Boundaries 0, 200, 500, 1000, (gap), 1500, 2000.
    assert [(x.start, x.end) for x in k.columns["head"]] == [(0, 200), (200, 500), (500, 1000), (1500, 2000)]
    # Every original arrival is kept.
    assert table(k)["left_arm"][2] == (500, 500, "left high")
    assert table(k)["head"][1][2] == "forward low" and table(k)["head"][3][2] == "forward middle"
    assert table(k)["torso"][1] == (200, 300, "turn left 30")
    # The split part of the long left-arm move is rounded to a neighbouring direction.
    assert table(k)["left_arm"][0][2] == "left low"
    assert "right_hand" not in k.columns
    # v1 has no gaps: a holding position keeps the timing of the head's second move.
    v, _ = import_json(export_json(s, "v1"))
    assert table(v)["head"][-2:] == [(1000, 500, "forward low"), (1500, 500, "forward middle")]
    # Exporting the re-imported score is stable.
    assert roundtrip(k, "keyframes") == k
    assert roundtrip(v, "v1") == v


def test_export_beats_timing_and_no_start_pose():
    s = Score("b", timing=Timing("beats", Fraction(120)), columns={
        "head": (Symbol(Fraction(1, 2), Fraction(1, 2), D("forward high")),)})
    k, _ = import_json(export_json(s))
    assert k.initial == {}
    assert table(k)["head"] == [(250, 250, "forward high")]
    assert table(k)["right_arm"] == [(250, 250, "place low")]  # rest pose filled in
    v, _ = import_json(export_json(s, "v1"))
    assert v.initial["head"] == D("forward middle")  # v1 always has Position0: the rest pose
    assert table(v)["head"] == [(0, 250, "forward middle"), (250, 250, "forward high")]


def test_export_errors():
    overlap = Score("o", columns={"head": (Symbol(0, 500, D("forward high")), Symbol(400, 500, D("forward low")))})
    with pytest.raises(LabanError) as ei:
        export_json(overlap)
    assert ei.value.diagnostics[0].code == "LAB-I040"
    wrong = Score("w", columns={"head": (Symbol(0, 500, Turn(10.0)),)})
    with pytest.raises(LabanError) as ei:
        export_json(wrong, "v1")
    assert ei.value.diagnostics[0].code == "LAB-I041"
    with pytest.raises(LabanError) as ei:
        export_json(Score("x"), "yaml")
    assert ei.value.diagnostics[0].code == "LAB-I045"


def test_text_track_roundtrip_and_meta():
    s = Score("t", Meta(extra=(("text", "at 0 ms for 800 ms: hello world"),)),
              initial={"head": D("forward middle")},
              columns={"head": (Symbol(0, 500, D("forward low")),)})
    data = json.loads(export_json(s))
    assert data[0]["text"] == {"dur": 0.8, "phrase": "hello world"}
    k, _ = import_json(json.dumps(data), name="t")
    assert k.meta.extra == s.meta.extra


# --------------------------------------------------------------------------- .lab and CLI


@pytest.mark.parametrize("fixture", sorted(p.name for p in FIX.glob("*.json")))
def test_json_to_lab_to_ir_is_the_imported_ir(fixture):
    from dataclasses import replace

    from laban.compiler.pipeline import score_from_source
    from laban.lang.interop import convert_file

    s, _ = import_json(FIX / fixture)
    lab = convert_file(FIX / fixture)
    assert f'source "{fixture}"' in lab
    back = score_from_source(lab, "converted.lab")
    assert replace(back, meta=replace(back.meta, source=None)) == s


def test_cli_import_export(tmp_path):
    from laban.cli import main

    lab = tmp_path / "hello.lab"
    assert main(["import", str(FIX / "hello.v1.json"), "-o", str(lab)]) == 0
    out = tmp_path / "hello.json"
    assert main(["export", str(lab), "--to", "labanotation-json-v1", "-o", str(out)]) == 0
    a, _ = import_json(FIX / "hello.v1.json")
    b, _ = import_json(out)
    assert a == b
