"""Round trips over the 92 published scores in both JSON formats.

Reads ../shared/reference/labanotation-suite beside the repository; skipped when it is
absent (a fresh clone has no ../shared)."""

from __future__ import annotations

from pathlib import Path

import pytest

from laban.lang.interop import export_json, import_json

SUITE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "labanotation-suite"
KEYFRAMES = SUITE / "gesture-library"
V1 = SUITE / "gesture-library-v1"
LIMBS = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")

pytestmark = pytest.mark.skipif(not KEYFRAMES.is_dir() or not V1.is_dir(),
                                reason="../shared/reference/labanotation-suite not present")

# The published keyframe files were converted from v1 by sorting poses by start time, so
# the three v1 files with a missing/negative/out-of-order start time came out scrambled.
DIRTY = {"open two arms.json", "theme head down end.json", "wave happily.json"}
EXPECTED_WARNINGS = {
    ("keyframes", "open two arms.json"): ["LAB-I030", "LAB-I031"],
    ("keyframes", "wave happily.json"): ["LAB-I030", "LAB-I031"],
    ("v1", "open two arms.json"): ["LAB-I021"],
    ("v1", "theme head down end.json"): ["LAB-I021"],
    ("v1", "wave happily.json"): ["LAB-I021", "LAB-I020"],
}


def _files(folder: Path) -> list[Path]:
    return sorted(folder.glob("*.json")) if folder.is_dir() else []


@pytest.mark.parametrize("fmt,folder", [("keyframes", KEYFRAMES), ("v1", V1)])
def test_roundtrip_all_reference_scores(fmt, folder):
    files = _files(folder)
    assert len(files) == 92
    same = same_other = 0
    for f in files:
        score, warnings = import_json(f)
        assert [w.code for w in warnings] == EXPECTED_WARNINGS.get((fmt, f.name), []), f.name
        again, w2 = import_json(export_json(score, fmt), name=score.name)
        assert w2 == []
        same += again == score
        # Through the other format too: both can carry everything an imported score holds.
        other = "v1" if fmt == "keyframes" else "keyframes"
        via, w3 = import_json(export_json(score, other), name=score.name)
        same_other += via == score and not w3
    assert same == 92
    assert same_other == 92


def _poses(score):
    n = len(score.columns.get("head", ()))
    return [tuple(score.initial.get(c) for c in LIMBS)] + [
        tuple(score.columns[c][i].value for c in LIMBS) for i in range(n)]


def test_cross_format_same_key_poses():
    """The same gesture in both formats: identical key-pose sequences for 89 of 92 files
    (all but the three dirty ones). Timing differs: the keyframe files compress the first
    move from 500 ms to 50 ms, so in 86 files every arrival is 450 ms earlier; `away` and
    `away4` are identical. The rotation exists only in v1."""
    agree, shifted, identical = [], 0, set()
    for f in _files(KEYFRAMES):
        k, _ = import_json(f)
        v, _ = import_json(V1 / f.name)
        if k == v:
            identical.add(f.name)
        if _poses(k) == _poses(v):
            agree.append(f.name)
            ek = [s.end for s in k.columns.get("head", ())]
            ev = [s.end for s in v.columns.get("head", ())]
            shifted += bool(ek) and all(b - a == 450 for a, b in zip(ek, ev))
    assert {f.name for f in _files(KEYFRAMES)} - set(agree) == DIRTY
    assert shifted == 86
    assert identical == {"away.json", "away4.json"}


@pytest.mark.parametrize("folder", [KEYFRAMES, V1], ids=["keyframes", "v1"])
def test_reference_scores_survive_lab(folder):
    """JSON -> .lab text -> parse/lower/flatten gives the imported IR for every score."""
    from dataclasses import replace

    from laban.compiler.pipeline import score_from_source
    from laban.lang.interop import convert_file

    for f in _files(folder):
        score, _ = import_json(f)
        back = score_from_source(convert_file(f), f"{f.stem}.lab")
        assert back.meta.source == f"LabanotationSuite {folder.name}/{f.name}" and back.meta.license == "MIT"
        assert replace(back, meta=score.meta) == score, f.name
