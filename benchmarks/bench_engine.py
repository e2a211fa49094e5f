"""Gesture engine: vector load time, selection time, accuracy and the ablation table.

Targets (issue 3): vectors load <= 0.5 s with a warm cache (memory-mapped gensim file);
selection <= 0.5 ms per sentence. Prints markdown tables that docs/engine.md quotes.

Run: python benchmarks/bench_engine.py [--quick]   (--quick: timings only)
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

from laban.stdlib_gestures.engine import LexicalEngine, PaperEngine, load_index
from laban.stdlib_gestures.engine.evaluate import ablation, evaluate, knock_out, read_dataset
from laban.stdlib_gestures.engine.vectors import cached_path, load_vectors

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "engine"
OWN_SET = FIXTURES / "conversation.csv"
SECOND_SET = FIXTURES / "holdout.csv"

_LOAD = """
import time
t0 = time.perf_counter()
from gensim.models import KeyedVectors
t1 = time.perf_counter()
from laban.stdlib_gestures.engine.vectors import load_vectors
kv = load_vectors()
t2 = time.perf_counter()
kv.vectors[kv.key_to_index["robot"]].sum()
print(t1 - t0, t2 - t1)
"""


def timings() -> None:
    target = cached_path()
    if not (target / "vectors.kv").is_file():
        t = time.perf_counter()
        load_vectors()
        print(f"cold cache: converted the embedded GloVe 6B 50d once in {time.perf_counter() - t:.2f} s -> {target}")
    imports, loads = [], []
    for _ in range(5):
        out = subprocess.run([sys.executable, "-c", _LOAD], capture_output=True, text=True, check=True).stdout
        a, b = map(float, out.split())
        imports.append(a)
        loads.append(b)
    print(f"vector load, warm cache, fresh process (memory-mapped): median {statistics.median(loads) * 1000:.0f} ms "
          f"(target <= 500 ms); `import gensim` before it: median {statistics.median(imports) * 1000:.0f} ms")

    index = load_index()
    sentences = [ex.sentence for ex in read_dataset(OWN_SET, index)]
    kv = load_vectors()
    for engine in (LexicalEngine(index=index, vectors=kv), PaperEngine(index=index, vectors=kv)):
        engine.warm()
        t = time.perf_counter()
        for s in sentences:  # first pass: caches of word forms and word hubness filled
            engine.decide(s)
        cold = (time.perf_counter() - t) / len(sentences)
        per = []
        for _ in range(5):
            t = time.perf_counter()
            for s in sentences:
                engine.decide(s)
            per.append((time.perf_counter() - t) / len(sentences))
        worst = 0.0
        for s in sentences:
            t = time.perf_counter()
            engine.decide(s)
            worst = max(worst, time.perf_counter() - t)
        print(f"selection, engine {engine.name}: {min(per) * 1000:.3f} ms per sentence (best of 5 passes over "
              f"{len(sentences)} sentences; first pass, cold caches {cold * 1000:.3f} ms; slowest single sentence "
              f"{worst * 1000:.2f} ms; target <= 0.5 ms)")


def accuracy() -> None:
    index = load_index()
    kv = load_vectors()
    print("\n| set | sentences | majority baseline | default (deterministic) | default (random, 5 seeds) "
          "| paper (deterministic) | paper (random, 5 seeds) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for label, path in (("own labelled set (tuned on)", OWN_SET), ("second set (never tuned on)", SECOND_SET)):
        ex = read_dataset(path, index)
        d = evaluate(LexicalEngine(index=index, vectors=kv), ex, seeds=5)
        p = evaluate(PaperEngine(index=index, vectors=kv), ex, seeds=5)
        print(f"| {label} | {d.n_sentences} | {d.majority_baseline:.3f} ({d.majority_concept}) | "
              f"{d.accuracy_deterministic:.3f} | {d.accuracy_random_mean:.3f} | {p.accuracy_deterministic:.3f} | "
              f"{p.accuracy_random_mean:.3f} |")

    ex = read_dataset(OWN_SET, index)
    knocked = [knock_out(index, 0.4, seed) for seed in range(5)]
    print("\nAblation on the own labelled set (deterministic top-1; knock-out: 40 % of each concept's words "
          "removed at random, mean of 5 draws, so sentences hold words the lexicon lacks):\n")
    print("| engine / variant | own set | own set, words knocked out |")
    print("| --- | --- | --- |")
    for name, rep in ablation(ex, index, kv):
        if name.startswith("default: "):
            from laban.stdlib_gestures.engine.lexical import ABLATIONS

            change = ABLATIONS[name[len("default: "):]]
            ko = statistics.mean(evaluate(LexicalEngine(index=k, vectors=kv, **change), ex, seeds=0)
                                 .accuracy_deterministic for k in knocked)
        else:
            p = float(name.split("p=")[1])
            ko = statistics.mean(evaluate(PaperEngine(index=k, vectors=kv, first_word_p=p), ex, seeds=0)
                                 .accuracy_deterministic for k in knocked)
        print(f"| {name} | {rep.accuracy_deterministic:.3f} | {ko:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="timings only")
    args = ap.parse_args()
    timings()
    if not args.quick:
        accuracy()


if __name__ == "__main__":
    main()
