"""laban notate: capture readers, body frame, key frames, dirty input, reference agreement."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

from laban.cli import main
from laban.compiler.emit import score_to_lab
from laban.compiler.pipeline import load_score, score_from_source
from laban.lang.directions import Direction, nearest_direction
from laban.lang.errors import LabanError
from laban.lang.notation.capture import KINECT_JOINTS, read_capture, read_generic, read_kinect_csv
from laban.lang.notation.compare import agreement, read_v1_json, v1_direction
from laban.lang.notation.notate import notate, quantize
from laban.lang.notation.synth import capture_from_score, random_held_score, write_kinect_csv

FIX = Path(__file__).parent / "fixtures" / "notation"
SHARED = Path(__file__).resolve().parents[2] / "shared"
KINECT = SHARED / "reference" / "labanotation-suite" / "kinect-capture"

# The distinct key poses of fixtures/notation/held.lab (columns it moves).
HELD_POSES = [
    {"right_arm": "right middle", "right_forearm": "right middle"},
    {"right_arm": "right high", "right_forearm": "place high", "left_arm": "forward middle", "left_forearm": "forward middle"},
    {"left_arm": "left high", "left_forearm": "left high", "head": "forward low"},
    {"right_arm": "place low", "right_forearm": "place low", "left_arm": "place low", "left_forearm": "place low",
     "head": "forward middle"},
]


def _arms(poses: list[dict[str, str]]) -> list[dict[str, str]]:
    """The poses without the head (which the reference methods do not notate)."""
    return [{c: d for c, d in p.items() if c != "head"} for p in poses]


def _changes(score) -> list[dict[str, str]]:
    """Symbols grouped by end time: what each key pose changes."""
    by: dict = {}
    for col, s in score.symbols():
        by.setdefault(s.end, {})[col] = str(s.value)
    return [by[t] for t in sorted(by)]


@pytest.fixture(scope="module")
def held():
    return load_score(FIX / "held.lab")


def test_quantize_matches_nearest_direction():
    rng = random.Random(3)
    vs = [(rng.gauss(0, 1), rng.gauss(0, 1), rng.gauss(0, 1)) for _ in range(300)]
    got = quantize(np.array(vs) / np.linalg.norm(vs, axis=1, keepdims=True))
    assert got == [nearest_direction(v) for v in vs]


@pytest.mark.parametrize("yaw", [0.0, 35.0, -80.0, 180.0])
def test_round_trip_any_facing(held, yaw):
    """Score -> synthetic capture (performer turned by yaw) -> score gives the key poses back."""
    n = notate(capture_from_score(held, yaw=yaw, noise=0.003, seed=2), method="stops")
    assert _changes(n.score) == HELD_POSES
    assert n.score.initial["right_arm"] == Direction.parse("place low")
    assert not [d for d in n.diagnostics if d.is_error]


@pytest.mark.parametrize("method", ["total", "parallel", "stops"])
def test_methods_find_the_stops(held, method):
    n = notate(capture_from_score(held, yaw=10, noise=0.003, seed=5), method=method)
    if method == "stops":
        assert _changes(n.score) == HELD_POSES
    if method == "total":  # the reference methods do not notate the head
        assert _changes(n.score) == _arms(HELD_POSES)
    # parallel adds key frames where one segment stops while another still moves;
    # every held pose is still among the key poses.
    for pose in (HELD_POSES if method == "stops" else _arms(HELD_POSES)):
        assert any(all(str(kp[c]) == d for c, d in pose.items()) for kp in n.key_poses), pose
    # Key times lie near the arrivals (0.6, 1.5, 2.4) or inside the holds after them.
    for t_arrive, pose in zip((0.6, 1.5, 2.4), HELD_POSES):
        assert any(t_arrive - 0.15 <= t <= t_arrive + 0.45 for t in n.key_times)


def test_naive_method_keeps_every_frame(held):
    cap = capture_from_score(held)
    n = notate(cap, method="naive")
    assert len(n.key_frames) == cap.n_frames
    assert {c: str(d) for c, d in n.key_poses[-1].items()} == {"head": "forward middle", **HELD_POSES[-1]}


def test_notated_score_writes_and_reparses(held):
    n = notate(capture_from_score(held, yaw=20), method="stops")
    text = score_to_lab(n.score)
    again = score_from_source(text, "notated.lab")
    assert again.columns == n.score.columns
    assert dict(again.initial) == dict(n.score.initial)


def test_kinect_csv_file_reads_like_the_capture(held, tmp_path):
    cap = capture_from_score(held, yaw=-30)
    p = write_kinect_csv(cap, tmp_path / "c.csv")
    back = read_kinect_csv(p)
    assert back.n_frames == cap.n_frames
    assert np.allclose(back.times, cap.times, atol=1e-6)
    assert np.allclose(back.positions, cap.positions, atol=1e-5)
    assert _changes(notate(back, method="stops").score) == HELD_POSES


@pytest.mark.parametrize("method", ["total", "parallel", "stops"])
def test_dirty_kinect_capture_gives_diagnostics_not_a_crash(method):
    """Every method: the dirty capture is notated as the clean one is."""
    n = notate(read_capture(FIX / "held_dirty.csv"), method=method)
    codes = {d.code for d in n.diagnostics}
    # truncated/short rows, NaN, untracked joint, jumps
    assert {"LAB-I202", "LAB-I203", "LAB-I204", "LAB-I208"} <= codes
    lines = sorted(d.span.line for d in n.diagnostics if d.code == "LAB-I202")
    assert lines == [31, 120]
    clean = notate(read_capture(FIX / "held_clean.csv"), method=method)
    assert _changes(n.score) == _changes(clean.score)
    if method != "parallel":
        assert _changes(n.score) == (HELD_POSES if method == "stops" else _arms(HELD_POSES))


@pytest.mark.parametrize("method", ["total", "stops"])
def test_clean_fixture_has_no_warnings(method):
    n = notate(read_capture(FIX / "held_clean.csv"), method=method)
    assert n.diagnostics == []
    assert _changes(n.score) == (HELD_POSES if method == "stops" else _arms(HELD_POSES))


@pytest.mark.parametrize("text, code", [
    ("", "LAB-I201"),
    ("1,2,3\n4,5,6\n", "LAB-I201"),  # only short rows: nothing usable
])
def test_unusable_kinect_files_raise(tmp_path, text, code):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(LabanError) as e:
        notate(read_capture(p))
    assert code in {d.code for d in e.value.diagnostics}


def test_missing_file_and_unknown_method(tmp_path, held):
    with pytest.raises(LabanError) as e:
        read_capture(tmp_path / "nope.csv")
    assert e.value.diagnostics[0].code == "LAB-I201"
    with pytest.raises(LabanError) as e:
        notate(capture_from_score(held), method="fastest")
    assert e.value.diagnostics[0].code == "LAB-I212"


def test_never_tracked_joint_is_an_error(held):
    cap = capture_from_score(held)
    cap.state[:, KINECT_JOINTS.index("elbow_right")] = 0
    with pytest.raises(LabanError) as e:
        notate(cap)
    assert e.value.diagnostics[0].code == "LAB-I210"
    assert "elbow_right" in e.value.diagnostics[0].message


# ------------------------------------------------------------- generic captures

_MAP = {"shoulder_left": "LShoulder", "shoulder_right": "RShoulder", "elbow_left": "LElbow", "elbow_right": "RElbow",
        "wrist_left": "LWrist", "wrist_right": "RWrist", "head": "Head", "neck": "Neck", "spine_base": "Pelvis",
        "spine_mid": "Chest"}
_KIN = {"LShoulder": "shoulder_left", "RShoulder": "shoulder_right", "LElbow": "elbow_left", "RElbow": "elbow_right",
        "LWrist": "wrist_left", "RWrist": "wrist_right", "Head": "head", "Neck": "neck", "Pelvis": "spine_base",
        "Chest": "spine_mid"}


def test_generic_csv_with_mapping(held, tmp_path):
    cap = capture_from_score(held, yaw=15)
    names = list(_KIN)
    header = ["time"] + [f"{n}_{a}" for n in names for a in "xyz"]
    rows = [",".join(header)]
    for t in range(cap.n_frames):
        vals = [f"{cap.times[t]:.6f}"]
        for n in names:
            vals += [f"{v:.6f}" for v in cap.positions[t, KINECT_JOINTS.index(_KIN[n])]]
        rows.append(",".join(vals))
    rows.append(rows[-1][:15])  # truncated last line
    (tmp_path / "cap.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "map.json").write_text(json.dumps({"joints": _MAP}))
    c = read_capture(tmp_path / "cap.csv", tmp_path / "map.json")
    n = notate(c, method="stops")
    assert _changes(n.score) == HELD_POSES
    assert [d.code for d in n.diagnostics] == ["LAB-I202"]


def test_npy_with_mapping_toml(held, tmp_path):
    cap = capture_from_score(held, yaw=-45)
    names = list(_KIN)
    arr = np.stack([cap.positions[:, KINECT_JOINTS.index(_KIN[n])] for n in names], axis=1)
    np.save(tmp_path / "cap.npy", arr)
    joints = "\n".join(f'{k} = "{v}"' for k, v in _MAP.items())
    (tmp_path / "map.toml").write_text(f"fps = 30\nnames = {json.dumps(names)}\n[joints]\n{joints}\n")
    n = notate(read_capture(tmp_path / "cap.npy", tmp_path / "map.toml"), method="stops")
    assert _changes(n.score) == HELD_POSES
    n = notate(read_capture(tmp_path / "cap.npy", tmp_path / "map.toml"))  # the default, total
    assert _changes(n.score) == _arms(HELD_POSES)


def test_left_handed_capture_is_mirrored_back(held, tmp_path):
    cap = capture_from_score(held, yaw=0)
    names = list(_KIN)
    arr = np.stack([cap.positions[:, KINECT_JOINTS.index(_KIN[n])] for n in names], axis=1)
    arr[:, :, 2] *= -1  # flip z: a left-handed camera frame
    np.save(tmp_path / "cap.npy", arr)
    m = {"joints": _MAP, "names": names, "fps": 30, "left_handed": True}
    assert _changes(notate(read_generic(tmp_path / "cap.npy", m), method="stops").score) == HELD_POSES
    assert _changes(notate(read_generic(tmp_path / "cap.npy", m)).score) == _arms(HELD_POSES)


@pytest.mark.parametrize("mapping, code", [
    ({"joints": {"elbow": "X"}}, "LAB-I206"),  # unknown laban joint
    ({"nojoints": 1}, "LAB-I206"),
    ({"joints": {"head": "Nope"}, "names": ["A"]}, "LAB-I206"),
])
def test_bad_mappings(tmp_path, mapping, code):
    np.save(tmp_path / "c.npy", np.zeros((10, 1, 3)))
    with pytest.raises(LabanError) as e:
        read_capture(tmp_path / "c.npy", mapping)
    assert e.value.diagnostics[0].code == code


def test_generic_capture_without_needed_joints(tmp_path):
    np.save(tmp_path / "c.npy", np.random.default_rng(0).normal(size=(10, 1, 3)))
    with pytest.raises(LabanError) as e:
        notate(read_capture(tmp_path / "c.npy", {"joints": {"head": 0}, "fps": 30}))
    assert e.value.diagnostics[0].code == "LAB-I210"


# ------------------------------------------------------------------------ CLI

def test_cli_notate(tmp_path, capsys):
    out = tmp_path / "held.lab"
    assert main(["notate", str(FIX / "held_dirty.csv"), "-o", str(out), "--name", "waved"]) == 0
    err = capsys.readouterr().err
    assert "LAB-I208" in err and "key frames" in err
    assert load_score(out).name == "waved"
    assert main(["notate", str(FIX / "held_dirty.csv"), "-o", str(out)]) == 2  # exists: refuses
    assert "--force" in capsys.readouterr().err
    assert main(["notate", str(FIX / "held_clean.csv"), "--method", "parallel"]) == 0
    assert capsys.readouterr().out.startswith("# notated from held_clean.csv")
    assert main(["notate", str(tmp_path / "missing.csv")]) == 2


# ------------------------------------------------------------ the v1 reference

def test_v1_direction_words():
    assert v1_direction(["Left Forward", "High"]) == Direction.parse("left_forward high")
    assert v1_direction(["Place", "Normal"]) == Direction.parse("place middle")


def test_read_v1_json_bad(tmp_path):
    (tmp_path / "x.json").write_text("[1, 2]")
    with pytest.raises(LabanError):
        read_v1_json(tmp_path / "x.json")


CAPTURES = sorted(KINECT.glob("*.csv")) if KINECT.is_dir() else []


@pytest.mark.skipif(not CAPTURES, reason="../shared/reference kinect captures not present")
@pytest.mark.parametrize("path", CAPTURES, ids=lambda p: p.stem)
def test_agreement_of_stops_with_reference_tool(path):
    n = notate(read_capture(path), method="stops")
    res = {alg: agreement(n, read_v1_json(path.with_suffix(f".{alg}.json"))) for alg in ("total", "parallel", "naive")}
    best = max(r["agreement"] for r in res.values())
    assert best >= 0.8, res
    # Key-frame counts in the range of the reference's total/parallel algorithms.
    assert 0.5 * res["total"]["ref_key_frames"] <= len(n.key_frames) <= 1.5 * res["parallel"]["ref_key_frames"]
    assert res["total"]["frame"] >= 0.85


def test_random_damage_never_crashes(tmp_path):
    """Cut, garble and shuffle rows of a clean capture: a score or a LabanError, nothing else."""
    rng = random.Random(11)
    lines = (FIX / "held_clean.csv").read_text().splitlines()
    for trial in range(25):
        ls = list(lines)
        for _ in range(rng.randint(1, 12)):
            i = rng.randrange(len(ls))
            op = rng.choice(["cut", "nan", "garble", "swap", "dup", "zero_state", "drop"])
            if op == "cut":
                ls[i] = ls[i][: rng.randrange(len(ls[i]) + 1)]
            elif op == "nan":
                f = ls[i].split(",")
                f[rng.randrange(len(f))] = rng.choice(["nan", "", "inf", "-1e308"])
                ls[i] = ",".join(f)
            elif op == "garble":
                ls[i] = "".join(rng.choice("0123456789,.-eX ") for _ in range(rng.randint(0, 80)))
            elif op == "swap":
                j = rng.randrange(len(ls))
                ls[i], ls[j] = ls[j], ls[i]
            elif op == "dup":
                ls.insert(i, ls[i])
            elif op == "zero_state":
                f = ls[i].split(",")
                for k in range(4, len(f), 4):
                    f[k] = "0"
                ls[i] = ",".join(f)
            else:
                del ls[i: i + rng.randint(1, 30)]
        p = tmp_path / f"t{trial}.csv"
        p.write_text("\n".join(ls))
        try:
            n = notate(read_capture(p))
        except LabanError:
            continue
        score_from_source(score_to_lab(n.score), "x.lab")  # what it writes is a valid score


@pytest.mark.parametrize("yaw", [0.0, 60.0])
def test_torso_turn_is_notated(yaw):
    """Shoulders turning against the hips (arms carried along) become torso turns, and a
    turn alone makes key frames."""
    score = load_score(FIX / "turn.lab")
    n = notate(capture_from_score(score, yaw=yaw, noise=0.002, seed=4), method="stops")
    torso = [(s.value.degrees, s.end) for s in n.score.columns["torso"]]
    assert [d for d, _ in torso] == [45.0, -45.0, 0.0]
    assert n.score.initial["torso"].degrees == 0.0
    assert [str(s.value) for s in n.score.columns["left_arm"]] == ["left middle", "place low"]
    assert "right_arm" not in n.score.columns  # held forward relative to the turning torso


@pytest.mark.skipif(not CAPTURES, reason="../shared/reference kinect captures not present")
def test_cli_compare_reports_each_reference_algorithm(capsys):
    assert main(["notate", str(CAPTURES[0]), "--compare"]) == 0
    err = capsys.readouterr().err
    for alg in ("total", "parallel", "naive"):
        assert any(line.startswith(alg) and "agreement" in line for line in err.splitlines())


def test_cli_compare_without_reference(capsys):
    assert main(["notate", str(FIX / "held_clean.csv"), "--compare"]) == 0
    assert "no reference output" in capsys.readouterr().err


GOLDEN = sorted((FIX / "golden").glob("*.lab"))


@pytest.mark.parametrize("golden", GOLDEN, ids=lambda p: p.stem)
def test_golden_notations_build(golden):
    score = load_score(golden)
    assert score.columns and score.timing.unit == "ms"


@pytest.mark.skipif(not CAPTURES, reason="../shared/reference kinect captures not present")
@pytest.mark.parametrize("golden", GOLDEN, ids=lambda p: p.stem)
def test_golden_notation_of_shared_capture(golden):
    """`laban notate` of each shared capture is unchanged (update the golden files on
    purpose: ``python tests/test_notation_notate.py --update-golden``)."""
    assert _golden_text(golden.stem) == golden.read_text()


def _golden_text(stem: str) -> str:
    n = notate(read_capture(KINECT / f"{stem}.csv"))
    return score_to_lab(n.score, header=[
        f"Notated by `laban notate` (defaults) from LabanotationSuite kinect-capture/{stem}.csv",
        "(Microsoft, MIT license); golden output of tests/test_notation_notate.py."])


@pytest.mark.parametrize("seed", range(12))
def test_random_scores_round_trip(seed):
    """Any sequence of held key poses, one small move or several big ones, any facing."""
    rng = random.Random(seed)
    score, expected = random_held_score(rng)
    n = notate(capture_from_score(score, yaw=rng.uniform(-90, 90), noise=0.004, seed=seed), method="stops")
    got = []
    for kp in n.key_poses:
        if not got or got[-1] != kp:
            got.append(dict(kp))
    assert got[1:] == expected


def test_durations_and_holds_follow_the_movement(held):
    """Symbols last while the segments move; the stops become holds."""
    n = notate(capture_from_score(held, yaw=-20, noise=0.003, seed=9), method="stops")
    for col, syms in held.columns.items():
        got = n.score.columns[col]
        assert len(got) == len(syms)
        for want, have in zip(syms, got):
            assert abs(have.start - want.start) <= 100, (col, want, have)
            assert abs(have.duration - want.duration) <= 120, (col, want, have)


if __name__ == "__main__":  # python tests/test_notation_notate.py --update-golden
    import sys

    if sys.argv[1:] != ["--update-golden"] or not CAPTURES:
        sys.exit("usage: python tests/test_notation_notate.py --update-golden  (needs ../shared)")
    for csv in CAPTURES:
        (FIX / "golden" / f"{csv.stem}.lab").write_text(_golden_text(csv.stem))
        print("wrote", FIX / "golden" / f"{csv.stem}.lab")
