"""laban distance / laban cluster: the published geodesic score distance and clustering."""

from __future__ import annotations

import json
import math
import random
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from laban.cli import main
from laban.compiler import ir
from laban.lang.directions import WELL_DEFINED_DIRECTIONS, Direction
from laban.lang.errors import LabanError
from laban.lang.notation.cluster import cluster_scores, load_scores, variant_report
from laban.lang.notation.distance import distance, distance_matrix, pose_samples

FIX = Path(__file__).parent / "fixtures" / "notation"
D = Direction.parse


def _held(name: str, **cols: str) -> ir.Score:
    """Every named column starts at and holds one direction for 1 s."""
    return ir.Score(name, initial={c: D(v) for c, v in cols.items()},
                    columns={c: (ir.Symbol(0, 1000, D(v)),) for c, v in cols.items()})


def _random_score(rng: random.Random, name: str) -> ir.Score:
    cols = {}
    for c in ir.LIMB_COLUMNS:
        t, syms = 0, []
        for _ in range(rng.randint(0, 4)):
            dur = rng.choice([200, 500, 800])
            syms.append(ir.Symbol(t, dur, rng.choice(WELL_DEFINED_DIRECTIONS)))
            t += dur + rng.choice([0, 300])
        if syms:
            cols[c] = tuple(syms)
    if not cols:
        cols["head"] = (ir.Symbol(0, 500, D("forward low")),)
    return ir.Score(name, columns=cols)


@pytest.mark.parametrize("method", ["resample", "dtw"])
def test_identity_and_known_value(method):
    a = _held("a", right_arm="forward middle")
    b = _held("b", right_arm="left middle")
    assert distance(a, a, method=method) == 0.0
    n = 16
    expect = (n if method == "resample" else 2) * math.pi / 2  # dtw: the 2 key poses (0 s, 1 s)
    assert distance(a, b, method=method, n=n) == pytest.approx(expect)


def test_opposite_directions_and_place_middle():
    up, down = _held("u", left_arm="place high"), _held("d", left_arm="place low")
    assert distance(up, down, n=4) == pytest.approx(4 * math.pi)
    pm = _held("m", left_arm="place middle")
    assert distance(pm, pm) == 0.0
    assert distance(pm, up, n=4) == pytest.approx(4 * math.pi / 2)


def test_resample_ignores_tempo():
    a = ir.Score("a", columns={"right_arm": (ir.Symbol(0, 500, D("right high")), ir.Symbol(500, 500, D("place low")))})
    slow = ir.Score("s", columns={"right_arm": (ir.Symbol(0, 1000, D("right high")), ir.Symbol(1000, 1000, D("place low")))})
    beats = ir.Score("b", timing=ir.Timing("beats", Fraction(60)),
                     columns={"right_arm": (ir.Symbol(0, 2, D("right high")), ir.Symbol(2, 2, D("place low")))})
    assert distance(a, slow) == pytest.approx(0.0, abs=1e-6)
    assert distance(a, beats) == pytest.approx(0.0, abs=1e-6)
    assert distance(a, slow, method="dtw") == pytest.approx(0.0, abs=1e-6)


def test_missing_columns_count_as_rest():
    empty = ir.Score("e", columns={"head": (ir.Symbol(0, 1000, D("forward middle")),)})
    rest = _held("r", right_arm="place low", left_arm="place low", right_forearm="place low", left_forearm="place low")
    assert distance(empty, rest) == pytest.approx(0.0, abs=1e-9)


def test_in_progress_symbols_are_interpolated():
    s = ir.Score("s", initial={"right_arm": D("forward middle")},
                 columns={"right_arm": (ir.Symbol(0, 1000, D("left middle")),)})
    v = pose_samples(s, 3)[:, 1]  # right_arm column, at 0, 0.5 s, 1 s
    assert np.allclose(v[1], [math.sqrt(0.5), math.sqrt(0.5), 0.0])


def test_matrix_matches_pairs_and_is_a_metric():
    rng = random.Random(5)
    scores = [_random_score(rng, f"s{i}") for i in range(12)]
    M = distance_matrix(scores)
    assert M.shape == (12, 12) and np.allclose(M, M.T) and np.all(np.diag(M) == 0)
    for i, j in [(0, 1), (3, 7), (11, 2)]:
        assert M[i, j] == pytest.approx(distance(scores[i], scores[j]))
    for i in range(12):  # triangle inequality (a sum of metrics on the sphere)
        assert np.all(M[i][:, None] <= M[i][None, :] + M + 1e-9)
    Md = distance_matrix(scores[:5], method="dtw")
    assert Md[1, 3] == pytest.approx(distance(scores[1], scores[3], method="dtw"))


def test_unknown_method():
    with pytest.raises(LabanError):
        distance(_held("a", head="forward low"), _held("b", head="forward low"), method="euclid")


# ----------------------------------------------------------------- clustering


@pytest.fixture(scope="module")
def family():
    scores, diags = load_scores(FIX / "cluster")
    assert not diags
    return scores


def test_cluster_k_recovers_the_two_families(family):
    c = cluster_scores(family, k=2)
    groups = sorted(sorted(cl.members) for cl in c.clusters)
    assert groups == [["arms_forward", "arms_forward_low"], ["arms_up", "arms_up_slow", "arms_up_wide"]]
    for cl in c.clusters:
        assert cl.medoid in cl.members
        assert len(cl.concepts) == 1
    up = next(cl for cl in c.clusters if "arms_up" in cl.members)
    assert up.medoid == "arms_up"  # arms_up_slow is identical to it after time normalization
    assert c.purity == 1.0
    rep = variant_report(c, {s.name: s.meta.concept for s in family}, distance_matrix(family))
    assert rep["variant_pairs_same_cluster"] == 1.0
    assert rep["nearest_neighbour_same_concept"] == 1.0


def test_cluster_threshold(family):
    assert len(cluster_scores(family, threshold=1e-6).clusters) == 4  # arms_up == arms_up_slow
    assert len(cluster_scores(family, threshold=1e6).clusters) == 1


def test_cluster_argument_errors(family):
    with pytest.raises(LabanError):
        cluster_scores(family)
    with pytest.raises(LabanError):
        cluster_scores(family, k=2, threshold=1.0)


def test_load_scores_errors(tmp_path):
    with pytest.raises(LabanError):
        load_scores(tmp_path / "nope")
    with pytest.raises(LabanError):
        load_scores(tmp_path)  # no .lab files
    (tmp_path / "a.lab").write_text("score ok { pose 500 { head: forward low } }\nscore bad { pose 500 { nose: forward low } }\n")
    scores, diags = load_scores(tmp_path)
    assert [s.name for s in scores] == ["ok"] and diags


def test_cli_distance_and_cluster(capsys):
    a, b = str(FIX / "cluster" / "arms_up.lab"), str(FIX / "cluster" / "arms_forward.lab")
    assert main(["distance", a, b, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["a"] == "arms_up" and d["b"] == "arms_forward" and d["distance_rad"] > 0
    assert main(["distance", a, a]) == 0
    assert capsys.readouterr().out.startswith("0.0000")
    assert main(["cluster", str(FIX / "cluster"), "--k", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_clusters"] == 2 and out["concept_purity"] == 1.0
    assert main(["cluster", str(FIX / "cluster"), "--threshold", "5"]) == 0
    assert "medoid" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["cluster", str(FIX / "cluster")])  # neither --k nor --threshold
    assert e.value.code == 2
    assert main(["cluster", str(FIX / "cluster"), "--k", "0"]) == 2
