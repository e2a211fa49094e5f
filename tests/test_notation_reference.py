"""The reference tool's key-frame algorithms (lang/notation/reference.py, refnotate.py):
each step on inputs with known answers, and (with ../shared) the reference's own output."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from laban.cli import main
from laban.compiler.pipeline import load_score
from laban.lang.directions import Direction
from laban.lang.notation import reference as ref
from laban.lang.notation.capture import read_capture
from laban.lang.notation.compare import RefPose, edit_distance, read_v1_json, sequence_agreement
from laban.lang.notation.notate import notate
from laban.lang.notation.synth import capture_from_score

FIX = Path(__file__).parent / "fixtures" / "notation"
KINECT = Path(__file__).resolve().parents[2] / "shared" / "reference" / "labanotation-suite" / "kinect-capture"
CAPTURES = sorted(KINECT.glob("*.csv")) if KINECT.is_dir() else []


@pytest.mark.parametrize("theta, phi, want", [
    (10.0, 123.0, "place high"), (22.4, 0.0, "place high"), (22.5, 0.0, "forward high"),
    (45.0, 22.5, "forward high"), (45.0, 22.6, "left_forward high"), (45.0, -22.4, "forward high"),
    (45.0, -22.5, "right_forward high"), (67.5, 0.0, "forward middle"), (90.0, 90.0, "left middle"),
    (90.0, -90.0, "right middle"), (90.0, 180.0, "backward middle"), (90.0, -157.5, "backward middle"),
    (90.0, -157.4, "right_backward middle"), (90.0, 157.5, "left_backward middle"), (112.5, 0.0, "forward low"),
    (135.0, 45.0, "left_forward low"), (157.4, -100.0, "right low"), (157.5, 0.0, "place low"),
])
def test_bins_follow_the_reference_boundaries(theta, phi, want):
    assert ref.bins([theta], [phi]) == [Direction.parse(want)]


def test_spherical_angles():
    th, ph = ref.spherical(np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 2.0, 0], [0, -1.0, 0], [-1.0, 0, -1.0]]))
    assert np.allclose(th, [0, 90, 90, 90, 135])
    assert np.allclose(ph, [0, 0, 90, -90, 180])


def _upright(yaw_deg: float, n: int = 1):
    """Shoulders and spine_mid of a performer facing +x, turned by yaw about z."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    sl, sr, sm = (np.tile(R @ np.array(p), (n, 1)) for p in ([0, 0.2, 1.4], [0, -0.2, 1.4], [-0.03, 0, 1.1]))
    return sl, sr, sm, R


@pytest.mark.parametrize("yaw", [0.0, 40.0, -135.0])
def test_reference_axes_follow_the_performer(yaw):
    sl, sr, sm, R = _upright(yaw)
    axes = ref.reference_axes(sl, sr, sm)[0]
    assert np.allclose(axes @ axes.T, np.eye(3), atol=1e-9)
    assert np.allclose(axes[1], R @ [0, 1, 0])  # left = the shoulder line
    # forward is the normal of the shoulder/spine_mid plane: spine_mid 3 cm behind the
    # shoulders tips the frame back by atan(0.03 / 0.3)
    tilt = math.degrees(math.atan2(0.03, 0.3))
    assert math.degrees(math.acos(np.clip(axes[2] @ [0, 0, 1.0], -1, 1))) == pytest.approx(tilt, abs=1e-6)
    arm = R @ [0.0, -0.3, 0.0]  # the right arm held out to the side
    th, ph = ref.spherical(axes @ arm)
    assert ref.bins([th], [ph]) == [Direction.parse("right middle")]
    left_handed = ref.reference_axes(sl * [1, 1, -1], sr * [1, 1, -1], sm * [1, 1, -1], left_handed=True)[0]
    th2, ph2 = ref.spherical(left_handed @ (arm * [1, 1, -1]))
    assert (th2, ph2) == pytest.approx((th, ph))


def test_fill_gaps_inserts_interpolated_frames():
    t = np.array([0.0, 1, 2, 3, 5, 6, 9, 10]) / 30 + 0.0004 * np.array([0, 1, -1, 0, 1, 0, -1, 0])
    p = {"j": np.arange(8, dtype=float)[:, None] * [1.0, 0, 0]}
    times, out, filled = ref.fill_gaps(t, p)
    assert len(times) == 11 and np.allclose(np.diff(times), np.median(np.diff(t)))
    assert np.flatnonzero(filled).tolist() == [4, 7, 8]
    assert np.allclose(out["j"][:, 0], [0, 1, 2, 3, 3.5, 4, 5, 5 + 1 / 3, 5 + 2 / 3, 6, 7])


def test_gaussian_keeps_constants_and_matches_the_kernel():
    x = np.full((40, 3), 2.5)
    assert np.allclose(ref.gaussian(x, 5.0, 15), 2.5)
    impulse = np.zeros(61)
    impulse[30] = 1.0
    k = ref.gaussian(impulse, 3.0, 15)
    assert k.sum() == pytest.approx(1.0)
    assert np.count_nonzero(k) == 31 and k[30] == k.max()
    assert k[33] / k[30] == pytest.approx(math.exp(-0.5))


def test_peaks_alternate_and_skip_the_edges():
    y = np.concatenate([np.linspace(1, 0, 10), np.sin(np.linspace(0, 4 * np.pi, 81))])
    got = ref.peaks(y, 1e-6)
    # starts falling from its highest value: no peak at 0; the sine's two maxima
    assert got == [10 + 10, 10 + 50]
    assert ref.peaks(np.linspace(0, 1, 20), 1e-6) == []  # a peak at the end is not counted
    assert ref.peaks(np.array([0, 1, 0.9999999, 1.5, 0]), 1e-3) == [3]  # dips under delta are ignored


def test_total_energy_peaks_where_the_hands_stop():
    t = np.arange(120) / 30
    x = np.clip((t - 1.0) / 0.8, 0, 1)  # still, a reach of 0.8 s, still
    x = 0.5 - 0.5 * np.cos(np.pi * x)
    wl = np.stack([0.4 * x, np.zeros_like(t), np.zeros_like(t)], axis=1)
    wr = np.zeros_like(wl) + [0.1, 0, 0]
    e = ref.total_energy(wl, wr, 1 / 30)
    keys = ref.peaks(e, 1e-6)
    # the reach runs from frame 30 to 54: peaks where it sets off and where it arrives,
    # the lowest energy half-way, at full speed
    assert len(keys) == 2 and abs(keys[0] - 30) <= 3 and abs(keys[1] - 54) <= 3
    assert abs(int(e.argmin()) - 42) <= 2


def test_angular_speed_wraps_the_azimuth_unless_reproducing_the_reference():
    theta = np.full(10, 90.0)
    phi = np.array([170.0, 172, 174, 176, 178, -180, -178, -176, -174, -172])
    assert np.allclose(ref.angular_speed(theta, phi), 2.0)
    q = ref.angular_speed(theta, phi, quirks=True)
    assert q[4] == pytest.approx(abs(358 * math.sin(90.0)))  # the reference's unwrapped step, sin(90 rad)


def test_segment_valleys_find_the_dips():
    t = np.arange(150)
    speed = 3 + 2.5 * np.cos(2 * np.pi * t / 50)  # dips at 25, 75, 125
    labels = [i // 50 for i in t]  # a new direction label every 50 frames
    got = ref.segment_valleys(speed, labels, ref.RefParams(quirks=False))
    assert got == [25, 75, 125]


def test_merge_valleys_windows():
    valleys = [[0], [20, 21, 27], [50]]
    assert ref.merge_valleys(valleys, 60, 9) == [0, 22, 50]  # first, mean of 20, 21, 27, last
    # the reference passes over a stop right after one it took (21 here): mean of 20, 27
    assert ref.merge_valleys(valleys, 60, 9, quirks=True) == [0, 23, 50]
    # first window keeps its earliest stop, the last its latest
    assert ref.merge_valleys([[3, 10], [5], [30, 32]], 40, 9) == [3, 32]


def test_params_scale_with_the_frame_rate():
    p = ref.RefParams().scaled(60.0)
    assert (p.half_window, p.merge_frames, p.total_sigma) == (30, 18, 10.0)
    assert ref.RefParams().scaled(30.2) == ref.RefParams()


def test_edit_distance_and_sequence_agreement():
    assert edit_distance("kitten", "sitting") == 3
    assert edit_distance([], [1, 2]) == 2
    d = Direction.parse
    ours = [{"right_arm": d("place low")}, {"right_arm": d("place low")}, {"right_arm": d("right middle")}]
    theirs = [RefPose(0.0, {"right_arm": d("place low")}), RefPose(1.0, {"right_arm": d("right high")}),
              RefPose(2.0, {"right_arm": d("right middle")})]
    a = sequence_agreement(ours, theirs)
    assert a["parts"]["right_arm"] == pytest.approx(1 - 1 / 3)  # [pl, rm] vs [pl, rh, rm]
    assert a["parts"]["head"] == 1.0  # neither side holds it
    assert a["mean"] == pytest.approx((4 + 2 / 3) / 5)


@pytest.mark.parametrize("method", ["naive", "parallel", "total"])
def test_reference_methods_on_a_synthetic_capture(method):
    """The known arm poses of held.lab come back; the head is not notated (the reference
    writes it forward middle), nor the torso."""
    held = load_score(FIX / "held.lab")
    cap = capture_from_score(held, yaw=25.0, noise=0.003, seed=1)
    n = notate(cap, method=method)
    assert n.key_frames[0] == 0 and n.key_frames[-1] == len(n.times) - 1
    if method == "naive":
        assert len(n.key_frames) == cap.n_frames
    for pose in ({"right_arm": "right middle", "right_forearm": "right middle"},
                 {"right_arm": "right high", "right_forearm": "place high", "left_arm": "left high"}):
        assert any(all(str(kp[c]) == v for c, v in pose.items()) for kp in n.key_poses), pose
    assert all(str(kp["head"]) == "forward middle" for kp in n.key_poses)
    assert "torso" not in n.score.columns and "head" not in n.score.columns


def test_cli_methods(capsys):
    for method in ("naive", "parallel", "total", "stops"):
        assert main(["notate", str(FIX / "held_clean.csv"), "--method", method]) == 0
        assert f"--method {method}" in capsys.readouterr().out


# ------------------------------------------------------- the reference's own output


def _ref_frames(poses: list[RefPose]) -> list[int]:
    """The reference's frame indices: its reader numbers frames 1 ms + 33 ms per frame."""
    return [int(round((p.time * 1000 - 1) / 33)) for p in poses]


@pytest.mark.skipif(not CAPTURES, reason="../shared/reference kinect captures not present")
@pytest.mark.parametrize("method", ["naive", "parallel", "total"])
@pytest.mark.parametrize("path", CAPTURES, ids=lambda p: p.stem)
def test_reproduces_the_reference_output(path, method):
    n = notate(read_capture(path), method=method)
    theirs = read_v1_json(path.with_suffix(f".{method}.json"))
    assert sequence_agreement(n.key_poses, theirs)["mean"] >= 0.95
    assert abs(len(n.key_frames) - len(theirs)) <= 1
    # the same frames (ours also keep frame 0, the start pose), with the same directions
    assert set(_ref_frames(theirs)) <= set(n.key_frames) <= set(_ref_frames(theirs)) | {0}
    ours = dict(zip(n.key_frames, n.key_poses))
    for f, p in zip(_ref_frames(theirs), theirs):
        assert {c: ours[f][c] for c in p.targets} == dict(p.targets)
