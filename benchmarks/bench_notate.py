"""Benchmarks of the notation area; prints its figures (no assertions).

    /work/venv/bin/python benchmarks/bench_notate.py

1. ``laban notate`` speed on a 151-frame capture per method (target <= 50 ms); robustness
   to sensor noise on synthetic captures of known scores; and on each shared Kinect
   capture (when ``../shared`` is present) per method the key-frame counts and the
   agreement with the reference tool's three outputs (total, parallel, naive): the
   sequence edit-distance measure of issue 16 beside the earlier key-pose measure.
2. Distance matrix of the whole bundled library (target <= 1 s), both alignments.
3. Clustering of the library: do variants of one concept fall together?
"""

from __future__ import annotations

import statistics
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "reference" / "labanotation-suite" / "kinect-capture"


def _best_ms(fn, repeat: int = 20, clock=time.perf_counter) -> tuple[float, float]:
    ts = []
    for _ in range(repeat):
        t = clock()
        fn()
        ts.append(clock() - t)
    return 1000 * min(ts), 1000 * statistics.median(ts)


METHODS = ("total", "parallel", "naive", "stops")
REFS = ("total", "parallel", "naive")


def bench_notate() -> None:
    from laban.compiler.pipeline import load_score
    from laban.lang.notation.capture import read_capture
    from laban.lang.notation.synth import capture_from_score, write_kinect_csv

    import tempfile

    print("== laban notate: speed (read CSV + notate; min over 3 runs of the median of 15, wall clock and CPU) ==")
    held = load_score(ROOT / "tests" / "fixtures" / "notation" / "held.lab")
    cap = capture_from_score(held, noise=0.003, tail=5.0 - held.timing.to_seconds(held.duration))
    with tempfile.TemporaryDirectory() as td:
        p = write_kinect_csv(cap, Path(td) / "c150.csv")
        frames = read_capture(p).n_frames
        for method in METHODS:
            meds = [_best_ms(lambda: notate_file(p, method), 15)[1] for _ in range(3)]
            cpu = [_best_ms(lambda: notate_file(p, method), 15, time.process_time)[1] for _ in range(3)]
            print(f"synthetic capture, {frames} frames, --method {method:8s}: {min(meds):5.1f} ms wall, "
                  f"{min(cpu):5.1f} ms CPU (target <= 50 ms)")
    bench_robustness()
    if not SHARED.is_dir():
        print("(../shared absent: no comparison with the reference tool)")
        return
    bench_reference()


def notate_file(path, method):
    from laban.lang.notation.capture import read_capture
    from laban.lang.notation.notate import notate

    return notate(read_capture(path), method=method)


def bench_reference() -> None:
    from laban.lang.notation.capture import read_capture
    from laban.lang.notation.compare import agreement, read_v1_json, sequence_agreement
    from laban.lang.notation.notate import notate
    from laban.lang.notation.refnotate import notate_reference
    from laban.lang.notation.reference import RefParams

    print()
    print("== laban notate vs the reference tool's output, per method and capture ==")
    print("keys: our key frames (with the start pose) / the reference's; seq: 1 - edit distance / length of the")
    print("sequences of distinct directions per part, mean of 5 parts (issue 16); pose: the earlier key-pose")
    print("agreement (mean of ref->ours and ours->ref nearest in time)")
    rows = []
    for csv in sorted(SHARED.glob("*.csv")):
        c = read_capture(csv)
        refs = {alg: read_v1_json(csv.with_suffix(f".{alg}.json")) for alg in REFS}
        variants = [(m, notate(c, method=m)) for m in METHODS]
        variants.append(("parallel-fixed", notate_reference(c, "parallel", params=RefParams(quirks=False))))
        for label, n in variants:
            line = f"{csv.stem:21s} {label:14s} keys {len(n.key_frames):3d} |"
            for alg in REFS:
                seq = sequence_agreement(n.key_poses, refs[alg])["mean"]
                pose = agreement(n, refs[alg])["agreement"]
                rows.append((label, alg, seq, pose))
                line += f" {alg} {len(refs[alg]):3d} seq {seq:.3f} pose {pose:.2f} |"
            print(line)
    print()
    for label in (*METHODS, "parallel-fixed"):
        per = {alg: [(s, p) for lb, al, s, p in rows if lb == label and al == alg] for alg in REFS}
        best = [max(per[alg][i][0] for alg in REFS) for i in range(len(per["total"]))]
        print(f"mean over captures, --method {label:14s}: seq " + ", ".join(
            f"vs {alg} {statistics.mean(s for s, _ in per[alg]):.3f}" for alg in REFS)
              + f"; best reference {statistics.mean(best):.3f}; pose vs total "
              f"{statistics.mean(p for _, p in per['total']):.3f}")


def bench_robustness() -> None:
    """Known scores performed by a synthetic performer with sensor noise: how much of
    the truth each method gets back (the issue's sequence measure against the score's
    own key poses), and the dirty fixture against the clean one."""
    import random

    from laban.lang.notation.capture import read_capture
    from laban.lang.notation.compare import RefPose, sequence_agreement
    from laban.lang.notation.notate import notate
    from laban.lang.notation.synth import capture_from_score, random_held_score

    print()
    print("== robustness: 30 random held scores, synthetic performer at a random facing, noise [m] ==")
    for noise in (0.004, 0.01, 0.02):
        line = f"noise {noise:5.3f}:"
        for method in ("total", "parallel", "stops"):
            vals = []
            for seed in range(30):
                rng = random.Random(seed)
                score, poses = random_held_score(rng)
                truth = [dict(score.initial), *poses]
                cap = capture_from_score(score, yaw=rng.uniform(-90, 90), noise=noise, seed=seed)
                n = notate(cap, method=method)
                vals.append(sequence_agreement(n.key_poses, [RefPose(i, p) for i, p in enumerate(truth)])["mean"])
            line += f"  {method} {statistics.mean(vals):.3f}"
        print(line)
    fix = ROOT / "tests" / "fixtures" / "notation"
    for method in METHODS:
        a = notate(read_capture(fix / "held_clean.csv"), method=method)
        b = notate(read_capture(fix / "held_dirty.csv"), method=method)
        same = a.score.columns == b.score.columns
        print(f"held_dirty.csv (NaN, untracked joint, 2 jumps, bad rows) vs held_clean.csv, --method {method:8s}: "
              f"{'same score' if same else 'different score'}; {len(b.diagnostics)} diagnostics")


def bench_library() -> None:
    from laban.lang.notation.cluster import cluster_scores, load_scores, variant_report
    from laban.lang.notation.distance import distance_matrix
    from laban.stdlib_gestures import LIBRARY_DIR

    print()
    print("== score distance and clustering of the bundled library ==")
    t = time.perf_counter()
    scores, diags = load_scores(LIBRARY_DIR)
    print(f"{len(scores)} library scores built in {1000 * (time.perf_counter() - t):.0f} ms ({len(diags)} failed)")
    if len(scores) < 2:
        return
    for method in ("resample", "dtw"):
        best, med = _best_ms(lambda: distance_matrix(scores, method=method), 5)
        print(f"distance matrix ({method}): best {best:.1f} ms, median {med:.1f} ms (target <= 1000 ms)")
    D = distance_matrix(scores)
    concepts = {s.name: s.meta.concept for s in scores}
    counts = Counter(c for c in concepts.values() if c)
    k = len(counts)
    c = cluster_scores(scores, k=k, matrix=D)
    rep = variant_report(c, concepts, D)
    print(f"clustering (resample, average linkage, k = {k} = number of concepts):")
    print(f"  variants of one concept in the same cluster: {rep['variant_pairs_same_cluster']:.2f} of "
          f"same-concept pairs (chance {rep['chance_pairs_same_cluster']:.2f}); nearest other score has the same "
          f"concept for {rep['nearest_neighbour_same_concept']:.2f} of variant scores (chance "
          f"{rep['chance_nearest_neighbour']:.2f}); concept purity {c.purity:.2f}")
    label = dict(zip(c.names, c.labels))
    print("  per concept with variants: (largest share of its variants in one cluster)")
    for concept, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        if n < 2:
            continue
        members = [nm for nm, cc in concepts.items() if cc == concept]
        top = Counter(label[m] for m in members).most_common(1)[0][1]
        print(f"    {concept:10s} {top}/{n}  ({', '.join(members)})")
    big = [cl for cl in c.clusters if len(cl.members) > 1][:6]
    print("  largest clusters:")
    for cl in big:
        print(f"    medoid {cl.medoid:24s} {len(cl.members):2d} members, concepts "
              + ", ".join(f"{a} {b}" for a, b in cl.concepts))


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    bench_notate()
    bench_library()
