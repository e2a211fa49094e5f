"""Benchmarks of the notation area; prints its figures (no assertions).

    /work/venv/bin/python benchmarks/bench_notate.py

1. ``laban notate`` speed on a 150-frame capture (target <= 50 ms), and on each shared
   Kinect capture, with key-frame counts and direction agreement against the reference
   tool's three algorithms (total, parallel, naive) when ``../shared`` is present.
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


def _best_ms(fn, repeat: int = 20) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return 1000 * min(ts), 1000 * statistics.median(ts)


def bench_notate() -> None:
    from laban.compiler.pipeline import load_score
    from laban.lang.notation.capture import read_capture
    from laban.lang.notation.compare import agreement, read_v1_json
    from laban.lang.notation.notate import notate
    from laban.lang.notation.synth import capture_from_score, write_kinect_csv

    import tempfile

    print("== laban notate: speed (read CSV + notate) ==")
    held = load_score(ROOT / "tests" / "fixtures" / "notation" / "held.lab")
    cap = capture_from_score(held, noise=0.003, tail=5.0 - held.timing.to_seconds(held.duration) - 0.03 + 0.03)
    with tempfile.TemporaryDirectory() as td:
        p = write_kinect_csv(cap, Path(td) / "c150.csv")
        frames = read_capture(p).n_frames
        best, med = _best_ms(lambda: notate(read_capture(p)))
        print(f"synthetic capture, {frames} frames: best {best:.1f} ms, median {med:.1f} ms (target <= 50 ms)")
    if not SHARED.is_dir():
        print("(../shared absent: no comparison with the reference tool)")
        return
    print()
    print("== laban notate vs the reference tool (per capture; agreement = mean of ref->ours and ours->ref) ==")
    rows = []
    for csv in sorted(SHARED.glob("*.csv")):
        c = read_capture(csv)
        best, med = _best_ms(lambda: notate(read_capture(csv)), 10)
        for method in ("total", "parallel"):
            n = notate(c, method=method)
            line = [csv.stem, method, c.n_frames, f"{best:.1f}", len(n.key_frames)]
            for alg in ("total", "parallel", "naive"):
                a = agreement(n, read_v1_json(csv.with_suffix(f".{alg}.json")))
                line += [a["ref_key_frames"], a["agreement"], a["frame"]]
                rows.append((csv.stem, method, alg, a))
            print("{:22s} {:8s} frames {:3d}  {:>5s} ms  ours {:2d} keys | total {:3d} keys agr {:.2f} frame {:.2f} | "
                  "parallel {:3d} keys agr {:.2f} frame {:.2f} | naive {:3d} keys agr {:.2f} frame {:.2f}".format(*line))
    print()
    for method in ("total", "parallel"):
        for alg in ("total", "parallel", "naive"):
            vals = [a["agreement"] for s, m, al, a in rows if m == method and al == alg]
            fr = [a["frame"] for s, m, al, a in rows if m == method and al == alg]
            print(f"mean over captures: ours --method {method:8s} vs reference {alg:8s}: key-pose agreement "
                  f"{statistics.mean(vals):.3f}, direction agreement at the reference key times {statistics.mean(fr):.3f}")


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
