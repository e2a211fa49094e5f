"""Bad input gets a located error and exit 2, never a traceback: scores nested deeper
than the passes can recurse, files that are not UTF-8, and (hypothesis) arbitrary bytes
given to the parser and to the JSON importer."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from laban.cli import main
from laban.lang.errors import LabanError
from laban.lang.parser import MAX_NESTING, parse, parse_file

LEAF = "  pose 500 { head: forward high }\n"


def nested(depth: int, block: str = "repeat 2") -> str:
    return "score deep {\n" + f"  {block} {{\n" * depth + LEAF + "  }\n" * depth + "}\n"


@pytest.mark.parametrize("depth", [MAX_NESTING + 1, 400, 5000])
def test_deep_nesting_is_a_located_error(depth):
    with pytest.raises(LabanError) as e:
        parse(nested(depth), "deep.lab")
    d = e.value.diagnostics[0]
    assert d.code == "LAB-E027" and d.span is not None
    assert (d.span.file, d.span.line) == ("deep.lab", MAX_NESTING + 2)  # the first block too deep


def test_nesting_up_to_the_limit_compiles_through_the_passes():
    from laban.compiler.pipeline import score_from_source

    for block in ("repeat 1", "mirror"):
        s = score_from_source(nested(MAX_NESTING, block), "ok.lab", library=None)
        assert s.columns["head"]


@pytest.mark.parametrize("cmd", [["check"], ["fmt", "--check"], ["lint"], ["compile", "-o", "{out}"]])
def test_cli_deep_and_non_utf8_exit_2(cmd, tmp_path, capsys):
    deep = tmp_path / "deep.lab"
    deep.write_text(nested(400))
    latin = tmp_path / "latin.lab"
    latin.write_bytes("score x {\n  pose 500 { head: forward high }  # déjà\n}\n".encode("latin-1"))
    for path, code, where in ((deep, "LAB-E027", f"deep.lab:{MAX_NESTING + 2}:3"), (latin, "LAB-E026", "latin.lab:2:39")):
        argv = [c.replace("{out}", str(tmp_path / "o.json")) for c in cmd] + [str(path)]
        assert main(argv) == 2, argv
        err = capsys.readouterr()
        text = err.out + err.err
        assert code in text and where in text and "internal error" not in text, text


def test_non_utf8_file_is_located():
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "x.lab"
        p.write_bytes(b"score x {\n  pose 500 {\n    head: forward\xe9 high\n  }\n}\n")
        with pytest.raises(LabanError) as e:
            parse_file(p)
    d0 = e.value.diagnostics[0]
    assert d0.code == "LAB-E026" and (d0.span.line, d0.span.col) == (3, 18)


# -- fuzzing on bytes -----------------------------------------------------------------------

# Bytes that are mostly .lab (or JSON) with damage: random bytes, cut and spliced texts.
SAMPLE_LAB = ("score wave {\n  concept greet\n  timing ms\n  start { right_arm: place low }\n"
              "  repeat 2 {\n    pose 300 { right_arm: right high, right_forearm: place high }\n"
              "    mirror { pose 200 { head: left middle } }\n  }\n  variation 2 { pose 100 { torso: turn 45 } }\n}\n").encode()
SAMPLE_JSON = (b'[{"start time": ["0"], "right elbow": ["Place", "Low"], "head": ["Forward", "Normal"]},'
               b' {"start time": ["500"], "right elbow": ["Right", "High"]}]')


def damaged(sample: bytes) -> st.SearchStrategy[bytes]:
    cut = st.tuples(st.integers(0, len(sample)), st.integers(0, len(sample)), st.binary(max_size=12))
    spliced = cut.map(lambda c: sample[: min(c[0], c[1])] + c[2] + sample[max(c[0], c[1]):])
    return st.one_of(st.binary(max_size=300), spliced, st.lists(cut, min_size=1, max_size=4).map(
        lambda cs: _apply(sample, cs)))


def _apply(sample: bytes, cuts) -> bytes:
    for a, b, ins in cuts:
        a, b = min(a, len(sample)), min(b, len(sample))
        sample = sample[: min(a, b)] + ins + sample[max(a, b):]
    return sample


def _only_laban_errors(call) -> None:
    try:
        call()
    except LabanError as e:
        assert e.diagnostics and all(d.code and d.message for d in e.diagnostics)


FUZZ = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _on_file(data: bytes, name: str, fn) -> None:
    """``fn(path)`` on ``data`` written to a file ``name``: only LabanErrors may come out."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / name
        p.write_bytes(data)
        _only_laban_errors(lambda: fn(p))


@FUZZ
@given(damaged(SAMPLE_LAB))
def test_parser_and_passes_on_bytes(data):
    from laban.compiler.pipeline import check_document

    _on_file(data, "fuzz.lab", lambda p: check_document(parse_file(p), library=None))


@FUZZ
@given(damaged(SAMPLE_JSON))
def test_json_importer_on_bytes(data):
    from laban.lang.interop import import_json

    _on_file(data, "fuzz.json", import_json)
